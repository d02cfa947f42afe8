"""Rendered vs geometric camera on the same trajectories: the data the geometric camera's
detection model and corner noise are calibrated on, and the comparison the tests check.

Scene: the camera rig (:mod:`icedock.sim.camera_rig`) with a centre tag (0.30 m) and a ring tag
(0.70 m) 1 m east of it on the wall.  Trajectories: straight approaches from ``start`` to
``end`` metres off the wall, from random lateral/vertical offsets towards a point near the
tags, with heading, pitch and roll jitter as a vehicle's would have.  Statistics per tag and
1-m range bin (range = camera to tag centre): the rendered detection fraction against the
geometric model's mean detection probability, and the rendered corner RMS (against the true
projection) against the model's σ.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from icedock.contracts import CameraModel, DetectorModel, euler_to_matrix, outward, quad_size
from icedock.sim import camera_rig as rig
from icedock.sim.camera import RenderedCamera
from icedock.sim.geometric_camera import GeometricCamera, GeometricCameraParams
from icedock.sim.tags import CENTRE_TAG_SIZE, RING_TAG_SIZE

TAGS = (rig.wall_tag(0, CENTRE_TAG_SIZE), rig.wall_tag(11, RING_TAG_SIZE, east=1.0))


def approach_poses(
    runs: int,
    start: float,
    end: float,
    step: float,
    seed: int = 0,
    camera: CameraModel = CameraModel(),
):
    """Vehicle poses (p_b^n, C_b^n) along ``runs`` straight approaches to the rig's wall."""
    rng = np.random.default_rng(seed)
    poses = []
    for _ in range(runs):
        offset = np.array(
            [0.0, rng.uniform(-2.5, 3.5), rng.uniform(-1.0, 1.0)]
        )  # east, down at the start
        aim = np.array([rig.WALL_NORTH, rng.uniform(-0.3, 1.3), rig.DEPTH + rng.uniform(-0.3, 0.3)])
        jitter = rng.uniform(-1.0, 1.0, 3) * np.deg2rad(
            [10.0, 4.0, 6.0]
        )  # roll, pitch, yaw amplitudes
        phase = rng.uniform(0, 2 * np.pi, 3)
        for k, d in enumerate(np.arange(start, end - 1e-9, -step)):
            frac = (d - end) / (start - end)
            camera_n = np.array([rig.WALL_NORTH - d, aim[1], aim[2]]) + frac * offset
            p_b, c_b_n = rig.look_at(camera_n, aim, 0.0, camera)
            wobble = jitter * np.sin(0.3 * k + phase)
            poses.append((p_b, c_b_n @ euler_to_matrix(*wobble)))
    return poses


@dataclass(frozen=True)
class BinStats:
    """One tag in one 1-m range bin: rendered against geometric detection and corner noise."""

    tag_id: int
    range_bin: int  # m, lower edge of the 1-m bin
    frames: int
    rendered_detection: float  # fraction of frames
    geometric_detection: float  # mean model probability
    rendered_corner_rms: float  # px, over rendered detections (NaN if none)
    rendered_corners: int  # corner coordinates behind the RMS
    geometric_corner_rms: float  # px, model σ weighted by detection probability (NaN if none)


