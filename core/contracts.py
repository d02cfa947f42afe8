"""The contracts every component shares: frames, sensor samples, commands and estimates.

Nothing here imports MuJoCo or the simulator: the vehicle's software (estimation/, behaviors/,
vehicle/) and the simulator (sim/) meet only through these types.

Frames (decided once; see README "Conventions")
-----------------------------------------------
* Navigation frame ``n``: NED (x north, y east, z down), origin at the centre of the basin's
  surface (in the lake, the water line in the ice hole).  Depth is ``+z``.
* Body frame ``b``: FRD (x forward along the hull axis, y starboard, z down), origin at the
  centre of the hull (CO, which is also the centre of buoyancy, CB).
* Camera frame ``c``: OpenCV (z along the optical axis, x right in the image, y down in the
  image).  The front camera looks along body x, so ``C_B_C`` below maps body → camera.
* Dock frame ``d``: origin at the docking goal (where the vehicle's nose sits when docked);
  x along the cone axis pointing *out of* the dock towards an approaching vehicle; z down
  (the dock stands level); y = z × x.  A docked vehicle's heading is the dock's yaw + 180°.
* Tag frame ``m``: as OpenCV's ArUco/AprilTag pose convention: origin at the tag centre, x to
  the right and y up as seen by a viewer facing the tag, z out of the tag towards the viewer.
  Corners in the order OpenCV's ``ArucoDetector`` returns them: top-left, top-right,
  bottom-right, bottom-left (clockwise as seen by the viewer); see :func:`tag_corners`.
* Earth rate is **not** modelled: the simulated IMU measures no Earth rotation and the INS
  subtracts none.  In a 20 m basin over minutes the 15 °/h it would add is a constant gyro
  bias the filter's bias states absorb; say so when comparing with a real FOG log.

Units are SI everywhere (m, s, rad, N, Pa); degrees appear only in user-facing files whose
parameter names say ``_deg``.  Every sensor sample carries ``t_valid`` (when the measured
quantity was true, simulation seconds) and ``t_arrival`` (when the vehicle's software receives it).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import overload

import numpy as np
import numpy.typing as npt

GRAVITY = 9.81  # m/s², standard value used by the vehicle model, simulator and INS alike

# Where the DVL sits on the vehicle (m, body FRD from CO: on the hull's underside below CO). One
# constant for the simulated DVL and the estimator's lever arm, so they cannot disagree.
DVL_POSITION_B = (0.0, 0.0, 0.14)

# Body FRD → camera (OpenCV): camera x = body y (right), camera y = body z (down),
# camera z = body x (forward).  p_c = C_B_C @ (p_b - CAMERA_POSITION_B).
C_B_C = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


# --------------------------------------------------------------------------- rotations
def euler_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """C_b^n from ZYX Euler angles (Fossen's zyx convention: yaw, then pitch, then roll).

    Written out (Fossen 2011 eq. 2.18) because it runs in every control and estimation cycle,
    where scipy's ``Rotation`` costs ~100 µs a call; tests check it against scipy.
    """
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, -sy * cr + cy * sp * sr, sy * sr + cy * cr * sp],
            [sy * cp, cy * cr + sr * sp * sy, -cy * sr + sp * sy * cr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotvec_to_matrix(v: np.ndarray) -> np.ndarray:
    """The rotation matrix of the rotation vector ``v`` (rad), by Rodrigues' formula; tests
    check it against scipy."""
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.eye(3)
    k = np.asarray(v, float) / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * kx + (1.0 - np.cos(angle)) * kx @ kx


def matrix_to_euler(c_b_n: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) in rad from C_b^n; inverse of :func:`euler_to_matrix` (Fossen eq.
    2.33)."""
    return np.array(
        [
            np.arctan2(c_b_n[2, 1], c_b_n[2, 2]),
            -np.arcsin(np.clip(c_b_n[2, 0], -1.0, 1.0)),
            np.arctan2(c_b_n[1, 0], c_b_n[0, 0]),
        ]
    )


@overload
def wrap_angle(a: float) -> float: ...
@overload
def wrap_angle(a: np.ndarray) -> np.ndarray: ...
def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (or array of angles) to [-π, π)."""
    out: float | np.ndarray = (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
    return out


def pose_matrix(position: np.ndarray, c_b_n: np.ndarray) -> np.ndarray:
    """4×4 homogeneous transform body → nav."""
    t = np.eye(4)
    t[:3, :3] = c_b_n
    t[:3, 3] = position
    return t


# --------------------------------------------------------------------------- tags
def tag_corners(size: float) -> np.ndarray:
    """The four corners of a tag of black-square side ``size`` in its own frame ``m``.

    Order as OpenCV's detector returns them: top-left, top-right, bottom-right, bottom-left,
    with x right, y up, z out of the tag (OpenCV's SOLVEPNP_IPPE_SQUARE convention).
    """
    h = size / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


@dataclass(frozen=True)
class TagPrior:
    """A tag's calibrated pose in the navigation frame, with its calibration uncertainty."""

    tag_id: int
    size: float  # m, side of the black square (corner to corner along an edge)
    position: np.ndarray  # p_m^n, m
    c_m_n: np.ndarray  # C_m^n: tag frame → nav
    sigma_position: float = 0.02  # m, 1σ per axis
    sigma_angle: float = np.deg2rad(1.0)  # rad, 1σ per axis


@dataclass(frozen=True)
class UsblTransceiverPrior:
    """Where the USBL base's transceiver was surveyed (the pose the base turns its measurements
    into fixes with), and the survey's 1σ.

    A survey error is the same on every fix: a horizontal offset, and a heading error that turns
    every fix about the transceiver (0.1° is 0.35 m at 200 m).  The vehicle's filter estimates
    both as states with this prior (:mod:`icedock.estimation.ins`); white noise on each fix
    could not say that the error does not average out.  The transceiver's tilt error moves a
    fix by its angle times the depth below the transceiver (a few mm here) and is left out.
    """

    position: np.ndarray  # m, in n
    sigma_position: float = 0.0  # m, 1σ per horizontal axis
    sigma_heading: float = 0.0  # rad, 1σ


@dataclass(frozen=True)
class CalibrationPrior:
    """What the vehicle is told of its aiding sensors' calibration, beyond the tags: the USBL
    transceiver's survey, and the 1σ per axis of its DVL's and camera's alignment (it is told
    their nominal mountings).  Each error is the same on every measurement, so the filter
    carries them as states with these priors, not as white noise on each measurement.  None or
    0: taken as exact."""

    usbl_transceiver: UsblTransceiverPrior | None = None
    dvl_alignment_sigma: float = 0.0  # rad
    camera_alignment_sigma: float = 0.0  # rad


# --------------------------------------------------------------------------- camera
@dataclass(frozen=True)
class CameraModel:
    """Pinhole intrinsics in OpenCV's convention, plus the camera's place on the body."""

    # bounds, for a camera read from a file (a log's setup, a bag's): beyond them a number is
    # a slip (a focal length of 0 divided by zero, a negative one turned every tag around)
    width: int = field(default=640, metadata={"min": 1, "max": 100_000, "unit": "px"})
    height: int = field(default=480, metadata={"min": 1, "max": 100_000, "unit": "px"})
    # px; 640 px over a 60° horizontal field of view
    fx: float = field(default=554.26, metadata={"min": 1.0, "max": 1e6, "unit": "px"})
    fy: float = field(default=554.26, metadata={"min": 1.0, "max": 1e6, "unit": "px"})
    cx: float = field(default=319.5, metadata={"min": 0.0, "max": 100_000, "unit": "px"})
    cy: float = field(default=239.5, metadata={"min": 0.0, "max": 100_000, "unit": "px"})
    # OpenCV k1 k2 p1 p2 k3
    dist: tuple[float, ...] = field(
        default=(0.0, 0.0, 0.0, 0.0, 0.0), metadata={"min": -1000.0, "max": 1000.0}
    )
    # m, behind a dome port at the nose tip
    position_b: tuple[float, float, float] = field(
        default=(0.91, 0.0, 0.0), metadata={"min": -10.0, "max": 10.0, "unit": "m"}
    )
    # rad, rotation vector (in b) of the mounting away from looking straight along body x
    mount_rotvec_b: tuple[float, float, float] = field(
        default=(0.0, 0.0, 0.0), metadata={"min": -7.0, "max": 7.0, "unit": "rad"}
    )

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, **kw) -> "CameraModel":
        """Square pixels giving a horizontal field of view of ``hfov_deg`` (degrees), principal
        point at the image centre; ``kw``: the other fields (``dist``, ``position_b``)."""
        f = (width / 2.0) / np.tan(np.deg2rad(hfov_deg) / 2.0)
        return cls(
            width=width,
            height=height,
            fx=f,
            fy=f,
            cx=(width - 1) / 2.0,
            cy=(height - 1) / 2.0,
            **kw,
        )

    @property
    def c_b_c(self) -> np.ndarray:
        """Body FRD → camera (OpenCV) for this mounting: :data:`C_B_C` turned by the mounting's
        rotation, p_c = c_b_c @ (p_b − position_b)."""
        return C_B_C @ rotvec_to_matrix(np.asarray(self.mount_rotvec_b, float)).T

    @property
    def matrix(self) -> np.ndarray:
        """The 3×3 intrinsic matrix K (px), as OpenCV's functions take it."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def vfov(self) -> float:
        """Vertical field of view, rad (MuJoCo's camera is specified by this)."""
        return 2.0 * np.arctan((self.height / 2.0) / self.fy)

    def project(self, points_c: np.ndarray) -> np.ndarray:
        """Camera-frame points (N,3) → pixel coordinates (N,2), ignoring distortion."""
        p = np.atleast_2d(points_c)
        return np.column_stack(
            [self.fx * p[:, 0] / p[:, 2] + self.cx, self.fy * p[:, 1] / p[:, 2] + self.cy]
        )

    def bearings(self, pixels: np.ndarray) -> np.ndarray:
        """Undistorted pixel coordinates (N,2) → unit bearings on S² in the camera frame (N,3)."""
        px = np.atleast_2d(pixels)
        rays = np.column_stack(
            [(px[:, 0] - self.cx) / self.fx, (px[:, 1] - self.cy) / self.fy, np.ones(len(px))]
        )
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)


@dataclass(frozen=True)
class SizeCurve:
    """A detector property q(s) of the tag's size s in pixels (√area of the black square),
    measured per size bin: linear between the knots ``sizes_px``, held beyond the end ones.

    A table rather than a formula because the detector's refinement window is a whole number
    of pixels (half a module, rounded): its errors fall in steps as the tag grows (at about 25
    and 40 px here), which no smooth curve follows (docs/camera.md, "The inward pull").
    """

    sizes_px: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self):
        if len(self.sizes_px) != len(self.values) or len(self.sizes_px) < 1:
            raise ValueError("sizes_px and values must be as long as each other, and not empty")
        if np.any(np.diff(self.sizes_px) <= 0.0):
            raise ValueError("sizes_px must increase")
        if min(self.values) < 0.0:
            raise ValueError("values must not be negative")

    def __call__(self, size_px):
        return np.interp(size_px, self.sizes_px, self.values)


