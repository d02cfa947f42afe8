"""Run recordings for Rerun: what the vehicle believed, what was true, what it saw, and why the
tree decided what it decided — on the simulation-time timeline, laid out by a blueprint.

Every entity path is documented in docs/recording.md.  The recorder sits on the evaluation side
of the runtime: it may read truth (the simulator, the sensors' truth-side hooks) and the
vehicle's software alike, and feeds nothing back.

The stream goes to the file as the run goes (``FileSink``), so a run that dies still leaves a
readable recording; :meth:`RunRecorder.close` flushes it.  The same stream can go to a live
viewer too (``GrpcSink``).  Trajectories are drawn in chunks of :data:`TRAIL_CHUNK` vertices,
each re-sent only while it grows, so a long run does not re-send its whole path every tick.
"""

from __future__ import annotations

import errno
import os
import re
import socket
import subprocess
import sys
import time
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Sequence

import numpy as np
import py_trees
import rerun as rr
import rerun.blueprint as rrb
from icedock.behaviors.controls import Parallel, ParallelAll, RecoveryNode
from icedock.behaviors.node import BtNode, ControlNode, DecoratorNode, Status, py_trees_status
from icedock.behaviors.scores import score_key
from icedock.contracts import (
    CameraModel,
    DockPose,
    DvlSample,
    PoseEstimate,
    TagPrior,
    UsblSample,
    Waypoint,
    tag_corners,
)
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

if TYPE_CHECKING:
    from icedock.app.runtime import RecordingOptions, Run

TIMELINE = "sim_time"
TRAIL_CHUNK = 64  # vertices per trajectory chunk (one every TRAIL_EVERY ticks)
TRAIL_EVERY = 5  # ticks: 2 Hz at the 10 Hz tick
# ticks between sends of the buffered per-tick columns: each send is an Arrow chunk per entity
# with its own schema, so a file gets few and large ones (20 s of sim time), a live viewer 1 s
FLUSH_EVERY_TICKS, FLUSH_EVERY_TICKS_LIVE = 200, 10
_ANSI = re.compile(r"\x1b\[[0-9;]*m")  # py_trees colours its text on a terminal
TREE_SYMBOLS: dict[Any, str] = py_trees.display.unicode_symbols


def _shape(node: py_trees.behaviour.Behaviour) -> str:
    """The py_trees symbol a node is drawn with: a decorator (a SubTree too), a parallel, a
    fallback (a control that stops at a child's SUCCESS: Fallback, ReactiveFallback,
    RecoveryNode...), any other control as a sequence, a leaf."""
    if isinstance(node, DecoratorNode):
        return "decorator"
    if isinstance(node, ControlNode):
        if isinstance(node, (Parallel, ParallelAll)):
            return "parallel"
        if getattr(node, "BREAK", None) is Status.SUCCESS or isinstance(node, RecoveryNode):
            return "selector_without_memory"
        return "sequence_without_memory"
    return "behaviour"


NIS_PROBABILITY = 0.99  # the χ² bound drawn beside each NIS series
FLUSH_TIMEOUT_S = 20.0  # s to wait at the end for a live viewer to take the rest
FLUSH_TICK_S = 2.0  # s of wall time between chunk flushes to a file
REJECTION_EVERY_S = 1.0  # s: a repeated refusal of one sensor is logged at most this often

VEHICLE, TRUTH, ESTIMATE = "world/vehicle", "world/vehicle/truth", "world/vehicle/estimate"
CAMERA = f"{TRUTH}/camera"
IMAGE = f"{CAMERA}/image"  # the Pinhole: the camera view's 2-D space
COLOURS = {
    "truth": (40, 160, 60),
    "estimate": (230, 120, 20),
    "told": (200, 60, 200),
    "true": (30, 30, 30),
    "returned": (60, 200, 90),
    "lost": (220, 40, 40),
    "usbl": (40, 120, 230),
    "plan": (0, 170, 200),
}


STYLES = {
    f"{VEHICLE}/dvl_beams/returned": rr.LineStrips3D.from_fields(
        colors=[COLOURS["returned"]], radii=0.006
    ),
    f"{VEHICLE}/dvl_beams/lost": rr.LineStrips3D.from_fields(colors=[COLOURS["lost"]], radii=0.006),
    f"{VEHICLE}/usbl/measured": rr.Points3D.from_fields(
        colors=[COLOURS["usbl"]], radii=0.05, show_labels=False
    ),
    f"{VEHICLE}/usbl/at_validity": rr.Points3D.from_fields(
        colors=[(130, 180, 255)], radii=0.05, show_labels=False
    ),
    f"{IMAGE}/tags_projected": rr.LineStrips2D.from_fields(colors=[(120, 120, 120)]),
    f"{IMAGE}/detections": rr.LineStrips2D.from_fields(colors=[(0, 230, 0)], radii=1.0),
    f"{IMAGE}/corners": rr.Points2D.from_fields(colors=[(255, 40, 40)], radii=2.5),
}


