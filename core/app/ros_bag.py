"""ROS 2 bags (MCAP or sqlite3, read with ``rosbags``) as input of ``replay`` and
``eval-localization``, through a topic map (docs/localization_eval.md).

Standard messages map to icedock's samples; the header stamp is the time of validity and the
bag's receive time the arrival:

    sensor_msgs/Imu                          → ImuSample (angular velocity, linear acceleration)
    sensor_msgs/FluidPressure                → PressureSample (Pa)
    geometry_msgs/TwistWithCovarianceStamped → DvlSample (body velocity; σ from the covariance),
                                               and on its own topic WaterTrackSample (the
                                               DVL's velocity through the water)
    geometry_msgs/PoseWithCovarianceStamped  → UsblSample (x, y and their 2×2 covariance)
    apriltag_msgs/AprilTagDetectionArray     → CameraSample (corners, undistorted by the camera
                                               model, and their bearings)
    nav_msgs/Odometry                        → truth, optional (evaluation only): the pose of
                                               the body in the navigation frame, the twist
                                               in the body frame (REP 105's child frame)

Frames are stated in the map (body FRD or FLU, navigation NED or ENU) and converted to
icedock's FRD and NED: every vector, the USBL covariance and the truth's orientation.
What the localization service is built from (configuration, tags, camera, start) is a setup
file of the same fields as a sensor log's ``/icedock/setup``.
ROS time has nanosecond stamps, so a bag written from an icedock log replays to within
those nanoseconds of the log's estimate, not to the bit.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from icedock import config
from icedock.app.sensor_log import TRUTH, Log, Step, _bad, _plain, _setup
from icedock.config import Diagnostic, InputError, Ranged
from icedock.contracts import (
    GRAVITY,
    CameraSample,
    DvlSample,
    ImuSample,
    PressureSample,
    Sample,
    TagObservation,
    UsblSample,
    WaterTrackSample,
)
from icedock.estimation.service import time_tick

APRILTAG_MSGS = {  # christianrauch/apriltag_msgs, as ROS 2's apriltag_ros publishes them
    "apriltag_msgs/msg/Point": "float64 x\nfloat64 y\n",
    "apriltag_msgs/msg/AprilTagDetection": (
        "string family\nint32 id\nint32 hamming\nfloat32 goodness\nfloat32 decision_margin\n"
        "apriltag_msgs/Point centre\napriltag_msgs/Point[4] corners\nfloat64[9] homography\n"
    ),
    "apriltag_msgs/msg/AprilTagDetectionArray": (
        "std_msgs/Header header\napriltag_msgs/AprilTagDetection[] detections\n"
    ),
}
MSGTYPES = {
    "imu": "sensor_msgs/msg/Imu",
    "pressure": "sensor_msgs/msg/FluidPressure",
    "dvl": "geometry_msgs/msg/TwistWithCovarianceStamped",
    "water_track": "geometry_msgs/msg/TwistWithCovarianceStamped",
    "usbl": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "camera": "apriltag_msgs/msg/AprilTagDetectionArray",
    "truth": "nav_msgs/msg/Odometry",
}
# icedock's frames from a bag's: x_frd = FRD_FROM[body_frame] @ x, x_ned = NED_FROM[nav_frame] @ x
FRD_FROM = {"frd": np.eye(3), "flu": np.diag([1.0, -1.0, -1.0])}
NED_FROM = {"ned": np.eye(3), "enu": np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])}


@dataclass(frozen=True)
class Topics:
    """The bag's topic of each sensor (only the IMU is required)."""

    imu: str
    pressure: str | None = None
    dvl: str | None = None
    water_track: str | None = None  # the DVL's water track, if the bag has it
    usbl: str | None = None
    camera: str | None = None
    truth: str | None = None


@dataclass(frozen=True)
class TopicMap(Ranged):
    """A topic-map file: which topic carries what, in which frames, and the setup file."""

    topics: Topics
    setup: str  # the setup file (JSON or YAML), relative to the topic map
    body_frame: Literal["frd", "flu"] = "frd"
    nav_frame: Literal["ned", "enu"] = "ned"
    corner_order: Literal["opencv"] = "opencv"  # TL, TR, BR, BL: OpenCV's and icedock's
    # control steps without truth; a 1 µs clock (the service's) needs fewer than 1e6 a second
    step_hz: float = field(default=50.0, metadata={"min": 1.0, "max": 10000.0, "unit": "Hz"})
    # 1σ per axis of a DVL or water-track message, or of a USBL fix, whose covariance ROS reads
    # as "unknown" (all zero, REP 145, or −1 first); without it such a message is rejected as
    # invalid (and said so)
    velocity_sigma_mps: float | None = field(default=None, metadata={"min": 1e-6, "unit": "m/s"})
    position_sigma_m: float | None = field(default=None, metadata={"min": 1e-6, "unit": "m"})