def compare(
    poses,
    visibility: float | None = None,
    params: GeometricCameraParams = GeometricCameraParams(),
    camera: CameraModel = CameraModel(),
) -> list[BinStats]:
    """Render and detect every pose, evaluate the geometric model at the same poses, per bin."""
    model = mujoco.MjModel.from_xml_string(rig.rig_mjcf(list(TAGS), camera))
    data = mujoco.MjData(model)
    rendered = RenderedCamera(model, rig.CAMERA_NAME, camera, visibility=visibility)
    body = model.body("vehicle").id
    geometric = GeometricCamera(
        model,
        camera,
        TAGS,
        exclude_body=body,
        rng=np.random.default_rng(0),
        visibility=visibility,
        params=params,
    )
    rows: dict[tuple[int, int], dict[str, list]] = {}
    for p_b, c_b_n in poses:
        rig.place(model, data, p_b, c_b_n)
        seen = {o.tag_id: o for o in rendered.detect(rendered.render(data))}
        views = {v.tag_id: v for v in geometric.views(data, p_b, c_b_n)}
        camera_n = p_b + c_b_n @ np.asarray(camera.position_b)
        for tag in TAGS:
            key = (tag.tag_id, int(np.linalg.norm(tag.position - camera_n)))
            r = rows.setdefault(key, {"det": [], "err": [], "p": [], "s2": []})
            r["det"].append(tag.tag_id in seen)
            if tag.tag_id in seen:
                r["err"].append(seen[tag.tag_id].pixels - rig.true_pixels(tag, p_b, c_b_n, camera))
            v = views.get(tag.tag_id)
            r["p"].append(v.probability if v else 0.0)
            r["s2"].append(np.mean(v.corner_rms_px**2) if v else 0.0)
    rendered.close()
    out = []
    for (tag_id, b), r in sorted(rows.items()):
        err = np.concatenate(r["err"]) if r["err"] else np.zeros((0, 2))
        p, s2 = np.array(r["p"]), np.array(r["s2"])
        out.append(
            BinStats(
                tag_id=tag_id,
                range_bin=b,
                frames=len(r["det"]),
                rendered_detection=float(np.mean(r["det"])),
                geometric_detection=float(p.mean()),
                rendered_corner_rms=float(np.sqrt(np.mean(err**2))) if err.size else np.nan,
                rendered_corners=err.size,
                geometric_corner_rms=float(np.sqrt((p * s2).sum() / p.sum()))
                if p.sum() > 0
                else np.nan,
            )
        )
    return out


@dataclass(frozen=True)
class SizeBinStats:
    """The detector's corner errors on tags of one size bin: what ``DetectorModel`` tabulates."""

    lo_px: float
    hi_px: float
    detections: int
    size_px: float  # median size in the bin
    pull_px: float  # mean inward pull of a tag's corners (contracts.DetectorModel.corner_bias)
    pull_sigma_px: float  # its spread from view to view (pull_sigma)
    corner_sigma_px: float  # per-axis scatter around the tag's own pull (corner_sigma)


SIZE_BINS_PX = (14, 18, 22, 24, 25, 26, 28, 33, 38, 40, 42, 50, 60, 80, 120, 200, 600)


def pull_and_scatter(true_px: np.ndarray, detected_px: np.ndarray) -> tuple[float, np.ndarray]:
    """A detection's inward pull (the mean over its corners, px) and its corners' errors
    (4, 2) with that pull taken out."""
    d = detected_px - true_px
    u = outward(true_px)
    pull = -float(np.mean(np.sum(d * u, axis=1)))
    return pull, d + pull * u


def detector_statistics(
    detections: list[tuple[np.ndarray, np.ndarray]], edges=SIZE_BINS_PX
) -> list[SizeBinStats]:
    """Per size bin, from (true, detected) corner pairs: the pull, its spread and the scatter."""
    sizes = np.array([quad_size(true) for true, _ in detections])
    parts = [pull_and_scatter(true, det) for true, det in detections]
    pulls = np.array([p for p, _ in parts])
    scatter = np.array([r for _, r in parts])
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (sizes >= lo) & (sizes < hi)
        if m.sum() < 10:
            continue
        out.append(
            SizeBinStats(
                lo_px=lo,
                hi_px=hi,
                detections=int(m.sum()),
                size_px=float(np.median(sizes[m])),
                pull_px=float(pulls[m].mean()),
                pull_sigma_px=float(pulls[m].std()),
                # 8 coordinates per tag, one degree of freedom spent on its own pull
                corner_sigma_px=float(np.sqrt(np.mean(scatter[m] ** 2) * 8.0 / 7.0)),
            )
        )
    return out