def rerun_environment(base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment for Rerun processes icedock starts: Rerun's anonymous analytics off.

    Rerun's analytics turn themselves off on CI (``CI`` set, unless ``FORCE_RERUN_ANALYTICS``);
    the SDK's OpenTelemetry traces follow ``TELEMETRY_ENABLED``.  Only the child's environment
    changes, never the user's global Rerun configuration (``rerun analytics disable`` would).
    """
    env = dict(os.environ if base is None else base)
    env.pop("FORCE_RERUN_ANALYTICS", None)
    env["CI"] = env.get("CI") or "1"
    env["TELEMETRY_ENABLED"] = "false"
    return env


def rerun_command() -> list[str]:
    """The Rerun CLI binary that came with the installed rerun-sdk (the same version as the SDK).

    The binary itself, not ``python -m rerun``: that wrapper runs it as a child, which a
    SIGTERM to the wrapper would leave running.
    """
    import rerun_cli  # type: ignore[import-untyped]  # no py.typed; only __file__ is used

    return [
        str(
            Path(rerun_cli.__file__).parent
            / ("rerun.exe" if sys.platform.startswith("win") else "rerun")
        )
    ]


# a viewer's servers listen on this machine only (Rerun's default is every interface)
LOCAL_ONLY = ("--bind", "127.0.0.1")


def free_port(port: int = 0) -> int:
    """A TCP port on 127.0.0.1 free at the time of the call (0: the OS picks it; not reserved).
    ``OSError`` when ``port`` is taken."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", port))
        return int(s.getsockname()[1])


def spawn_viewer(wait_s: float = 15.0) -> str:
    """Start a native Rerun viewer listening on a free local port; its gRPC URL once it listens.

    Raises ``RuntimeError`` with the viewer's own words if it exits first (no display) or does
    not listen within ``wait_s``.
    """
    port = free_port()
    viewer = subprocess.Popen(
        [*rerun_command(), *LOCAL_ONLY, "--port", str(port), "--expect-data-soon"],
        env=rerun_environment(),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
        text=True,
    )
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        if viewer.poll() is not None:
            reason = (viewer.stderr.read() if viewer.stderr else "").strip().splitlines()
            raise RuntimeError(
                f"the Rerun viewer exited ({reason[-1] if reason else viewer.returncode})"
            )
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            return f"rerun+http://127.0.0.1:{port}/proxy"
        except OSError:
            time.sleep(0.2)
    viewer.kill()
    raise RuntimeError(f"the Rerun viewer did not listen on port {port} within {wait_s:g} s")