def typestore():
    """ROS 2 Humble's types plus apriltag_msgs."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    for name, text in APRILTAG_MSGS.items():
        store.register(get_types_from_msg(text, name))
    return store


def _or_nan(sigma: float | None) -> float:
    """A topic map's σ for messages of unknown covariance; NaN (rejected) when it gives none."""
    return float("nan") if sigma is None else sigma


def _t(stamp: Any) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _vec(v: Any) -> np.ndarray:
    return np.array([v.x, v.y, v.z], float)


class _Converter:
    """Messages of one bag → samples, in icedock's frames."""

    def __init__(self, tmap: TopicMap, setup):
        self.camera = setup.camera
        self.body, self.nav = FRD_FROM[tmap.body_frame], NED_FROM[tmap.nav_frame]
        self.tmap = tmap
        self.unknown = Counter[str]()  # messages of each kind whose covariance is unknown
        self.usbl_depths: list[float] = []  # each fix's z in NED, for the frame check

    def imu(self, m: Any, arrival: float) -> Sample:
        gyro, accel = self.body @ _vec(m.angular_velocity), self.body @ _vec(m.linear_acceleration)
        return ImuSample(_t(m.header.stamp), arrival, gyro, accel)

    def pressure(self, m: Any, arrival: float) -> Sample:
        return PressureSample(_t(m.header.stamp), arrival, float(m.fluid_pressure))

    def _unknown(self, covariance: Any, kind: str) -> bool:
        """Whether ``covariance`` is ROS's "unknown": all zero (REP 145) or −1 first (as
        sensor_msgs says of a field not measured); counted."""
        unknown = not np.any(covariance) or covariance[0] == -1.0
        self.unknown[kind] += unknown
        return unknown

    def _twist(self, m: Any) -> tuple[np.ndarray, float]:
        """The velocity in FRD and its 1σ: the topic map's for an unknown covariance, NaN (a
        rejected sample) for one without it or a negative variance."""
        variance = float(m.twist.covariance[0])
        if self._unknown(m.twist.covariance, "DVL/water-track"):
            sigma = _or_nan(self.tmap.velocity_sigma_mps)
        else:
            sigma = float(np.sqrt(variance)) if variance >= 0.0 else float("nan")
        return self.body @ _vec(m.twist.twist.linear), sigma

    def dvl(self, m: Any, arrival: float) -> Sample:
        v, sigma = self._twist(m)
        locked = bool(np.all(np.isfinite(v)))
        return DvlSample(_t(m.header.stamp), arrival, v, locked, float("nan"), sigma)

    def water_track(self, m: Any, arrival: float) -> Sample:
        return WaterTrackSample(_t(m.header.stamp), arrival, *self._twist(m))

    def usbl(self, m: Any, arrival: float) -> Sample:
        cov = self.nav @ np.asarray(m.pose.covariance, float).reshape(6, 6)[:3, :3] @ self.nav.T
        if self._unknown(m.pose.covariance, "USBL"):
            cov = np.eye(3) * _or_nan(self.tmap.position_sigma_m) ** 2
        position = self.nav @ _vec(m.pose.pose.position)
        self.usbl_depths.append(float(position[2]))
        return UsblSample(_t(m.header.stamp), arrival, position[:2], cov[:2, :2])

    def camera_frame(self, m: Any, arrival: float) -> Sample:
        tags = []
        for d in m.detections:
            pixels = np.array([[c.x, c.y] for c in d.corners], float)
            if any(self.camera.dist):
                import cv2

                k = self.camera.matrix
                pixels = cv2.undistortPoints(
                    pixels.reshape(-1, 1, 2), k, np.array(self.camera.dist), P=k
                ).reshape(4, 2)
            tags.append(TagObservation(int(d.id), pixels, self.camera.bearings(pixels)))
        return CameraSample(_t(m.header.stamp), arrival, tuple(tags))

    def truth(self, m: Any) -> Step:
        from scipy.spatial.transform import Rotation

        q = m.pose.pose.orientation
        c_b_n = self.nav @ Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix() @ self.body.T
        t = _t(m.header.stamp)
        truth = {
            "t": t,
            "position": _plain(self.nav @ _vec(m.pose.pose.position)),
            "c_b_n": _plain(c_b_n),
            "velocity_n": _plain(c_b_n @ self.body @ _vec(m.twist.twist.linear)),
        }
        values = [truth[k] for k in ("position", "c_b_n", "velocity_n")]
        if not all(np.all(np.isfinite(np.asarray(v, float))) for v in values):
            raise ValueError("a pose or velocity that is not a finite number (truth is complete)")
        return Step(t, {}, truth)