# Measured on rendered frames (OpenCV's detector, sub-pixel refinement), pooled over the rig's
# approaches, the synthetic hover in front of a tag ring and the basin's dock: the table printed
# by ``benchmarks/bench_sensors.py --detector`` (docs/camera.md).
_DETECTOR_SIZES_PX = (16.0, 24.4, 25.2, 39.5, 40.8, 53.0, 68.0, 93.0)


@dataclass(frozen=True)
class DetectorModel:
    """How an AprilTag detector's corners err, by the tag's size in pixels.

    Measured on rendered frames with OpenCV's detector and sub-pixel refinement (docs/camera.md):
    every corner is pulled *towards the tag's centre* along its diagonal by ``corner_bias``
    (0.33 px below 25 px, 0.21 px up to 40 px, 0.11 px on large tags: the refinement's gradient
    fit of a blurred L-shaped corner), by an amount that varies from view to view by
    ``pull_sigma``, and scattered around that by ``corner_sigma`` per axis.  Averaged
    over the four corners the bias cancels; on a tag it shrinks the square, which reads as range.
    The simulated cameras draw from it; the estimator is told it as the detector's calibration
    and undoes the bias.
    """

    corner_bias: SizeCurve = field(
        default_factory=lambda: SizeCurve(
            _DETECTOR_SIZES_PX, (0.33, 0.33, 0.209, 0.209, 0.168, 0.157, 0.128, 0.112)
        )
    )  # px
    corner_sigma: SizeCurve = field(
        default_factory=lambda: SizeCurve(
            _DETECTOR_SIZES_PX, (0.23, 0.23, 0.092, 0.086, 0.081, 0.083, 0.075, 0.078)
        )
    )  # px
    # The pull is not the same in every view: how the tag's edges sit on the pixel grid moves
    # all four of its corners in or out together, by this 1σ (px) — a scale error of the tag,
    # which reads as range, where the scatter above is independent per corner.
    pull_sigma: SizeCurve = field(
        default_factory=lambda: SizeCurve(
            _DETECTOR_SIZES_PX, (0.048, 0.048, 0.033, 0.030, 0.034, 0.035, 0.031, 0.035)
        )
    )  # px