def blueprint(focus: Sequence[float] = (0.0, 0.0, 0.0)) -> rrb.Blueprint:
    """The layout a recording opens with: the 3-D world, the camera, the scores, the errors,
    the tree and the log (the other plots in tabs beside the errors).  The 3-D eye starts
    above and behind ``focus`` (the dock) and follows the true vehicle."""

    def series(name: str, origin: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(name=name, origin=origin)

    target = np.asarray(focus, float)
    eye = rrb.EyeControls3D(
        position=target + [-4.0, -4.0, -3.0],
        look_target=target,
        eye_up=[0.0, 0.0, -1.0],
        tracking_entity=TRUTH,
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(name="World (NED)", origin="world", eye_controls=eye),
                rrb.Horizontal(
                    rrb.Spatial2DView(name="Camera", origin=IMAGE),
                    rrb.TextDocumentView(name="Tree", origin="tree"),
                ),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                series("Docking-condition scores", "docking"),
                rrb.Tabs(
                    series("Position error ± 3σ (truth − estimate)", "errors/position"),
                    series("Heading error ± 3σ", "errors/heading"),
                    series("NIS and χ² bounds", "nis"),
                    series("Depth and pressure offset", "depth"),
                    series("Thruster commands", "control"),
                    series("Switch force and errors", "metrics"),
                ),
                rrb.TextLogView(name="Log", origin="log"),
                row_shares=[2, 2, 2],
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def _quat(c: np.ndarray) -> rr.Quaternion:
    return rr.Quaternion(xyzw=Rotation.from_matrix(c).as_quat())


class _Trail:
    """A trajectory as LineStrips3D chunks: only the growing chunk is re-sent."""

    def __init__(self, entity: str, colour):
        self.entity, self.colour = entity, colour
        self.vertices: list[np.ndarray] = []
        self.chunk = 0

    def add(self, rec: rr.RecordingStream, log: Any, p: np.ndarray) -> None:
        self.vertices.append(np.asarray(p, float).copy())
        entity = f"{self.entity}/{self.chunk}"
        if len(self.vertices) <= 2:  # a new chunk: its style, once
            rec.log(
                entity, rr.LineStrips3D.from_fields(colors=[self.colour], radii=0.01), static=True
            )
        log(entity, rr.LineStrips3D([np.array(self.vertices)]))
        if len(self.vertices) == TRAIL_CHUNK:
            self.chunk += 1
            self.vertices = [self.vertices[-1]]  # the next chunk starts where this one ends


class _Columns:
    """Per-tick values buffered per entity and sent as columns (``send_columns``): one call per
    entity per flush instead of one ``log`` per value, and no wall-clock column.  Fields named
    ``quaternion*`` may be given as rotation matrices; they are converted in one batch."""

    def __init__(self, rec: rr.RecordingStream):
        self.rec = rec
        self._rows: dict[str, tuple[Any, list[float], dict[str, list]]] = {}

    def add(self, entity: str, archetype: Any, t: float, **fields: Any) -> None:
        _, times, data = self._rows.setdefault(entity, (archetype, [], {}))
        times.append(t)
        for name, value in fields.items():
            data.setdefault(name, []).append(value)

    def flush(self) -> None:
        for entity, (archetype, times, data) in self._rows.items():
            if not times:
                continue
            columns = {}
            for name, values in data.items():
                a = np.asarray(values, float)
                columns[name] = (
                    Rotation.from_matrix(a).as_quat()
                    if name.startswith("quaternion") and a.ndim == 3
                    else a
                )
            if archetype is rr.Scalars:  # rows of k scalars each
                a = columns["scalars"]
                cols = rr.Scalars.columns(scalars=a.ravel()).partition(np.full(len(a), a.shape[1]))
            else:
                cols = archetype.columns(**columns)
            self.rec.send_columns(
                entity, indexes=[rr.TimeColumn(TIMELINE, duration=times)], columns=cols
            )
            times.clear()
            data.clear()


@lru_cache(maxsize=None)
def _chi2_bound(dof: int) -> float:
    return float(chi2.ppf(NIS_PROBABILITY, dof))


RRD_FOOTER = b"RRF2FOOT"  # near the end of every complete .rrd Rerun 0.41 writes


class RunRecorder:
    """One run's recording; the runtime calls it, see docs/recording.md for what lands where."""

    def __init__(
        self,
        options: RecordingOptions,
        run_id: str,
        camera: CameraModel,
        camera_rate_hz: float,
        focus: Sequence[float] = (0.0, 0.0, 0.0),
    ):
        self.options = options
        # Chunks: Rerun's default flushes every 8 ms of wall time, ~1 small chunk per entity per
        # flush, and each chunk carries an Arrow schema: 3.2 MB for 35 s of docking.  A longer
        # tick makes fewer, fuller chunks (0.5 s live, so a viewer still follows the run).
        batcher = rr.ChunkBatcherConfig(
            flush_tick=0.5 if options.connect else FLUSH_TICK_S,
            flush_num_bytes=8 << 20,
            flush_num_rows=1 << 20,
        )
        self.rec = rr.RecordingStream("icedock", recording_id=run_id, batcher_config=batcher)
        # one timeline, the simulation's: Rerun's wall-clock log_time made two recordings of one
        # run differ, and put the entities logged as they happen on a second, meaningless axis
        self.rec.set_log_time_enabled(False)
        sinks: list[Any] = []
        if options.path is not None:
            Path(options.path).parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(options.path)))
        self._streaming = options.connect is not None
        if self._streaming:
            sinks.append(rr.GrpcSink(options.connect))
        self.rec.set_sinks(*sinks, default_blueprint=blueprint(focus))
        self.camera = camera
        self.image_every = max(1, round(camera_rate_hz / options.image_rate_hz))
        self.frames = 0  # camera frames seen
        self.images = 0  # images logged
        self._trails = {
            "truth": _Trail(f"{VEHICLE}/truth_path", COLOURS["truth"]),
            "estimate": _Trail(f"{VEHICLE}/estimate_path", COLOURS["estimate"]),
        }
        self._ticks = 0
        self._plan: Any = None
        self._condition_ticks: dict[Any, int] = {}
        self.conditions: list[Any] = []  # the tree's DockingConditions nodes (attach_recorder)
        self.scorers: list[Any] = []  # and its ScoreChecker nodes
        self._scored: dict[Any, int] = {}
        self._named: set[str] = set()  # entities whose series names were sent
        self._columns = _Columns(self.rec)
        self._flush_every = FLUSH_EVERY_TICKS_LIVE if self._streaming else FLUSH_EVERY_TICKS
        self._t = 0.0
        self._sent_t: float | None = None  # the time last sent to Rerun
        self._waypoint: Any = None
        self._rejections: dict[
            tuple[str, str], tuple[float, int]
        ] = {}  # → (last logged t, held back since)
        # what the estimator reports, queued by listeners that hold nothing but these lists:
        # the vehicle's service must not reach the recorder, which holds the world's truth
        self.innovations: list[Any] = []
        self.rejections: list[tuple[str, str, float]] = []
        self.rec.log(
            "world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True
        )  # NED: down is down
        # styles of what is logged often, sent once (colours and radii cost 3x the geometry to log)
        for entity, style in STYLES.items():
            self.rec.log(entity, style, static=True)

    def time(self, t: float) -> None:
        """Set the time of what is logged next (sent to Rerun only with a log: ~40 µs a call)."""
        self._t = float(t)

    def _log(self, entity: str, archetype: Any) -> None:
        if self._t != self._sent_t:
            self.rec.set_time(TIMELINE, duration=self._t)
            self._sent_t = self._t
        self.rec.log(entity, archetype)

    def log(self, t: float, message: str, level: str = "INFO") -> None:
        """A line in the run's log (status changes, docking stages, faults, rejections)."""
        self.time(t)
        self._log("log", rr.TextLog(message, level=level))

    # ------------------------------------------------------------------ static
    def scene(
        self,
        shapes: Iterable[Any],
        true_tags: Sequence[TagPrior],
        told_tags: Sequence[TagPrior],
        usbl_position: np.ndarray | Sequence[float] | None,
        hull_length: float,
        hull_radius: float,
        terrains: Iterable[Any] = (),
    ) -> None:
        """The basin (or the lake's bottom and ice) and dock as the MuJoCo geoms are, the tags
        (true and as told), the USBL transceiver, the hull shapes under both vehicle transforms
        and the camera's projection."""
        for t in terrains:  # shaded by depth: light where shallow, dark where deep
            depth = t.vertices[:, 2]
            shade = (depth - depth.min()) / max(float(np.ptp(depth)), 1e-9)
            colours = (
                np.outer(1.0 - shade, [170, 160, 120]) + np.outer(shade, [40, 45, 60])
            ).astype(np.uint8)
            self.rec.log(
                f"world/{t.name}",
                rr.Mesh3D(
                    vertex_positions=t.vertices,
                    triangle_indices=t.triangles,
                    vertex_colors=colours,
                ),
                static=True,
            )
        groups: dict[tuple[str, str], list] = {}
        enclosures = ("basin", "ice")  # drawn as wireframes, so they do not hide the dock
        for s in shapes:
            if not s.name.startswith("tag_"):  # tags are drawn below, with their ids
                # by body; a geom fixed to MuJoCo's world body by its name's first word (the
                # lake's dock_hanger is the dock's; "world/world/capsules" said nothing)
                own = s.name.split("_")[0] if s.body == "world" else s.body
                group = next((e for e in enclosures if s.name.startswith(e + "_")), own)
                groups.setdefault((group, s.kind), []).append(s)
        for (group, kind), members in groups.items():
            self._shapes(
                f"world/{group}/{'boxes' if kind == 'box' else kind + 's'}",
                kind,
                members,
                wireframe=group in enclosures,
            )
        for name, tags in (("true", true_tags), ("told", told_tags)):
            outlines = [t.position + tag_corners(t.size)[[0, 1, 2, 3, 0]] @ t.c_m_n.T for t in tags]
            self.rec.log(
                f"world/tags/{name}",
                rr.LineStrips3D(
                    outlines,
                    colors=[COLOURS[name]],
                    radii=0.004,
                    show_labels=name == "true",
                    labels=[f"tag {t.tag_id} ({name})" for t in tags],
                ),
                static=True,
            )
        if usbl_position is not None:
            self.rec.log(
                "world/usbl_transceiver",
                rr.Points3D(
                    [usbl_position],
                    radii=0.06,
                    colors=[COLOURS["usbl"]],
                    labels=["USBL transceiver"],
                ),
                static=True,
            )
        for who in ("truth", "estimate"):
            self.rec.log(
                f"{VEHICLE}/{who}/hull",
                rr.Capsules3D(
                    lengths=[hull_length - 2 * hull_radius],
                    radii=[hull_radius],
                    translations=[[-(hull_length / 2 - hull_radius), 0, 0]],
                    quaternions=[
                        _quat(Rotation.from_euler("y", 90, degrees=True).as_matrix())
                    ],  # capsule z → body x
                    colors=[COLOURS[who] + ((255,) if who == "truth" else (110,))],
                ),
                static=True,
            )
        self.rec.log(
            f"{VEHICLE}/estimate_3sigma",
            rr.Ellipsoids3D.from_fields(
                colors=[COLOURS["estimate"] + (70,)],
                fill_mode=rr.components.FillMode.MajorWireframe,
            ),
            static=True,
        )
        cam = self.camera
        self.rec.log(
            CAMERA, rr.Transform3D(translation=cam.position_b, mat3x3=cam.c_b_c.T), static=True
        )
        self.rec.log(
            IMAGE,
            rr.Pinhole(
                focal_length=[cam.fx, cam.fy],
                principal_point=[cam.cx, cam.cy],
                width=cam.width,
                height=cam.height,
                image_plane_distance=0.3,
            ),
            static=True,
        )

    def _shapes(self, entity: str, kind: str, shapes: list, wireframe: bool) -> None:
        """Geoms of one kind as one batch (MuJoCo's size: box half sizes; capsule and cylinder
        radius and half length along local z; sphere radius)."""
        colours = [tuple(int(255 * c) for c in s.rgba) for s in shapes]
        quats = [_quat(s.c_g_n) for s in shapes]
        arch: rr.AsComponents
        if kind == "box":
            fill = rr.components.FillMode.MajorWireframe if wireframe else None
            arch = rr.Boxes3D(
                centers=[s.position for s in shapes],
                half_sizes=[s.size for s in shapes],
                quaternions=quats,
                colors=colours,
                fill_mode=fill,
            )
        elif kind == "capsule":  # Rerun's capsule runs from its origin along +z
            arch = rr.Capsules3D(
                lengths=[2 * s.size[1] for s in shapes],
                radii=[s.size[0] for s in shapes],
                quaternions=quats,
                translations=[s.position - s.c_g_n[:, 2] * s.size[1] for s in shapes],
                colors=colours,
            )
        elif kind == "cylinder":  # Rerun's cylinder is centred on its origin
            arch = rr.Cylinders3D(
                lengths=[2 * s.size[1] for s in shapes],
                radii=[s.size[0] for s in shapes],
                quaternions=quats,
                centers=[s.position for s in shapes],
                colors=colours,
            )
        else:
            arch = rr.Ellipsoids3D(
                centers=[s.position for s in shapes],
                half_sizes=[[s.size[0]] * 3 for s in shapes],
                colors=colours,
            )
        self.rec.log(entity, arch, static=True)

    def glideslope(
        self, name: str, dock: DockPose, half_angle_deg: float, apex_m: float, max_range_m: float
    ) -> None:
        """A Glideslope checker's cone on the told dock axis, as generator lines and rings."""
        tan = np.tan(np.deg2rad(half_angle_deg))
        phi = np.linspace(0.0, 2 * np.pi, 25)

        def ring(x: float) -> np.ndarray:  # in the dock frame: x out of the dock
            r = (x + apex_m) * tan
            return np.stack([np.full_like(phi, x), r * np.cos(phi), r * np.sin(phi)], axis=1)

        strips = [ring(x) for x in np.linspace(0.0, max_range_m, 5)]
        strips += [np.array([[-apex_m, 0.0, 0.0], p]) for p in ring(max_range_m)[:-1:3]]
        self.rec.log(
            # the name as its score's entry has it: "/" or a space made another path, or none
            f"world/docking/glideslope/{score_key(name).removeprefix('@score_')}",
            rr.LineStrips3D(
                [dock.position + s @ dock.c_d_n.T for s in strips],
                colors=[(90, 90, 230, 120)],
                radii=0.003,
            ),
            static=True,
        )

    def faults(self, faults: Iterable[Any]) -> None:
        """Each fault in the log at the time it starts (calibration errors at 0 s)."""
        for f in faults:
            start = getattr(f, "start_s", 0.0)
            end = getattr(f, "end_s", None)
            params = {k: v for k, v in vars(f).items() if k not in ("type", "start_s", "end_s")}
            window = f" until {end:g} s" if end is not None else ""
            self.log(start, f"fault {f.type} applied{window}: {params}", level="WARN")

    # ------------------------------------------------------------------ at the tick rate
    def step(
        self,
        t: float,
        truth: Any,
        est: PoseEstimate | None,
        *,
        thrusters: np.ndarray,
        switch_force: float,
        pressure_offset: tuple[float, float],
        held_correction: np.ndarray,
        position_error: float | None,
        heading_error_deg: float | None,
    ) -> None:
        """Poses, trajectories, the 3σ ellipsoid, the errors with their 3σ, the USBL correction
        the output blend holds back, thrusters, depth; without an estimate (resting in the
        dock as the INS aligns) the world's part alone."""
        self.take_reports()
        self.time(t)
        self._columns.add(
            TRUTH, rr.Transform3D, t, translation=truth.position, quaternion=truth.c_b_n
        )
        if est is not None:
            self._columns.add(
                ESTIMATE, rr.Transform3D, t, translation=est.position, quaternion=est.c_b_n
            )
        if self._ticks % self._flush_every == 0:
            self._columns.flush()
        if self._ticks % TRAIL_EVERY == 0:
            self._trails["truth"].add(self.rec, self._log, truth.position)
            if est is not None:
                self._trails["estimate"].add(self.rec, self._log, est.position)
        self._ticks += 1
        self.series("metrics/switch_force_n", [switch_force])
        self.series(
            "control/thrusters", thrusters, [f"thruster {i}" for i in range(len(thrusters))]
        )
        if est is None or position_error is None or heading_error_deg is None:
            return
        p_cov = est.covariance[:3, :3]
        values, vectors = np.linalg.eigh(0.5 * (p_cov + p_cov.T))
        if np.linalg.det(vectors) < 0:
            vectors[:, 0] *= -1.0  # a proper rotation for the quaternion
        self._columns.add(
            f"{VEHICLE}/estimate_3sigma",
            rr.Ellipsoids3D,
            t,
            centers=est.position,
            half_sizes=3.0 * np.sqrt(np.maximum(values, 0.0)),
            quaternions=vectors,
        )
        error = truth.position - est.position
        sigma = np.sqrt(np.maximum(np.diag(p_cov), 0.0))
        for axis, e, s in zip(("north", "east", "down"), error, sigma):
            self._band(f"errors/position/{axis}_m", e, s, axis)

        def yaw(c: np.ndarray) -> float:
            return np.arctan2(c[1, 0], c[0, 0])

        heading = np.rad2deg(np.angle(np.exp(1j * (yaw(truth.c_b_n) - yaw(est.c_b_n)))))
        self._band(
            "errors/heading/yaw_deg",
            heading,
            np.rad2deg(np.sqrt(max(est.covariance[5, 5], 0.0))),
            "heading",
        )
        self.series("metrics/position_error_m", [position_error])
        self.series("metrics/heading_error_deg", [heading_error_deg])
        self.series("metrics/held_correction_m", [float(np.linalg.norm(held_correction))])
        self.series("depth/depth_m", [truth.position[2], est.position[2]], ["truth", "estimate"])
        offset, offset_sigma = pressure_offset
        self._band("depth/pressure_offset_pa", offset, offset_sigma, "pressure offset", offset)

    def series(
        self, entity: str, values: Sequence[float] | np.ndarray, names: Sequence[str] | None = None
    ) -> None:
        """Scalars at the current time; several values make one row with named series."""
        if names is not None and entity not in self._named:
            self.rec.log(entity, rr.SeriesLines(names=list(names)), static=True)
            self._named.add(entity)
        self._columns.add(entity, rr.Scalars, self._t, scalars=np.asarray(values, float))

    def _band(
        self, entity: str, value: float, sigma: float, name: str, centre: float = 0.0
    ) -> None:
        """A value with its ±3σ about ``centre`` (0 for an error, the value for a state), one
        row of three series."""
        self.series(
            entity,
            [value, centre + 3.0 * sigma, centre - 3.0 * sigma],
            [name, f"{name} +3σ", f"{name} −3σ"],
        )

    def tree_step(
        self,
        t: float,
        waypoint: Waypoint | None,
        plan: Any,
        plan_start: np.ndarray,
    ) -> None:
        """After a tick: the scores, their sums and thresholds, the waypoint and a new docking
        plan."""
        self.time(t)
        for scorer in self.scorers:  # the score checkers that scored since the last call
            if scorer.scored != self._scored.get(scorer.id, 0):
                self._scored[scorer.id] = scorer.scored
                self.series(f"docking/{score_key(scorer.name)[1:]}", [scorer.last_score])
        for node in self.conditions:  # the DockingConditions that ticked since the last call
            if node.ticks != self._condition_ticks.get(node.id, 0):
                self._condition_ticks[node.id] = node.ticks
                self.series(
                    "docking/conditions",
                    [node.last_sum, node.last_required],
                    ["sum of scores", "threshold"],
                )
        if waypoint is not self._waypoint:
            self._waypoint = waypoint
            self._log(
                "world/guidance/waypoint",
                rr.Points3D([waypoint.position], radii=0.06, colors=[(255, 200, 0)])
                if waypoint is not None
                else rr.Clear(recursive=False),
            )
        if plan is not None and plan is not self._plan:
            points = [plan_start] + [w.position for w in plan.waypoints]
            self._log(
                "world/docking/plan",
                rr.LineStrips3D([np.array(points)], colors=[COLOURS["plan"]], radii=0.008),
            )
            self._log(
                "world/docking/plan/waypoints",
                rr.Points3D(
                    [w.position for w in plan.waypoints], radii=0.025, colors=[COLOURS["plan"]]
                ),
            )
        self._plan = plan

    def docking_stage(self, t: float, state: str, error: str, previous: str | None) -> None:
        """A docking-stage change in ``docking/state`` and in the log, named for what it means:
        a score abort, a stuck detection, a recovery after an error."""
        self.time(t)
        self._log(
            "docking/state",
            rr.TextLog(f"{state} {error}".strip(), level="WARN" if state == "ERROR" else "INFO"),
        )
        if state == "ERROR":
            kind = (
                "score abort"
                if error.startswith("score:")
                else ("stuck detected" if error == "stuck" else "docking error")
            )
            message, level = f"docking: {kind} ({error})", "WARN"
        elif previous == "ERROR":
            message, level = f"docking: recovery, now {state}", "INFO"
        else:
            message, level = f"docking: {state}" + (f" ({error})" if error else ""), "INFO"
        self._log("log", rr.TextLog(message, level=level))

    def tree(
        self, t: float, root: py_trees.behaviour.Behaviour, last_status: dict[str, Status]
    ) -> None:
        """The tree in py_trees' unicode symbols, each node with the status it last returned.

        Drawn here, not by ``py_trees.display.unicode_tree``: that tells a control from a leaf
        by py_trees' own Sequence and Selector classes (icedock's controls are neither, so every
        node was drawn as a leaf), and shows the current status, which BT.CPP resets to IDLE
        once a child finishes (a reactive parent's conditions after every tick).
        """
        self.time(t)
        lines: list[str] = []

        def draw(node: py_trees.behaviour.Behaviour, depth: int) -> None:
            status = node.status
            if isinstance(node, BtNode) and node.args.path in last_status:
                status = py_trees_status(last_status[node.args.path])
            feedback = f" -- {node.feedback_message}" if node.feedback_message else ""
            lines.append(
                f"{'    ' * depth}{TREE_SYMBOLS[_shape(node)]} {node.name}"
                f" [{_ANSI.sub('', TREE_SYMBOLS[status])}]{feedback}"
            )
            for child in node.children:
                draw(child, depth + 1)

        draw(root, 0)
        text = "\n".join(lines)
        self._log("tree", rr.TextDocument(f"```\n{text}\n```", media_type=rr.MediaType.MARKDOWN))

    # ------------------------------------------------------------------ sensors
    def measured(self, name: str, sample: Any, sim: Any, sensors: Any) -> None:
        """A sample as the simulator made it (truth side): DVL beams, camera frames."""
        if name == "dvl" and isinstance(sample, DvlSample):  # once a ping, not per track
            self._dvl(sim.truth(), sensors.get("dvl"))
        elif name == "camera":
            self._camera_frame(sample, sensors.get("camera"))

    def _dvl(self, truth: Any, dvl: Any) -> None:
        t, ranges = dvl.last_ping
        self.time(t)
        origin = truth.position + truth.c_b_n @ dvl.position_b
        returned = np.isfinite(ranges)
        ends = (
            origin + (dvl.beams @ truth.c_b_n.T) * np.where(returned, ranges, 1.0)[:, None]
        )  # a lost beam: 1 m
        strips = np.stack([np.broadcast_to(origin, ends.shape), ends], axis=1)
        self._log(f"{VEHICLE}/dvl_beams/returned", rr.LineStrips3D(strips[returned]))
        self._log(f"{VEHICLE}/dvl_beams/lost", rr.LineStrips3D(strips[~returned]))

    def _camera_frame(self, sample: Any, camera: Any) -> None:
        keep = self.frames % self.image_every == 0
        self.frames += 1
        if not keep:
            return
        self.time(sample.t_valid)
        image = camera.last_image
        if image is not None and self.options.images:
            self._log(IMAGE, rr.Image(image).compress(jpeg_quality=self.options.image_quality))
            self.images += 1
        projected = camera.last_projections()
        if projected or image is None:
            self._log(
                f"{IMAGE}/tags_projected",
                rr.LineStrips2D(
                    [px[[0, 1, 2, 3, 0]] for _, px in projected],
                    labels=[f"tag {i}" for i, _ in projected],
                ),
            )
        self._log(
            f"{IMAGE}/detections",
            rr.LineStrips2D(
                [o.pixels[[0, 1, 2, 3, 0]] for o in sample.tags],
                labels=[f"id {o.tag_id}" for o in sample.tags],
            ),
        )
        self._log(
            f"{IMAGE}/corners",
            rr.Points2D(np.array([o.pixels for o in sample.tags]).reshape(-1, 2)),
        )

    def usbl(self, s: UsblSample, depth: float) -> None:
        """A USBL fix on arrival, and placed at its time of validity (its delay made visible);
        drawn at the estimated depth, since a fix carries north and east only."""
        p = [s.position[0], s.position[1], depth]
        label = [f"fix of t={s.t_valid:.2f} s, {s.t_arrival - s.t_valid:.2f} s late"]
        self.time(s.t_arrival)
        self._log(f"{VEHICLE}/usbl/measured", rr.Points3D([p], labels=label))
        self.time(s.t_valid)
        self._log(f"{VEHICLE}/usbl/at_validity", rr.Points3D([p], labels=label))

    # ------------------------------------------------------------------ localization
    def take_reports(self) -> None:
        """Log the estimator's reports queued since the last call (innovations, rejections)."""
        for event in self.innovations:
            self.innovation(event)
        for rejection in self.rejections:
            self.rejection(*rejection)
        self.innovations.clear()
        self.rejections.clear()

    def innovation(self, event: Any) -> None:
        """NIS per update type with its χ² bound; a rejected update in the log."""
        if event.dof <= 0 or not np.isfinite(event.nis):
            return
        self.time(event.t_valid)
        self.series(
            f"nis/{event.sensor}",
            [event.nis, _chi2_bound(event.dof)],
            ["NIS", f"χ² {NIS_PROBABILITY:.0%} bound"],
        )
        if not event.accepted:
            held = self._held_back(event.sensor, event.reason, event.t_valid)
            if held is not None:
                message = (
                    f"{event.sensor} sample of t={event.t_valid:.2f} s rejected: {event.reason} "
                    f"(NIS {event.nis:.1f} over {event.dof} dof){_more(held)}"
                )
                self._log("log", rr.TextLog(message, level="WARN"))

    def _held_back(self, sensor: str, reason: str, t_valid: float) -> int | None:
        """For a run of one refusal, logged once per :data:`REJECTION_EVERY_S` (a disabled
        sensor once): the number held back since it was last logged if it is logged now, else
        None (counted)."""
        key = (sensor, reason)
        last, held = self._rejections.get(key, (-np.inf, 0))
        if t_valid - last < (np.inf if reason == "disabled" else REJECTION_EVERY_S):
            self._rejections[key] = (last, held + 1)
            return None
        self._rejections[key] = (t_valid, 0)
        return held

    def rejection(self, sensor: str, reason: str, t_valid: float) -> None:
        """A sample refused before any innovation, in the log.  A run of the same refusal (a DVL
        without bottom lock refuses every ping) is logged once per :data:`REJECTION_EVERY_S`,
        with the number held back; a disabled sensor is logged once."""
        held = self._held_back(sensor, reason, t_valid)
        if held is None:
            return
        if reason == "disabled":
            message = (
                f"{sensor} samples are withheld from localization (disabled); not logged again"
            )
        else:
            message = f"{sensor} sample of t={t_valid:.2f} s rejected: {reason}{_more(held)}"
        if np.isfinite(t_valid):
            self.time(t_valid)
        self._log(
            "log",
            rr.TextLog(
                message, level="DEBUG" if reason in ("disabled", "no_bottom_lock") else "WARN"
            ),
        )

    def close(self) -> None:
        """Send the buffered columns and flush the stream (a live viewer gets
        :data:`FLUSH_TIMEOUT_S` s to take the rest), then disconnect."""
        self.take_reports()
        self._columns.flush()
        why = "its message above says why"
        try:  # a viewer that went away must not hold the run's end; the file is written by then
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT_S if self._streaming else 1e38)
        except Exception as exc:  # noqa: BLE001 (Rerun raises a bare RuntimeError)
            why = str(exc)  # the file's writer or the viewer's: the file's check below tells
            if self._streaming:
                print(
                    f"warning: the live viewer did not take the whole recording: {exc}",
                    file=sys.stderr,
                )
        self.rec.disconnect()
        # Rerun's file sink fails on a thread of its own (a disk that filled), saying so on
        # stderr only: a file without its footer is one it could not finish
        if self.options.path is not None and not rrd_complete(self.options.path):
            raise OSError(errno.EIO, f"Rerun could not finish the file ({why})")