def read_bag(bag: Path, topic_map: Path) -> Log:
    """A ROS 2 bag as a :class:`~icedock.app.sensor_log.Log`: InputError naming the bag or the
    topic map for a missing topic, a wrong message type or an unreadable bag."""
    from rosbags.highlevel import AnyReader

    tmap: TopicMap = config.load(TopicMap, topic_map)
    entries = config.read_yaml(topic_map)["topics"]

    def at_entry(sensor: str, message: str) -> Diagnostic:
        line, column = config.Source(str(topic_map)).position(entries, sensor)
        return Diagnostic(str(topic_map), line, column, message)

    setup_path = topic_map.parent / tmap.setup
    try:
        setup = _setup(setup_path, config.read_yaml(setup_path))
    except (ValueError, KeyError, TypeError) as exc:
        raise _bad(setup_path, f"not a setup file (the fields of /icedock/setup): {exc}") from None
    convert = _Converter(tmap, setup)
    readers = {
        "imu": convert.imu,
        "pressure": convert.pressure,
        "dvl": convert.dvl,
        "water_track": convert.water_track,
        "usbl": convert.usbl,
        "camera": convert.camera_frame,
    }
    wanted: dict[str, str] = {}  # topic → sensor
    twice = []
    for n in MSGTYPES:
        t = getattr(tmap.topics, n)
        if t in wanted:
            twice.append(at_entry(n, f"topic {t} is given for two sensors: {wanted[t]}, {n}"))
        elif t is not None:
            wanted[t] = n
    if twice:
        raise InputError(twice)
    events: list[Sample | Step] = []
    try:
        with AnyReader([bag], default_typestore=typestore()) as reader:
            have = {c.topic: c for c in reader.connections}
            unusable = [
                at_entry(n, f"topic {t} is not in {bag}")
                if t not in have
                else at_entry(n, f"{t} is {have[t].msgtype}, expected {MSGTYPES[n]}")
                for t, n in wanted.items()
                if t not in have or have[t].msgtype != MSGTYPES[n]
            ]
            if unusable:
                raise InputError(unusable)
            connections = [have[t] for t in wanted]
            counts: Counter[str] = Counter()
            last_truth: float | None = None
            for conn, stamp, raw in reader.messages(connections=connections):
                name = wanted[conn.topic]
                counts[conn.topic] += 1
                where = f"{conn.topic} ({name}), message {counts[conn.topic]} (received at"
                where += f" {stamp * 1e-9:g} s)"
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                    if name == "truth":
                        step = convert.truth(msg)
                        if last_truth is not None and step.t <= last_truth:
                            raise ValueError(
                                f"stamped {step.t:g} s, not after the last truth's {last_truth:g}"
                                " s (truth is one pose per time, in order)"
                            )
                        last_truth = step.t
                        events.append(step)
                    else:
                        events.append(readers[name](msg, stamp * 1e-9))
                except Exception as exc:  # noqa: BLE001 — a message rosbags or we cannot read
                    raise _bad(bag, f"{where}: {type(exc).__name__}: {exc}") from None
    except InputError:
        raise
    except Exception as exc:  # rosbags raises its own errors for unreadable bags
        raise _bad(bag, f"cannot read the ROS 2 bag: {type(exc).__name__}: {exc}") from None
    imu = [e.t_arrival for e in events if isinstance(e, ImuSample)]
    if not imu:  # as a log without IMU messages is refused
        topic = tmap.topics.imu
        raise InputError(
            [at_entry("imu", f"{topic} has no message in {bag}: the estimate runs on the IMU")]
        )
    _check_frames(events, convert, tmap, at_entry)
    # the bag's clock is its recorder's (wall-clock time, as a rule): the estimate starts at
    # the first IMU sample, or at the rest's end on that clock; a rest that ended before the
    # first sample would predict over the gap (1.7e9 s from 0 diverged to inf with exit 0)
    first = min(e.t_valid for e in events if isinstance(e, ImuSample))
    if 0.0 < setup.rest_s < first:
        raise _bad(
            setup_path,
            f"rest_s {setup.rest_s:g} s ends before the bag's first IMU sample, stamped"
            f" {first:.3f} s: rest_s is on the bag's clock (the end of the rest there), or 0"
            " for none (the estimate then starts at the first IMU sample)",
        )
    start = setup.rest_s if setup.rest_s > 0.0 else first
    if not any(isinstance(e, Step) for e in events):  # control steps on a grid, as a run's
        grid = np.arange(imu[0], imu[-1], 1.0 / tmap.step_hz)
        events += [Step(float(t), {}) for t in grid]
    # no estimate exists before it starts
    events = [e for e in events if not isinstance(e, Step) or time_tick(e.t) >= time_tick(start)]
    if not any(isinstance(e, Step) for e in events):
        raise _bad(
            bag,
            f"the bag ends at {max(imu):g} s (its IMU's last arrival), before the estimate"
            f" begins at the end of the setup's {setup.rest_s:g} s rest: nothing to replay",
        )
    # what arrived by a step's time (to the service's µs) is pushed before it, as delivered
    events.sort(
        key=lambda e: (time_tick(e.t), 1) if isinstance(e, Step) else (time_tick(e.t_arrival), 0)
    )
    notes = [
        f"{count} {kind} messages have a covariance ROS reads as unknown (all zero, or −1 first)"
        f" and are rejected as invalid; give {option} in the topic map to fuse them with that 1σ"
        for kind, option in (
            ("DVL/water-track", "velocity_sigma_mps"),
            ("USBL", "position_sigma_m"),
        )
        if (count := convert.unknown[kind]) and getattr(tmap, option) is None
    ]
    run = {"bag": str(bag), "topic_map": str(topic_map), "notes": notes}
    return Log(setup, run, [], events, start_s=0.0 if setup.rest_s > 0.0 else first)