def quad_size(pixels: np.ndarray) -> float:
    """√area of a tag's projected black square from its four corners (4, 2), px."""
    d1, d2 = pixels[2] - pixels[0], pixels[3] - pixels[1]
    return float(np.sqrt(0.5 * abs(d1[0] * d2[1] - d1[1] * d2[0])))


def outward(pixels: np.ndarray) -> np.ndarray:
    """Unit vectors (4, 2) from a quad's centre to each of its corners."""
    d = pixels - pixels.mean(axis=0)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


# --------------------------------------------------------------------------- samples
@dataclass(frozen=True)
class Sample:
    """What every sensor sample carries: when it was true and when it reaches the vehicle."""

    t_valid: float  # s, simulation time at which the measurement was true
    t_arrival: float  # s, simulation time at which the vehicle's software receives it


@dataclass(frozen=True)
class ImuSample(Sample):
    """One IMU reading in the body frame, integrated by the INS between aiding updates."""

    gyro: np.ndarray  # rad/s, angular rate of b w.r.t. n, in b
    accel: np.ndarray  # m/s², specific force (a − g) in b


@dataclass(frozen=True)
class DvlSample(Sample):
    """One DVL ping: velocity over ground in the body frame, altitude (NaN without bottom lock)."""

    velocity: np.ndarray  # m/s, velocity over ground in b (NaN where there is no bottom lock)
    bottom_lock: bool
    altitude: float  # m, mean slant-corrected range of the returning beams (NaN if none)
    sigma: float  # m/s, 1σ per axis reported by the DVL