def rrd_complete(path: str | Path) -> bool:
    """Whether the ``.rrd`` file ends with Rerun's footer, as a finished recording does (the
    footer's magic within its last bytes; ``rerun rrd verify`` checks the rest)."""
    try:
        with Path(path).open("rb") as f:
            f.seek(0, 2)
            f.seek(max(0, f.tell() - 64))
            return RRD_FOOTER in f.read()
    except OSError:
        return False


def _more(held: int) -> str:
    return f" (and {held} more since the last report)" if held else ""


def read_chunks(path: str | Path) -> dict[str, list]:
    """A recording read back with Rerun's own reader: entity path → its chunks' Arrow record
    batches."""
    from rerun.chunk import RrdReader

    reader = RrdReader(Path(path))
    try:
        chunks = reader.store().stream().to_chunks()
    except RuntimeError:  # a stream saved without a footer (a gRPC server's --save): read it whole
        chunks = reader.stream().collect().stream().to_chunks()
    out: dict[str, list] = {}
    for chunk in chunks:
        out.setdefault(str(chunk.entity_path), []).append(chunk.to_record_batch())
    return out


def attach_recorder(options: RecordingOptions, run: Run) -> RunRecorder:
    """A run's recording: the static scene drawn, the glideslope cones of the tree's checkers,
    the faults, the first tree, and its listeners on the sensors' truth side and the filter."""
    from icedock.app.runtime import run_id
    from icedock.behaviors.scores import DockingConditions, Glideslope, ScoreChecker
    from icedock.sim.scene import static_shapes, terrains

    world, vehicle = run.world, run.vehicle
    sim, camera = world.sim, world.sensors.get("camera")
    r = RunRecorder(
        options,
        run_id(run.opts, run.mission),
        world.camera,
        camera.config.rate_hz if camera is not None else 1.0,
        focus=world.scenario.dock.position,
    )
    r.scene(
        static_shapes(sim.model, sim.data, sim.hydro.body),
        world.realisation.true_tags,
        run.told.tags,
        world.realisation.true_usbl[0],
        run.nominal.length,
        run.nominal.diameter / 2.0,
        terrains(sim.model, sim.data),
    )
    nodes = list(vehicle.executive.root.iterate())
    for node in nodes:
        if isinstance(node, Glideslope):
            cone = {
                p.name: node.input_or(p.name, p.default)
                for p in node.PORTS
                if p.name in ("half_angle_deg", "apex_m", "max_range_m")
            }
            r.glideslope(node.name, run.told.dock, **cone)
    r.conditions = [n for n in nodes if isinstance(n, DockingConditions)]
    r.scorers = [n for n in nodes if isinstance(n, ScoreChecker)]
    r.faults(run.fault_list)
    r.tree(0.0, vehicle.executive.root, {})

    def measured(name: str, sample: Any) -> None:
        if name in ("dvl", "camera"):
            r.measured(name, sample, sim, world.sensors)

    world.sensors.listeners.append(measured)
    if camera is not None and options.images:
        # the frames the recording shows are rendered even with no tag in view (culled
        # otherwise), so the viewer never holds on to an old image
        camera.image_wanted = lambda: r.frames % r.image_every == 0
    rejections = r.rejections
    vehicle.loc.listeners.append(r.innovations.append)
    vehicle.loc.rejection_listeners.append(lambda *rejection: rejections.append(rejection))
    return r