def _check_frames(
    events: list[Sample | Step],
    convert: _Converter,
    tmap: TopicMap,
    at_entry: Callable[[str, str], Diagnostic],
) -> None:
    """The topic map's frames against physics: a hovering vehicle's FRD accelerometer reads
    gravity's reaction along −z (−9.8 m/s² on average), and in NED the z of a fix, or of the
    truth's pose, is a depth, not a height above the water.  Over the finite values only: one
    NaN sample (a rejection) made the mean NaN and passed a bag in the wrong frames."""
    up = _finite(e.accel[2] for e in events if isinstance(e, ImuSample))
    if up.size and float(np.mean(up)) > 0.5 * GRAVITY:
        raise InputError(
            [
                at_entry(
                    "imu",
                    f"on average the IMU reads {np.mean(up):+.2f} m/s² along the body's z after"
                    f" turning it from body_frame {tmap.body_frame}; an FRD body reads"
                    f" {-GRAVITY:.2f} (gravity's reaction points up): is body_frame right?",
                )
            ]
        )
    truth = [e.truth for e in events if isinstance(e, Step) and e.truth is not None]
    depths = {
        "usbl": ("the fixes'", _finite(convert.usbl_depths)),
        "truth": ("the truth's", _finite(pose["position"][2] for pose in truth)),
    }
    for sensor, (whose, z) in depths.items():
        if z.size and float(np.median(z)) < -0.5:
            raise InputError(
                [
                    at_entry(
                        sensor,
                        f"{whose} median z, turned from nav_frame {tmap.nav_frame} to NED, is"
                        f" {np.median(z):+.2f} m; in NED z is a depth, > 0 under water: is"
                        " nav_frame right?",
                    )
                ]
            )


def _finite(values: Iterable[float]) -> np.ndarray:
    x = np.fromiter(values, float)
    return x[np.isfinite(x)]