@dataclass(frozen=True)
class WaterTrackSample(Sample):
    """One DVL water-track ping: the head's velocity through a layer of water below it, in the
    body frame.  It needs no bottom (it is what a DVL has over deep water), but it is velocity
    over the *water*: the current separates it from velocity over ground."""

    velocity: np.ndarray  # m/s, velocity through the water layer in b, at the DVL
    sigma: float  # m/s, 1σ per axis reported by the DVL


@dataclass(frozen=True)
class PressureSample(Sample):
    """One pressure reading, from which the estimator takes depth."""

    pressure: float  # Pa, absolute


@dataclass(frozen=True)
class UsblSample(Sample):
    """A USBL fix of the horizontal position, made at the base station and sent acoustically, so
    ``t_arrival`` lags ``t_valid`` by the travel and processing times."""

    position: np.ndarray  # m, (north, east) of the vehicle in n, as fixed by the base station
    covariance: np.ndarray  # m², 2×2


@dataclass(frozen=True)
class TagObservation:
    """One tag detected in a camera frame: its corners as pixels and as bearings, and the pixel
    noise the detector reports for them."""

    tag_id: int
    pixels: np.ndarray  # (4,2) undistorted corner pixels, in tag_corners() order
    bearings: np.ndarray  # (4,3) unit bearings in c, same order
    # px: each corner's pixel-noise covariance is sigma_px² I₂ (isotropic, as the detector's
    # calibration measured it: docs/camera.md); None (a detector that reports none, a ROS
    # AprilTagDetection): the estimator's detector model gives it from the tag's size
    sigma_px: float | None = None


@dataclass(frozen=True)
class CameraSample(Sample):
    """One camera frame's tag detections (empty when no tag was seen)."""

    tags: tuple[TagObservation, ...]  # in the detector's order (OpenCV: by contour), not by id


@dataclass(frozen=True)
class DockContactSample(Sample):
    """The dock's end-stop switch, reported to the vehicle over the dock's modem or cable (beyond
    the paper, which confirms docking by distance and stillness only)."""

    closed: bool


# --------------------------------------------------------------------------- commands
class YawMode(enum.Enum):
    """How guidance steers the heading on the way to a :class:`Waypoint`."""

    FACE_PATH = "face_path"  # head along the line of sight to the waypoint, then take its yaw
    HOLD_YAW = "hold_yaw"  # hold the waypoint's yaw all the way (docking)


@dataclass(frozen=True)
class Waypoint:
    """A 6-D waypoint command (paper III-A): position in n and ZYX Euler attitude."""

    position: np.ndarray  # m, NED
    attitude: np.ndarray = field(default_factory=lambda: np.zeros(3))  # rad, (roll, pitch, yaw)
    yaw_mode: YawMode = YawMode.FACE_PATH
    tolerance_position: float = 0.1  # m, reached when closer than this
    tolerance_yaw: float = np.deg2rad(2.0)  # rad
    speed: float = 0.3  # m/s, cruise speed along the line of sight

    def __post_init__(self):
        # a NaN goal became NaN thruster commands, and a text yaw mode read as hold yaw: the
        # guidance is given nothing it cannot fly (the mission's ports refuse these earlier)
        if np.shape(self.position) != (3,) or np.shape(self.attitude) != (3,):
            raise ValueError("Waypoint position and attitude must each be 3 numbers")
        if not (np.isfinite(self.position).all() and np.isfinite(self.attitude).all()):
            raise ValueError("Waypoint position and attitude must be finite")
        if not isinstance(self.yaw_mode, YawMode):
            raise ValueError(f"Waypoint yaw_mode must be a YawMode, not {self.yaw_mode!r}")
        for name in ("tolerance_position", "tolerance_yaw", "speed"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"Waypoint {name} must be a positive number, not {value!r}")


