"""Geometric camera against the rendered one on the same trajectories (sim.camera_calibration).

Acceptance: detection probability per 1-m range bin within 10 percentage points, corner RMS per
bin within 25 % (and ≥ 20× faster a frame: a speed target, so it is measured by
benchmarks/bench_sensors.py, not timed here).  Bins are compared where they hold enough data for
the comparison to mean something: ≥ 40 frames (binomial σ of a fraction ≤ 0.08) and ≥ 200
corner coordinates for an RMS (relative σ of an RMS ≈ 1/√(2n) = 5 %).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")


import mujoco
import numpy as np
import pytest
from icedock.contracts import CameraModel, DetectorModel, quad_size
from icedock.sim import camera_calibration as cc
from icedock.sim import camera_rig as rig
from icedock.sim.camera import RenderedCamera
from icedock.sim.frames import fmt_vec, ned_to_mj
from icedock.sim.geometric_camera import GeometricCamera

MIN_FRAMES, MIN_CORNERS = 40, 200


def check(stats):
    compared = 0
    for s in stats:
        if s.frames >= MIN_FRAMES:
            assert abs(s.geometric_detection - s.rendered_detection) <= 0.10, s
            compared += 1
        if s.rendered_corners >= MIN_CORNERS:
            assert s.geometric_corner_rms == pytest.approx(s.rendered_corner_rms, rel=0.25), s
    return compared


def test_geometric_matches_rendered_per_range_bin_in_clear_water():
    """Both tags from 12.5 m to 0.4 m: frustum at close range, pixel size at long range."""
    stats = cc.compare(cc.approach_poses(runs=6, start=12.5, end=0.4, step=0.1))
    assert check(stats) >= 22


def test_geometric_matches_rendered_per_range_bin_in_turbid_water():
    """V = 6 m: tags vanish between 5 and 6 m (the fog contrast), in both modes."""
    visibility = 6.0
    stats = cc.compare(
        cc.approach_poses(runs=5, start=1.3 * visibility, end=0.5, step=0.1, seed=1),
        visibility=visibility,
    )
    assert check(stats) >= 12
    far = [s for s in stats if s.range_bin >= visibility and s.frames >= MIN_FRAMES]
    assert far and all(s.rendered_detection == 0.0 and s.geometric_detection < 0.02 for s in far)


def rig_cameras(extra_geoms=""):
    camera = CameraModel()
    model = mujoco.MjModel.from_xml_string(
        rig.rig_mjcf(list(cc.TAGS), camera, extra_geoms=extra_geoms)
    )
    data = mujoco.MjData(model)
    rendered = RenderedCamera(model, rig.CAMERA_NAME, camera)
    geometric = GeometricCamera(
        model, camera, cc.TAGS, exclude_body=model.body("vehicle").id, rng=np.random.default_rng(0)
    )
    return model, data, rendered, geometric


def test_detector_model_is_the_rendered_detectors_per_tag_size():
    """Fresh approaches (not the calibration's): per size bin with ≥ 30 detections, the rendered
    pull, its spread and the scatter match ``DetectorModel`` within 3 standard errors + 0.01 px
    (the table's resolution).  The 24–25 px bin straddles the refinement window's step and
    mixes both sides of it, so it is left out."""
    stats = cc.detector_statistics(
        cc.rig_detections(cc.approach_poses(runs=4, start=14.0, end=0.8, step=0.1, seed=3))
    )
    det = DetectorModel()
    checked = 0
    for b in stats:
        if b.detections < 30 or b.lo_px == 24:
            continue
        n, s = b.detections, b.size_px
        assert abs(b.pull_px - det.corner_bias(s)) <= 3 * b.pull_sigma_px / np.sqrt(n) + 0.01, b
        # σ estimated from n values: standard error σ/√(2n) (n tags; 7n corner coordinates)
        assert (
            abs(b.pull_sigma_px - det.pull_sigma(s)) <= 3 * b.pull_sigma_px / np.sqrt(2 * n) + 0.01
        ), b
        assert (
            abs(b.corner_sigma_px - det.corner_sigma(s))
            <= 3 * b.corner_sigma_px / np.sqrt(14 * n) + 0.01
        ), b
        checked += 1
    assert checked >= 8


def test_occluder_hides_a_tag_in_both_modes():
    """A plate between the camera and the centre tag: mj_ray sees it, the renderer too."""
    tag = cc.TAGS[0]
    plate = (
        '<geom type="box" size="0.02 0.3 0.3" '
        f'pos="{fmt_vec(ned_to_mj(tag.position - [2.0, 0.0, 0.0]))}" rgba=".3 .3 .3 1"/>'
    )
    for extra, visible in (("", True), (plate, False)):
        model, data, rendered, geometric = rig_cameras(extra)
        p_b, c_b_n = rig.look_at(tag.position - [4.0, 0.0, 0.0], tag.position + [0.0, 0.5, 0.0])
        rig.place(model, data, p_b, c_b_n)
        assert (0 in {o.tag_id for o in rendered.detect(rendered.render(data))}) == visible
        assert (0 in {v.tag_id for v in geometric.views(data, p_b, c_b_n)}) == visible
        assert 11 in {v.tag_id for v in geometric.views(data, p_b, c_b_n)}
        rendered.close()


def test_both_cameras_report_their_detectors_pixel_noise_by_tag_size():
    """Each detection carries the σ its detector's calibration gives a tag of its size (the
    table of docs/camera.md), near and far, rendered and geometric alike."""
    model, data, rendered, geometric = rig_cameras()
    tag = cc.TAGS[0]
    sizes = []
    for distance in (2.0, 6.0):
        p_b, c_b_n = rig.look_at(tag.position - [distance, 0.0, 0.0], tag.position)
        rig.place(model, data, p_b, c_b_n)
        both = rendered.detect(rendered.render(data)) + geometric.detect(data, p_b, c_b_n)
        assert {o.tag_id for o in both} >= {0}
        for o in both:
            size = quad_size(o.pixels)
            assert o.sigma_px == DetectorModel().corner_sigma(size)
            sizes.append(size)
    rendered.close()
    assert DetectorModel().corner_sigma(min(sizes)) > DetectorModel().corner_sigma(max(sizes))


def test_geometric_observations_are_seeded_and_consistent():
    model, data, _, geometric = rig_cameras()
    p_b, c_b_n = rig.look_at(
        cc.TAGS[0].position - [3.0, 0.3, 0.0], cc.TAGS[0].position + [0.0, 0.5, 0.0]
    )
    rig.place(model, data, p_b, c_b_n)
    runs = []
    for _ in range(2):
        geometric.rng = np.random.default_rng(5)
        runs.append(geometric.detect(data, p_b, c_b_n))
    assert [o.tag_id for o in runs[0]] == [o.tag_id for o in runs[1]] and sorted(
        o.tag_id for o in runs[0]
    ) == [0, 11]
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a.pixels, b.pixels)
        np.testing.assert_allclose(np.linalg.norm(a.bearings, axis=1), 1.0)
        np.testing.assert_allclose(
            a.pixels, rig.true_pixels(cc.TAGS[[0, 11].index(a.tag_id)], p_b, c_b_n), atol=2.0
        )


# --------------------------------------------------------------------------- the real basin
def _basin():
    """The basin scenario, one seed's realisation and its simulator."""
    from icedock.sim.scenario import load_scenario, realise
    from icedock.sim.simulator import Simulator
    from icedock.sim.world import basin_world
    from icedock.vehicle.params import load_params

    scenario = load_scenario("basin")
    world = realise(scenario, np.random.default_rng(0))
    params = load_params()
    return scenario, world, Simulator(basin_world(world, params), params)


def _place(sim, p_b, c_b_n) -> None:
    from icedock.sim import frames

    h = sim.hydro
    sim.data.qpos[h.qpos : h.qpos + 3] = frames.ned_to_mj(p_b)
    sim.data.qpos[h.qpos + 3 : h.qpos + 7] = frames.quat_mj_from_c_b_n(c_b_n)
    mujoco.mj_forward(sim.model, sim.data)


@pytest.fixture(scope="module")
def basin():
    from icedock.contracts import euler_to_matrix

    scenario, world, sim = _basin()
    rendered = RenderedCamera(sim.model, "front")
    geometric = GeometricCamera(
        sim.model,
        CameraModel(),
        world.true_tags,
        exclude_body=sim.hydro.body,
        rng=np.random.default_rng(0),
    )
    dock, c_b_n = scenario.dock, euler_to_matrix(0.0, 0.0, scenario.dock.docked_heading)

    def on_axis(tag_x: float, distance: float):
        """Both modes with the camera on the cone axis, ``distance`` in front of tags at
        dock-frame x."""
        p_b = dock.to_nav([tag_x + distance, 0.0, 0.0]) - c_b_n @ np.asarray(
            CameraModel().position_b
        )
        _place(sim, p_b, c_b_n)
        seen = {o.tag_id for o in rendered.detect(rendered.render(sim.data))}
        return seen, {
            v.tag_id for v in geometric.views(sim.data, p_b, c_b_n) if v.probability > 0.5
        }

    yield scenario, on_axis
    rendered.close()


@pytest.mark.parametrize("distance", [5.0, 6.0, 7.0, 8.0, 9.0, 10.0])
def test_basin_ring_tags_seen_on_the_cone_axis_from_5_to_10m(basin, distance):
    scenario, on_axis = basin
    ring = {t.id for t in scenario.tags if t.size > 0.5}
    rendered, geometric = on_axis(max(t.position[0] for t in scenario.tags), distance)
    assert ring <= rendered and ring <= geometric


@pytest.mark.parametrize("distance", [0.5, 1.0, 2.0, 3.0, 4.0, 5.0])
def test_basin_centre_tag_seen_on_the_cone_axis_from_half_a_metre_to_5m(basin, distance):
    scenario, on_axis = basin
    centre = min(scenario.tags, key=lambda t: t.size)
    rendered, geometric = on_axis(centre.position[0], distance)
    assert centre.id in rendered and centre.id in geometric


def test_basin_both_modes_agree_on_the_centre_tag_down_the_receptacle(basin):
    """Whatever the dock hides, the geometric camera's ray grid hides too."""
    scenario, on_axis = basin
    centre = min(scenario.tags, key=lambda t: t.size)
    for distance in (0.5, 1.0, 2.0, 3.0, 4.0, 5.0):
        rendered, geometric = on_axis(centre.position[0], distance)
        assert (centre.id in rendered) == (centre.id in geometric), distance
    assert centre.id in on_axis(centre.position[0], 0.5)[0]


def test_culled_frames_are_the_frames_rendering_finds_no_tag_in():
    """200 poses over the basin in front of the dock, half of them facing it: every frame
    culling skips (no tag corner in view) gives no detection when rendered anyway, so a culled
    frame is exactly the empty sample rendering returns; and culling does skip frames, and
    keeps the frames with detections."""
    from icedock.contracts import euler_to_matrix
    from icedock.sim.front_camera import _corners_mj

    scenario, world, sim = _basin()
    camera = RenderedCamera(sim.model, "front", cull_corners=_corners_mj(world.true_tags))
    rng = np.random.default_rng(5)
    culled = detected = 0
    for k in range(200):
        p_b = scenario.dock.to_nav([rng.uniform(1.5, 10.0), rng.uniform(-4.0, 4.0), 0.0])
        p_b[2] = rng.uniform(1.0, 4.0)
        # every other pose looks roughly at the dock, the rest anywhere
        off = rng.normal(0.0, 0.3) if k % 2 else rng.uniform(-np.pi, np.pi)
        yaw = scenario.dock.docked_heading + off
        _place(sim, p_b, euler_to_matrix(*rng.normal(0.0, 0.05, 2), yaw))
        tags = camera.detect(camera.render(sim.data))
        if not camera.corner_in_view(sim.data):
            assert tags == (), (p_b, np.rad2deg(yaw))
            assert camera.sample(sim.data).tags == () and camera.last_image is None
            culled += 1
        detected += bool(tags)
    camera.close()
    assert culled >= 50 and detected >= 30, (culled, detected)


def test_geometric_detections_come_in_a_per_frame_order_like_opencvs():
    """Consumers must not depend on the order: OpenCV lists tags in contour order, which changes."""
    model, data, _, geometric = rig_cameras()
    p_b, c_b_n = rig.look_at(
        cc.TAGS[0].position - [3.0, 0.3, 0.0], cc.TAGS[0].position + [0.0, 0.5, 0.0]
    )
    rig.place(model, data, p_b, c_b_n)
    geometric.rng = np.random.default_rng(0)
    orders = {tuple(o.tag_id for o in geometric.detect(data, p_b, c_b_n)) for _ in range(40)}
    assert orders == {(0, 11), (11, 0)}


@pytest.mark.slow
def test_geometric_camera_reproduces_the_rendered_detector_in_the_basin():
    """1500 frames in front of the dock, rendered and geometric at the same poses: per tag kind
    and occlusion class (partial decodes through the rods and arms included) the detection
    rates agree within 3 binomial standard errors + 0.05, and corner RMS (scatter and inward bias)
    within a factor 2."""
    from icedock.sim.camera_calibration import basin_approach_poses, compare_basin

    rows = compare_basin(basin_approach_poses(1500, seed=11))
    for kind in ("centre", "ring"):
        for cls in ("clear", "corner clipped", "hidden"):
            sel = [r for r in rows if (r.tag_id == 0) == (kind == "centre") and r.occlusion == cls]
            if len(sel) < 20:
                continue
            rendered = np.mean([r.rendered for r in sel])
            model = np.mean([r.probability for r in sel])
            se = np.sqrt(max(model * (1 - model), 0.01) / len(sel))
            assert abs(rendered - model) <= 3 * se + 0.05, (kind, cls, len(sel), rendered, model)
            det = [r for r in sel if r.rendered]
            if (
                cls != "hidden" and len(det) >= 10
            ):  # the model decodes none there; the rare rendered ones are garbage
                rms = np.sqrt(
                    np.mean(np.concatenate([r.corner_error_px.ravel() for r in det]) ** 2)
                )
                sigma = np.sqrt(np.mean([np.mean(r.corner_rms_px**2) for r in det]))
                assert 0.5 <= rms / sigma <= 2.0, (kind, cls, rms, sigma)
