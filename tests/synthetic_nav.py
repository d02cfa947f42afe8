"""Seeded synthetic navigation data for the estimation tests: truth and sensor samples.

A hovering AUV moves on a smooth trajectory (sums of sinusoids in position and ZYX Euler
angles, so velocity, acceleration and body rates are analytic) in front of a dock carrying a
ring of AprilTags.  The sensors are generated as a real vehicle would see them:

* IMU at ``imu_rate``: the body rate and the specific force f = C_n^b (a − g) with g = +9.81 m/s²
  down (NED), each plus white noise of the configured density (σ/√dt per sample) and a bias
  doing a random walk.  An integrating IMU reports the mean over its interval; its value at
  the interval midpoint is that mean to second order, and is what is sampled here.
* DVL: body-frame velocity over ground, white noise, optional outliers (random direction,
  magnitude uniform in a range) at a given rate; and, in water with a current
  (``water_current``), its water track: velocity through the water, white noise.
* Pressure: p_atm + δp_atm + ρ g z with δp_atm a random walk from an offset drawn per run.
* USBL: (north, east) with white noise, arriving ``delay`` s after its time of validity.
* Camera: tag corners projected with the pinhole model, pulled towards the tag's centre (by
  an amount drawn per tag and frame) and scattered as the detector model says
  (:class:`~icedock.contracts.DetectorModel`), back to bearings; a tag counts only when all
  four corners are in the image and it faces the camera.  Or, with
  ``camera_source="rendered"``, real images: the tags on a grey plate in a MuJoCo scene
  (:mod:`icedock.sim.camera_rig`), rendered at the vehicle's true pose and run through OpenCV's
  detector, with its own corner errors, misses and detection order.  The *true* tag poses make
  the images; the filter is given priors off by a calibration error drawn per run from each
  prior's stated σ.

All times of validity lie on the IMU grid (integer multiples of its period), so a filter
that has fused everything up to an epoch sits exactly at that epoch.  Everything is a pure
function of (scenario, seed).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from icedock.contracts import (
    C_B_C,
    DVL_POSITION_B,
    GRAVITY,
    CameraModel,
    CameraSample,
    DetectorModel,
    DvlSample,
    ImuSample,
    PressureSample,
    TagObservation,
    TagPrior,
    UsblSample,
    WaterTrackSample,
    euler_to_matrix,
    outward,
    quad_size,
    tag_corners,
)
from icedock.estimation import so3
from icedock.estimation.config import ImuConfig, PressureConfig


@dataclass(frozen=True)
class Axis:
    """q(t) = offset + Σ amplitude·sin(2π t / period + phase)."""

    offset: float
    terms: tuple[tuple[float, float, float], ...] = ()  # (amplitude, period, phase)

    def __call__(self, t: np.ndarray, order: int = 0) -> np.ndarray:
        out = np.full_like(t, self.offset if order == 0 else 0.0, dtype=float)
        for a, period, phase in self.terms:
            w = 2.0 * np.pi / period
            out += a * w**order * np.sin(w * t + phase + order * np.pi / 2.0)
        return out


@dataclass(frozen=True)
class Trajectory:
    north: Axis
    east: Axis
    down: Axis
    roll: Axis
    pitch: Axis
    yaw: Axis

    def position(self, t, order=0) -> np.ndarray:
        return np.stack([self.north(t, order), self.east(t, order), self.down(t, order)], axis=-1)

    def attitude(self, t) -> np.ndarray:
        """C_b^n (N, 3, 3)."""
        return np.array(
            [euler_to_matrix(r, p, y) for r, p, y in zip(self.roll(t), self.pitch(t), self.yaw(t))]
        )

    def body_rate(self, t) -> np.ndarray:
        """ω_b from ZYX Euler rates (Fossen's T⁻¹(Θ))."""
        phi, theta = self.roll(t), self.pitch(t)
        dphi, dtheta, dpsi = self.roll(t, 1), self.pitch(t, 1), self.yaw(t, 1)
        return np.stack(
            [
                dphi - dpsi * np.sin(theta),
                dtheta * np.cos(phi) + dpsi * np.cos(theta) * np.sin(phi),
                -dtheta * np.sin(phi) + dpsi * np.cos(theta) * np.cos(phi),
            ],
            axis=-1,
        )


def hover_near_dock(speed_scale: float = 1.0, yaw0: float = np.pi) -> Trajectory:
    """A vehicle some metres in front of a north-facing dock at the origin, looking at it."""
    s = speed_scale
    return Trajectory(
        north=Axis(4.5, ((1.2 * s, 50.0, 0.3), (0.3 * s, 13.0, 1.0))),
        east=Axis(0.0, ((0.8 * s, 37.0, 0.0), (0.2 * s, 11.0, 2.0))),
        down=Axis(3.0, ((0.3 * s, 29.0, 0.5),)),
        roll=Axis(0.0, ((np.deg2rad(2.0), 17.0, 0.0),)),
        pitch=Axis(0.0, ((np.deg2rad(3.0), 23.0, 1.0),)),
        yaw=Axis(yaw0, ((np.deg2rad(8.0), 31.0, 0.7), (np.deg2rad(2.0), 7.0, 0.0))),
    )


def tag_ring(
    center=(0.0, 0.0, 3.0), radius: float = 0.5, count: int = 6, size: float = 0.2
) -> list[TagPrior]:
    """True poses of a centre tag and a ring around it on a dock face looking north (+x)."""
    z_m = np.array([1.0, 0.0, 0.0])  # out of the tag, towards the vehicle
    y_m = np.array([0.0, 0.0, -1.0])  # up
    c_m_n = np.column_stack([np.cross(y_m, z_m), y_m, z_m])
    tags = [TagPrior(0, size, np.asarray(center, float), c_m_n)]
    for i in range(count):
        a = 2.0 * np.pi * i / count
        offset = radius * (np.cos(a) * c_m_n[:, 0] + np.sin(a) * c_m_n[:, 1])
        tags.append(TagPrior(i + 1, size, np.asarray(center, float) + offset, c_m_n))
    return tags


@dataclass(frozen=True)
class NavScenario:
    duration: float = 60.0
    trajectory: Trajectory = field(default_factory=hover_near_dock)
    tags: tuple[TagPrior, ...] = field(default_factory=lambda: tuple(tag_ring()))
    camera: CameraModel = field(default_factory=CameraModel)
    detector: DetectorModel = field(default_factory=DetectorModel)  # how projected corners err
    imu: ImuConfig = field(default_factory=ImuConfig)
    pressure: PressureConfig = field(default_factory=PressureConfig)
    dvl_every: int = 20  # IMU periods (5 Hz at 100 Hz)
    dvl_sigma: float = 0.01
    dvl_latency: float = 0.02
    dvl_outlier_rate: float = 0.0  # Hz
    dvl_outlier_magnitude: tuple[float, float] = (1.0, 3.0)  # m/s
    water_current: tuple[float, float] | None = None  # m/s (north, east); None: no water track
    water_sigma: float = 0.02  # m/s, the water track's σ per axis
    pressure_every: int = 5
    usbl_every: int = 100
    usbl_sigma: float = 0.3
    usbl_delay: tuple[float, float] = (1.0, 3.0)  # s, uniform
    camera_every: int = 10
    camera_latency: float = 0.03
    camera_range: float = 10.0
    camera_source: str = "projected"  # or "rendered"
    calibration_error: bool = True
    # Draw the trajectory's phases per seed, so that Monte-Carlo runs fly different paths.  A
    # rendered camera errs the same way at the same pose (its images have no noise of their
    # own), so runs over one path would share their corner errors and not average them out.
    vary_trajectory: bool = False


@dataclass
class NavRun:
    scenario: NavScenario
    t: np.ndarray  # IMU epochs
    position: np.ndarray
    c_b_n: np.ndarray
    velocity: np.ndarray  # n
    gyro_bias: np.ndarray
    accel_bias: np.ndarray
    pressure_offset: np.ndarray
    samples: list  # every sample, sorted by arrival
    tag_priors: list[TagPrior]  # what the filter is given (calibrated, with error)
    dt: float

    def index(self, t: float) -> int:
        return int(round(t / self.dt))

    def of_type(self, cls) -> list:
        return [s for s in self.samples if isinstance(s, cls)]


def with_drawn_phases(traj: Trajectory, rng: np.random.Generator) -> Trajectory:
    """The trajectory with every sinusoid's phase drawn uniformly: the same motion, elsewhere
    on its cycles."""

    def draw(axis: Axis) -> Axis:
        return Axis(
            axis.offset,
            tuple((a, period, rng.uniform(0.0, 2.0 * np.pi)) for a, period, _ in axis.terms),
        )

    return Trajectory(
        *(draw(getattr(traj, f)) for f in ("north", "east", "down", "roll", "pitch", "yaw"))
    )


def calibrated(tag: TagPrior, rng: np.random.Generator) -> TagPrior:
    """The tag's prior as a calibration would give it: truth ⊞ N(0, its stated covariance)."""
    dp = rng.normal(0.0, tag.sigma_position, 3)
    dth = rng.normal(0.0, tag.sigma_angle, 3)
    return replace(tag, position=tag.position + dp, c_m_n=so3.exp(dth) @ tag.c_m_n)


def tag_observations(
    sc: NavScenario, p: np.ndarray, c_b_n: np.ndarray, rng: np.random.Generator
) -> tuple[TagObservation, ...]:
    cam = sc.camera
    cam_n = p + c_b_n @ np.asarray(cam.position_b)
    out = []
    for tag in sc.tags:
        corners_n = tag.position + tag_corners(tag.size) @ tag.c_m_n.T
        if (cam_n - tag.position) @ tag.c_m_n[:, 2] <= 0.0 or np.linalg.norm(
            cam_n - tag.position
        ) > sc.camera_range:
            continue
        p_c = (c_b_n.T @ (corners_n - p).T).T - np.asarray(cam.position_b)
        p_c = p_c @ C_B_C.T
        if np.any(p_c[:, 2] < 0.1):
            continue
        true = cam.project(p_c)
        size = quad_size(true)
        px = (
            true
            - (sc.detector.corner_bias(size) + rng.normal(0.0, sc.detector.pull_sigma(size)))
            * outward(true)
            + rng.normal(0.0, sc.detector.corner_sigma(size), (4, 2))
        )
        if (
            np.any(px < 0.0)
            or np.any(px[:, 0] > cam.width - 1)
            or np.any(px[:, 1] > cam.height - 1)
        ):
            continue
        out.append(TagObservation(tag.tag_id, px, cam.bearings(px)))
    return tuple(out)


def rendered_tag_observations(sc: NavScenario, poses) -> list[tuple[TagObservation, ...]]:
    """Render the scenario's tags at each true vehicle pose and detect them with OpenCV."""
    import mujoco
    from icedock.sim import camera_rig as rig
    from icedock.sim.camera import RenderedCamera
    from icedock.sim.frames import fmt_vec, ned_to_mj

    centre = np.mean([t.position for t in sc.tags], axis=0)
    normal = sc.tags[0].c_m_n[:, 2]
    plate = (
        centre - 0.02 * normal
    )  # a grey plate just behind the tags (thin along the normal: north)
    assert np.allclose(np.abs(normal), [1.0, 0.0, 0.0]), (
        "the plate is written for tags facing north or south"
    )
    plate_geom = (
        f'<geom name="plate" type="box" size="0.01 1.5 1.5" pos="{fmt_vec(ned_to_mj(plate))}" '
        'rgba=".45 .45 .45 1" contype="0" conaffinity="0"/>'
    )
    model = mujoco.MjModel.from_xml_string(
        rig.rig_mjcf(list(sc.tags), sc.camera, extra_geoms=plate_geom)
    )
    data = mujoco.MjData(model)
    camera = RenderedCamera(model, rig.CAMERA_NAME, sc.camera)
    frames = []
    for p_b, c_b_n in poses:
        rig.place(model, data, p_b, c_b_n)
        frames.append(camera.detect(camera.render(data)))
    camera.close()
    return frames


def generate(seed: int, sc: NavScenario = NavScenario()) -> NavRun:
    rng = np.random.default_rng(seed)
    # streams of their own, so that a seed's path and calibration are the same whichever
    # camera source draws the corners
    path_rng, calibration_rng = (np.random.default_rng([seed, k]) for k in (1, 2))
    dt = 1.0 / sc.imu.rate
    n = int(round(sc.duration / dt)) + 1
    t = np.arange(n) * dt
    traj = with_drawn_phases(sc.trajectory, path_rng) if sc.vary_trajectory else sc.trajectory
    pos, vel = traj.position(t), traj.position(t, 1)
    c = traj.attitude(t)

    imu = sc.imu
    bg = rng.normal(0.0, imu.gyro_bias_sigma, 3) + np.cumsum(
        rng.normal(0.0, imu.gyro_bias_walk * np.sqrt(dt), (n, 3)), axis=0
    )
    ba = rng.normal(0.0, imu.accel_bias_sigma, 3) + np.cumsum(
        rng.normal(0.0, imu.accel_bias_walk * np.sqrt(dt), (n, 3)), axis=0
    )
    bp = rng.normal(0.0, sc.pressure.offset_sigma) + np.cumsum(
        rng.normal(0.0, sc.pressure.offset_walk * np.sqrt(dt), n)
    )

    # IMU at interval midpoints (see module docstring); sample k covers (t[k-1], t[k]].
    tm = t - 0.5 * dt
    cm = traj.attitude(tm)
    g = np.array([0.0, 0.0, GRAVITY])
    specific = np.einsum("nji,nj->ni", cm, traj.position(tm, 2) - g)
    gyro = traj.body_rate(tm) + bg + rng.normal(0.0, imu.gyro_noise_density / np.sqrt(dt), (n, 3))
    accel = specific + ba + rng.normal(0.0, imu.accel_noise_density / np.sqrt(dt), (n, 3))
    samples: list = [ImuSample(t[k], t[k], gyro[k], accel[k]) for k in range(1, n)]

    # the DVL measures the velocity of its own mounting point: v + ω × r
    v_b = np.einsum("nji,nj->ni", c, vel) + np.cross(traj.body_rate(t), np.asarray(DVL_POSITION_B))
    for k in range(sc.dvl_every, n, sc.dvl_every):
        v = v_b[k] + rng.normal(0.0, sc.dvl_sigma, 3)
        if sc.dvl_outlier_rate > 0.0 and rng.random() < sc.dvl_outlier_rate * sc.dvl_every * dt:
            d = rng.normal(size=3)
            v = v + d / np.linalg.norm(d) * rng.uniform(*sc.dvl_outlier_magnitude)
        samples.append(DvlSample(t[k], t[k] + sc.dvl_latency, v, True, 5.0, sc.dvl_sigma))
    if sc.water_current is not None:  # its own stream: the other samples stay as they were
        water_rng = np.random.default_rng([seed, 3])
        w_b = v_b - np.einsum("nji,j->ni", c, np.r_[sc.water_current, 0.0])
        for k in range(sc.dvl_every, n, sc.dvl_every):
            v = w_b[k] + water_rng.normal(0.0, sc.water_sigma, 3)
            samples.append(WaterTrackSample(t[k], t[k] + sc.dvl_latency, v, sc.water_sigma))

    pc = sc.pressure
    for k in range(sc.pressure_every, n, sc.pressure_every):
        pressure = (
            pc.atmospheric_pressure
            + bp[k]
            + pc.water_density * GRAVITY * pos[k, 2]
            + rng.normal(0.0, pc.sigma)
        )
        samples.append(PressureSample(t[k], t[k] + 0.005, pressure))

    r_usbl = sc.usbl_sigma**2 * np.eye(2)
    for k in range(sc.usbl_every, n, sc.usbl_every):
        z = pos[k, :2] + rng.normal(0.0, sc.usbl_sigma, 2)
        samples.append(UsblSample(t[k], t[k] + rng.uniform(*sc.usbl_delay), z, r_usbl))

    epochs = range(sc.camera_every, n, sc.camera_every)
    if sc.camera_source == "rendered":
        frames = rendered_tag_observations(sc, [(pos[k], c[k]) for k in epochs])
    else:
        frames = [tag_observations(sc, pos[k], c[k], rng) for k in epochs]
    for k, tags in zip(epochs, frames):
        samples.append(CameraSample(t[k], t[k] + sc.camera_latency, tags))

    priors = [calibrated(tag, calibration_rng) if sc.calibration_error else tag for tag in sc.tags]
    samples.sort(key=lambda s: s.t_arrival)
    return NavRun(sc, t, pos, c, vel, bg, ba, bp, samples, priors, dt)


def with_dvl_outliers(
    run: NavRun, hit, seed: int, magnitude: tuple[float, float] = (1.0, 3.0)
) -> tuple[list, int]:
    """The run's samples with the DVL samples for which ``hit(sample)`` is true replaced by outliers
    (random direction, magnitude uniform in ``magnitude`` m/s); returns (samples, outliers)."""
    rng = np.random.default_rng(seed)
    samples, n_out = [], 0
    for s in run.samples:
        if isinstance(s, DvlSample) and hit(s):
            d = rng.normal(size=3)
            s = replace(s, velocity=s.velocity + d / np.linalg.norm(d) * rng.uniform(*magnitude))
            n_out += 1
        samples.append(s)
    return samples, n_out


# ----------------------------------------------------------------------------- harness
@dataclass
class FilterRun:
    """A service run over a NavRun, sampled at epochs: errors are truth ⊟ estimate over
    (δp, δθ, δv)."""

    t: np.ndarray
    error: np.ndarray  # (K, 9)
    covariance: np.ndarray  # (K, 9, 9)
    events: list  # InnovationEvent, in fusion order
    service: object

    @property
    def nees(self) -> np.ndarray:
        return np.einsum(
            "ki,ki->k", self.error, np.linalg.solve(self.covariance, self.error[..., None])[..., 0]
        )


def nav_error(run: NavRun, k: int, f) -> np.ndarray:
    """truth ⊟ estimate in the filter's tangent (left attitude error, velocity in n)."""
    return np.concatenate(
        [run.position[k] - f.x.p[0], so3.log(run.c_b_n[k] @ f.x.c[0].T), run.velocity[k] - f.x.v[0]]
    )


def run_service(
    run: NavRun,
    config,
    p0: np.ndarray,
    seed: int = 0,
    epoch: float = 1.0,
    initial_error: np.ndarray | None = None,
    samples: list | None = None,
    hook=None,
) -> FilterRun:
    """Initialise a LocalizationService at t=0 off the truth by a draw from P0 (or
    ``initial_error``), feed it ``samples`` (default: the run's), and record its error at every
    ``epoch``.

    ``hook(service, t)`` runs after each epoch (tests use it to inject faults).
    """
    from icedock.estimation.service import LocalizationService

    svc = LocalizationService(config, run.tag_priors, run.scenario.camera)
    err0 = (
        np.random.default_rng(seed).multivariate_normal(np.zeros(9), p0)
        if initial_error is None
        else initial_error
    )
    svc.initialize(
        0.0,
        run.position[0] - err0[:3],
        so3.exp(-err0[3:6]) @ run.c_b_n[0],
        p0,
        run.velocity[0] - err0[6:9],
    )
    events: list = []
    svc.listeners.append(events.append)
    for s in run.samples if samples is None else samples:
        svc.push(s)
    ts, errs, covs = [], [], []
    for big_t in np.arange(epoch, run.t[-1] - config.fusion_lag + 1e-9, epoch):
        svc.advance(big_t + config.fusion_lag + 1e-6)
        f = svc.filter
        k = run.index(f.t)
        ts.append(f.t)
        errs.append(nav_error(run, k, f))
        covs.append(f.p[:9, :9].copy())
        if hook is not None:
            hook(svc, f.t)
    return FilterRun(np.array(ts), np.array(errs), np.array(covs), events, svc)