def detector_table(stats: list[SizeBinStats], model: DetectorModel = DetectorModel()) -> str:
    """Measured per size bin, with the model's value at the bin's median size in brackets."""
    lines = [f"{'s px':>8} {'n':>6} {'pull':>14} {'pull σ':>14} {'scatter σ':>14}"]
    for b in stats:
        s = b.size_px
        lines.append(
            f"{b.lo_px:>3.0f}-{b.hi_px:<4.0f} {b.detections:>6} "
            f"{b.pull_px:>6.3f} ({model.corner_bias(s):.3f}) "
            f"{b.pull_sigma_px:>6.3f} ({model.pull_sigma(s):.3f}) "
            f"{b.corner_sigma_px:>6.3f} ({model.corner_sigma(s):.3f})"
        )
    return "\n".join(lines)


def rig_detections(
    poses, camera: CameraModel = CameraModel()
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(true, detected) corners of every rendered detection on the rig at ``poses``."""
    model = mujoco.MjModel.from_xml_string(rig.rig_mjcf(list(TAGS), camera))
    data = mujoco.MjData(model)
    rendered = RenderedCamera(model, rig.CAMERA_NAME, camera)
    tags = {t.tag_id: t for t in TAGS}
    out = []
    for p_b, c_b_n in poses:
        rig.place(model, data, p_b, c_b_n)
        for o in rendered.detect(rendered.render(data)):
            out.append((rig.true_pixels(tags[o.tag_id], p_b, c_b_n, camera), o.pixels))
    rendered.close()
    return out


def table(stats: list[BinStats]) -> str:
    """Rendered against geometric, per tag and range bin: the calibration's evidence."""
    lines = [
        f"{'tag':>4} {'bin m':>6} {'frames':>6} {'P rend':>7} {'P geom':>7} "
        f"{'rms rend':>9} {'rms geom':>9}"
    ]
    for s in stats:
        lines.append(
            f"{s.tag_id:>4} {s.range_bin:>3}-{s.range_bin + 1:<2} {s.frames:>6} "
            f"{s.rendered_detection:>7.2f} {s.geometric_detection:>7.2f} "
            f"{s.rendered_corner_rms:>9.3f} {s.geometric_corner_rms:>9.3f}"
        )
    return "\n".join(lines)


# --------------------------------------------------------------------------- the basin
def basin_approach_poses(
    count: int, seed: int = 0, scenario: str = "basin", camera: CameraModel = CameraModel()
):
    """Vehicle poses (p_b^n, C_b^n) in front of the basin's dock, as approaches and finishing
    put it.

    The camera is 0.6–10 m from the docking goal along the cone axis, off it laterally and
    vertically by up to a third of that distance, looking at the goal with heading, pitch and
    roll errors of a vehicle under control (±12°, ±5°, ±3°).
    """
    from icedock.sim.scenario import load_scenario

    dock = load_scenario(scenario).dock
    rng = np.random.default_rng(seed)
    poses = []
    for _ in range(count):
        d = rng.uniform(0.6, 10.0)
        camera_n = dock.to_nav(
            [d, rng.uniform(-1.0, 1.0) * d / 3.0, rng.uniform(-1.0, 1.0) * d / 4.0]
        )
        p_b, c_b_n = rig.look_at(camera_n, dock.to_nav([0.0, 0.0, 0.0]), 0.0, camera)
        poses.append(
            (
                p_b,
                c_b_n
                @ euler_to_matrix(*(rng.uniform(-1.0, 1.0, 3) * np.deg2rad([3.0, 5.0, 12.0]))),
            )
        )
    return poses


@dataclass(frozen=True)
class TagFrame:
    """One tag in one basin frame: the geometry, the rendered outcome and the geometric model's."""

    tag_id: int
    range_m: float
    incidence_deg: float  # between the tag's normal and the line of sight
    occlusion: str  # geometric_camera.occlusion_class(): how the dock's rods and arms hide it
    corner_blocked: np.ndarray  # (4,) bool: a geom cuts the ray to that corner
    size_px: float  # √area of the projected black square
    true_pixels: np.ndarray  # (4, 2) the true projection
    rendered: bool
    corner_error_px: np.ndarray | None  # (4, 2) rendered − true projection
    probability: float  # geometric model
    corner_rms_px: np.ndarray  # (4,) geometric model, per axis


def compare_basin(
    poses, scenario: str = "basin", camera: CameraModel = CameraModel()
) -> list[TagFrame]:
    """Render and detect in the basin at each pose; the geometric camera's candidates at the
    same pose.

    Every tag whose corners project into the image facing the camera is a row, whether the
    dock's rods and arms hide it or not, so partial decodes through the funnel are counted.
    """
    from icedock.sim import frames
    from icedock.sim.scenario import load_scenario, realise
    from icedock.sim.simulator import Simulator
    from icedock.sim.world import basin_world
    from icedock.vehicle.params import load_params

    world = realise(load_scenario(scenario), np.random.default_rng(0))
    params = load_params()
    sim = Simulator(basin_world(world, params, camera), params)
    rendered = RenderedCamera(sim.model, rig.CAMERA_NAME, camera)
    tags = {t.tag_id: t for t in world.true_tags}
    geometric = GeometricCamera(
        sim.model,
        camera,
        list(tags.values()),
        exclude_body=sim.hydro.body,
        rng=np.random.default_rng(0),
    )
    h = sim.hydro
    rows = []
    for p_b, c_b_n in poses:
        sim.data.qpos[h.qpos : h.qpos + 3] = frames.ned_to_mj(p_b)
        sim.data.qpos[h.qpos + 3 : h.qpos + 7] = frames.quat_mj_from_c_b_n(c_b_n)
        mujoco.mj_forward(sim.model, sim.data)
        seen = {o.tag_id: o for o in rendered.detect(rendered.render(sim.data))}
        camera_n = p_b + c_b_n @ np.asarray(camera.position_b)
        for v in geometric.candidates(sim.data, p_b, c_b_n):
            tag = tags[v.tag_id]
            los = camera_n - tag.position
            o = seen.get(v.tag_id)
            rows.append(
                TagFrame(
                    tag_id=v.tag_id,
                    range_m=float(np.linalg.norm(los)),
                    incidence_deg=float(
                        np.rad2deg(
                            np.arccos(
                                np.clip(los @ tag.c_m_n[:, 2] / np.linalg.norm(los), -1.0, 1.0)
                            )
                        )
                    ),
                    occlusion=v.occlusion,
                    corner_blocked=v.corner_blocked,
                    size_px=quad_size(v.pixels),
                    true_pixels=v.pixels,
                    rendered=o is not None,
                    corner_error_px=None
                    if o is None
                    else o.pixels - rig.true_pixels(tag, p_b, c_b_n, camera),
                    probability=v.probability,
                    corner_rms_px=v.corner_rms_px,
                )
            )
    rendered.close()
    return rows


def basin_table(rows: list[TagFrame]) -> str:
    """Rendered against geometric, per tag kind and occlusion class: detection and corner RMS."""
    lines = [
        f"{'tags':>6} {'occlusion':>16} {'n':>6} {'P rend':>7} {'P geom':>7} "
        f"{'rms rend':>9} {'rms geom':>9}"
    ]
    for kind, is_kind in (("centre", lambda r: r.tag_id == 0), ("ring", lambda r: r.tag_id != 0)):
        for cls in ("clear", "corner clipped", "corner and edge", "hidden"):
            sel = [r for r in rows if is_kind(r) and r.occlusion == cls]
            if not sel:
                continue
            det = [r for r in sel if r.rendered]
            # rendered rows are those with a corner error: the check is for the type checker
            errors = [r.corner_error_px.ravel() for r in det if r.corner_error_px is not None]
            err = np.concatenate(errors) if det else np.zeros(0)
            p = np.array([r.probability for r in sel])
            s2 = np.array([np.mean(r.corner_rms_px**2) for r in sel])
            rms_geom = float(np.sqrt((p * s2).sum() / p.sum())) if p.sum() > 0 else np.nan
            lines.append(
                f"{kind:>6} {cls:>16} {len(sel):>6} {len(det) / len(sel):>7.3f} {p.mean():>7.3f} "
                f"{np.sqrt(np.mean(err**2)) if err.size else np.nan:>9.3f} {rms_geom:>9.3f}"
            )
    return "\n".join(lines)