def write_bag(
    log: Log,
    bag: Path,
    storage: Literal["mcap", "sqlite3"] = "mcap",
    body_frame: Literal["frd", "flu"] = "frd",
    nav_frame: Literal["ned", "enu"] = "ned",
) -> Path:
    """Write ``log``'s samples and truth as a ROS 2 bag (``storage``) in ``body_frame`` and
    ``nav_frame``, with the topic map and setup file beside it; returns the topic map's path.
    For tests, and for users who want their icedock runs in ROS tools."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from scipy.spatial.transform import Rotation

    body, nav = FRD_FROM[body_frame].T, NED_FROM[nav_frame].T  # the reader's, inverted

    store = typestore()
    types = store.types
    header_t, time_t = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]
    vec3, point = types["geometry_msgs/msg/Vector3"], types["geometry_msgs/msg/Point"]
    quat = types["geometry_msgs/msg/Quaternion"]

    def header(t: float, frame_id: str = "base_link"):
        ns = round(t * 1e9)
        return header_t(time_t(ns // 1_000_000_000, ns % 1_000_000_000), frame_id)

    def v3(a) -> Any:
        return vec3(*map(float, a))

    topics = {name: f"/icedock/{name}" for name in MSGTYPES}
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(bag, version=9, storage_plugin=plugin) as writer:
        conns = {
            n: writer.add_connection(topics[n], MSGTYPES[n], typestore=store) for n in MSGTYPES
        }

        def write(name: str, t: float, msg: Any) -> None:
            writer.write(conns[name], round(t * 1e9), store.serialize_cdr(msg, MSGTYPES[name]))

        zeros9 = np.zeros(9)
        for e in log.events:
            if isinstance(e, ImuSample):
                msg = types[MSGTYPES["imu"]](
                    header(e.t_valid), quat(0.0, 0.0, 0.0, 1.0), np.full(9, -1.0),
                    v3(body @ e.gyro), zeros9, v3(body @ e.accel), zeros9,
                )  # fmt: skip
                write("imu", e.t_arrival, msg)
            elif isinstance(e, PressureSample):
                fp = types[MSGTYPES["pressure"]](header(e.t_valid), float(e.pressure), 0.0)
                write("pressure", e.t_arrival, fp)
            elif isinstance(e, (DvlSample, WaterTrackSample)):
                cov = np.zeros(36)
                cov[[0, 7, 14]] = e.sigma**2
                lost = isinstance(e, DvlSample) and not e.bottom_lock
                v = np.full(3, np.nan) if lost else body @ e.velocity
                twist = types["geometry_msgs/msg/Twist"](v3(v), v3((0.0, 0.0, 0.0)))
                tw = types["geometry_msgs/msg/TwistWithCovariance"](twist, cov)
                name = "dvl" if isinstance(e, DvlSample) else "water_track"
                write(name, e.t_arrival, types[MSGTYPES[name]](header(e.t_valid), tw))
            elif isinstance(e, UsblSample):
                cov = np.zeros((6, 6))
                cov[:2, :2] = e.covariance
                cov[:3, :3] = nav @ cov[:3, :3] @ nav.T
                position = nav @ np.array([*e.position, 0.0])
                pose = types["geometry_msgs/msg/Pose"](point(*position), quat(0, 0, 0, 1.0))
                pc = types["geometry_msgs/msg/PoseWithCovariance"](pose, cov.ravel())
                fix = types[MSGTYPES["usbl"]](header(e.t_valid, "map"), pc)
                write("usbl", e.t_arrival, fix)
            elif isinstance(e, CameraSample):
                ap = types["apriltag_msgs/msg/Point"]
                detections = [
                    types["apriltag_msgs/msg/AprilTagDetection"](
                        "36h11",
                        o.tag_id,
                        0,
                        0.0,
                        0.0,
                        ap(*o.pixels.mean(axis=0)),
                        [ap(*c) for c in o.pixels],
                        np.zeros(9),
                    )  # fmt: skip
                    for o in e.tags
                ]
                arr = types[MSGTYPES["camera"]](header(e.t_valid), detections)
                write("camera", e.t_arrival, arr)
            elif isinstance(e, Step) and e.truth is not None:
                c = np.array(e.truth["c_b_n"], float)
                q = Rotation.from_matrix(nav @ c @ body.T).as_quat()
                position = nav @ np.array(e.truth["position"], float)
                pose = types["geometry_msgs/msg/Pose"](point(*position), quat(*q))
                v_body = body @ c.T @ np.array(e.truth["velocity_n"], float)  # the child frame's
                twist = types["geometry_msgs/msg/Twist"](v3(v_body), v3((0.0, 0.0, 0.0)))
                odom = types[MSGTYPES["truth"]](
                    header(e.t, "map"),
                    "base_link",
                    types["geometry_msgs/msg/PoseWithCovariance"](pose, np.zeros(36)),
                    types["geometry_msgs/msg/TwistWithCovariance"](twist, np.zeros(36)),
                )
                write("truth", e.t, odom)
    setup_file = bag.parent / f"{bag.name}.setup.json"
    setup_file.write_text(json.dumps(_plain(log.setup)), encoding="utf-8")
    tmap = bag.parent / f"{bag.name}.topics.yaml"
    lines = ["topics:"] + [f"  {n}: {t}" for n, t in topics.items()]
    lines += [f"setup: {setup_file.name}", f"body_frame: {body_frame}", f"nav_frame: {nav_frame}"]
    tmap.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return tmap


__all__ = ["TRUTH", "TopicMap", "Topics", "read_bag", "write_bag"]