@dataclass(frozen=True)
class Push:
    """Thrust forward along an axis (the Finishing stage): open-loop surge force, while depth,
    heading and the lateral offset to the axis are held on the estimate."""

    surge_force: float  # N
    origin: np.ndarray  # a point of the axis, NED (the docking goal)
    direction: np.ndarray  # unit vector along the axis, NED (horizontal)
    heading: float  # rad


# --------------------------------------------------------------------------- estimate
@dataclass(frozen=True)
class PoseEstimate:
    """The localization service's answer: pose, velocity and their uncertainty at time ``t``."""

    t: float  # s
    position: np.ndarray  # m, NED
    c_b_n: np.ndarray  # C_b^n
    velocity_b: np.ndarray  # m/s, in b
    angular_rate_b: np.ndarray  # rad/s, in b (bias-corrected gyro)
    covariance: np.ndarray  # 9×9 over (δp, δθ, δv) in the filter's tangent space

    @property
    def euler(self) -> np.ndarray:
        """(roll, pitch, yaw) in rad of ``c_b_n``."""
        return matrix_to_euler(self.c_b_n)


# --------------------------------------------------------------------------- vehicle and dock
@dataclass(frozen=True)
class VehicleGeometry:
    """What the vehicle's software knows of its own shape (from its nominal parameters)."""

    nose_b: np.ndarray  # m, FRD: the nose tip, the point that docks
    hull_radius: float  # m


@dataclass(frozen=True)
class DockPose:
    """The dock pose the vehicle is *told* (its calibration, which may be off): the docking goal
    in NED and the heading of the dock frame's x axis (out of the dock)."""

    position: np.ndarray  # m, NED: the docking goal (nose tip when docked)
    yaw: float  # rad, heading of the dock's x axis
    # the ids of the tags the vehicle is told of (None: not said), so that a checker looking
    # for a tag no dock carries is refused when the tree is built
    tag_ids: tuple[int, ...] | None = None
    # 1σ of its survey, as told: per axis of the goal (m) and of the heading (rad)
    sigma_position: float = 0.0
    sigma_angle: float = 0.0

    @property
    def c_d_n(self) -> np.ndarray:
        """C_d^n: dock frame → NED (yaw only, as the dock stands level)."""
        return euler_to_matrix(0.0, 0.0, self.yaw)

    def to_nav(self, p_d) -> np.ndarray:
        """A point given in the dock frame, in NED."""
        return np.asarray(self.position, float) + self.c_d_n @ np.asarray(p_d, float)

    def to_dock(self, p_n) -> np.ndarray:
        """A point given in NED, in the dock frame; inverse of :meth:`to_nav`."""
        return self.c_d_n.T @ (np.asarray(p_n, float) - np.asarray(self.position, float))

    @property
    def docked_heading(self) -> float:
        """Vehicle yaw when docked: facing into the dock."""
        return float(wrap_angle(self.yaw + np.pi))


@dataclass(frozen=True)
class OperatingArea:
    """The water the vehicle is told it operates in, as a box in NED (a basin's walls, floor
    and surface; a lake's shores, the surface in its hole and its deepest bottom): a waypoint
    outside it is in a wall or under the floor, and would be flown at until the leaf's timeout."""

    name: str  # "the basin", for messages
    north: tuple[float, float]  # m
    east: tuple[float, float]  # m
    depth: tuple[float, float]  # m
    depth_names: tuple[str, str] = ("the surface", "the floor")  # what its top and bottom are

    def outside(self, p_ned: npt.ArrayLike, margin: float = 0.0) -> str | None:
        """None when the NED point is in the area (or horizontally within ``margin`` m of it),
        else the area as a message names it ("the basin: north -10 to 10 m, …")."""
        n, e, d = (float(x) for x in np.asarray(p_ned, float))
        (n0, n1), (e0, e1), (d0, d1) = self.north, self.east, self.depth
        m = margin
        if n0 - m <= n <= n1 + m and e0 - m <= e <= e1 + m and d0 <= d <= d1:
            return None
        top, bottom = self.depth_names
        return (
            f"{self.name}: north {n0:g} to {n1:g} m, east {e0:g} to {e1:g} m, depth {d0:g}"
            f" ({top}) to {d1:g} m ({bottom})"
        )
