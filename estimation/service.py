"""The localization service the behaviors and the runtime consume.

Feed it sensor samples with :meth:`LocalizationService.push` as they arrive, call
:meth:`~LocalizationService.advance` with the current time, read :meth:`estimate` and
:meth:`health`.  It never sees simulator truth: only samples, the tags' calibrated priors, the
camera model and the nominal vehicle's limits.

Time handling.  Samples are fused in time-of-validity order, ``fusion_lag`` seconds behind the
current time, so samples that arrive out of order or a little late (a camera frame after the
detector) are fused at their own time.  A sample older than the filter when it arrives is
rejected as stale — except USBL fixes and the dock switch's reports, which the delay buffers
exist for.  A sample with a non-finite time, or valid after it arrived, is refused when pushed
(``invalid_time``, ``future``).  :meth:`estimate` predicts the lagged filter forward through the
IMU samples already received.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import math
import operator
from collections import defaultdict, deque
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from icedock.contracts import (
    GRAVITY,
    CalibrationPrior,
    CameraModel,
    CameraSample,
    DockContactSample,
    DvlSample,
    ImuSample,
    PoseEstimate,
    PressureSample,
    Sample,
    TagObservation,
    TagPrior,
    UsblSample,
    UsblTransceiverPrior,
    WaterTrackSample,
    euler_to_matrix,
    matrix_to_euler,
    quad_size,
    wrap_angle,
)
from icedock.estimation.config import LocalizationConfig
from icedock.estimation.consensus import PositionConsensus, VelocityConsensus
from icedock.estimation.delay import DisplacementBuffer
from icedock.estimation.filter import NavFilter
from icedock.estimation.ins import (
    BA,
    BG,
    BP,
    BPR,
    CA,
    CW,
    DA,
    DS,
    E_BA,
    E_BG,
    E_BP,
    E_CW,
    E_POS,
    E_VEL,
    NAV_DIM,
    POS,
    UT,
    UY,
    VEL,
    YAW,
    NavState,
    ProcessNoise,
    dead_reckon,
    level_from_specific_force,
)
from icedock.estimation.markers import (
    CalibratedTag,
    TagMeasurement,
    calibrated_observation,
    levelled_pose_from_tags,
)
from icedock.estimation.output import CorrectionBlend
from icedock.estimation.ukf import Innovation, ManifoldUKF
from icedock.estimation.updates import (
    chi2_threshold,
    dvl_model,
    implausible_speed_increase,
    pressure_jacobian,
    pressure_model,
    usbl_jacobian,
    usbl_model,
    velocity_model,
    zero_velocity_jacobian,
)
from numpy.typing import ArrayLike

# A tag of a camera frame as fused: (calibrated observation and its noise, prior, marker slot).
_FrameTag = tuple[CalibratedTag, TagPrior, int]
# estimate()'s cache: (filter state, queued IMU samples, _predict_through's result for them).
_Prediction = tuple[
    NavState, tuple[ImuSample, ...], tuple[NavState, float, float, ImuSample | None]
]


@dataclass(frozen=True)
class InnovationEvent:
    """One evaluated measurement: what a recorder or a consistency test listens to."""

    sensor: str
    t_valid: float
    nis: float
    dof: int
    accepted: bool
    reason: str  # "ok", "consensus", "reinit", or the rejection reason


@dataclass(frozen=True)
class Reanchoring:
    """One re-initialisation from tags, with what justified it and what it moved."""

    t: float
    nis: float  # of the frame before re-anchoring
    dof: int
    tags: int
    position_shift_m: float
    heading_shift_deg: float
    depth_shift_m: float
    pressure_offset_released: bool


@dataclass
class NisStats:
    """Running NIS statistics of one sensor's evaluated measurements (the consistency check)."""

    count: int = 0
    nis_sum: float = 0.0
    dof_sum: int = 0
    last: float = float("nan")

    @property
    def mean_normalized(self) -> float:
        """Σ NIS / Σ dof, 1 for a consistent filter."""
        return self.nis_sum / self.dof_sum if self.dof_sum else float("nan")


@dataclass(frozen=True)
class Health:
    """A snapshot of how the service is doing, for the recording, the judge and the tests."""

    t: float
    initialized: bool
    tags_in_view: tuple[int, ...]
    usbl_age: float  # s since the time of validity of the last fused USBL fix (inf if none)
    nis: dict[str, NisStats]
    accepted: dict[str, int]
    rejected: dict[str, dict[str, int]]  # sensor → reason → count
    reinitializations: int
    covariance_repairs: int


@dataclass
class _Counters:
    accepted: defaultdict[str, int] = field(default_factory=lambda: defaultdict(int))
    rejected: defaultdict[str, defaultdict[str, int]] = field(
        default_factory=lambda: defaultdict(lambda: defaultdict(int))
    )
    nis: defaultdict[str, NisStats] = field(default_factory=lambda: defaultdict(NisStats))


@dataclass
class _VelocityStream:
    """One of the DVL's velocity streams: its consensus, the time its acceleration bound counts
    from (the last fused sample, or the start), and when a sample of it was last fused."""

    consensus: VelocityConsensus
    last_t: float = -np.inf
    fused_t: float = -np.inf


@dataclass(frozen=True)
class _RestStart:
    """A start at rest (:meth:`LocalizationService.start_at_rest`): when, where, the heading, and
    the 9×9 prior its 1σ are read from."""

    t: float
    position: np.ndarray
    yaw: float
    covariance: np.ndarray


def _finite(*arrays: ArrayLike) -> bool:
    return all(np.isfinite(a).all() for a in arrays)


TIME_QUANTUM_S = 1e-6
# m/s, above sound in any water (1450-1560 m/s in the sea): a USBL fix further from its
# transceiver than this times the longest delay came from no ping
MAX_SOUND_SPEED = 1600.0


def time_tick(t: float) -> int:
    """``t`` in whole microseconds: which samples have arrived, which are due for fusion and
    which go first are decided on these, so that a time exactly at a boundary stays on its side
    whatever round-off it carries (the runtime's summed clock, a log's or a ROS bag's
    nanosecond stamps)."""
    return round(t / TIME_QUANTUM_S)


class LocalizationService:
    """Sensor samples in, pose estimate and health out (see the module docstring)."""

    def __init__(
        self,
        config: LocalizationConfig,
        tag_priors: list[TagPrior],
        camera: CameraModel,
        max_acceleration: tuple[float, float, float] | None = None,
        calibration: CalibrationPrior = CalibrationPrior(),
    ):
        self.cfg = config
        self.priors = {p.tag_id: p for p in tag_priors}
        self.calibration = calibration
        # None: the fixes' survey is taken as exact (a 0.1 mm / 1 µrad floor keeps the states'
        # covariance definite, as for a tag told exactly)
        self.transceiver = calibration.usbl_transceiver or UsblTransceiverPrior(np.zeros(3))
        self._usbl_model = usbl_model(self.transceiver.position)
        self.camera = camera
        self.max_acceleration = np.asarray(
            max_acceleration if max_acceleration is not None else config.dvl.max_acceleration, float
        )
        self.ukf = ManifoldUKF(config.ukf.alpha, config.ukf.beta, config.ukf.kappa)
        self.noise = ProcessNoise(config.imu, config.pressure, config.water_track)
        self.filter: NavFilter | None = None
        self.listeners: list[Callable[[InnovationEvent], None]] = []
        # fn(sensor, reason, t_valid) for a sample refused before any innovation (stale, invalid,
        # disabled, ...): the log a recording shows beside the innovations
        self.rejection_listeners: list[Callable[[str, str, float], None]] = []
        # (t_arrival, seq, sample) not yet arrived at the current time
        self._inbox: list[tuple[float, int, Sample]] = []
        # (t_valid, not IMU, seq, sample) arrived, waiting for the fusion horizon
        self._ready: list[tuple[int, bool, int, Sample]] = []  # (µs of validity, …)
        self._seq = itertools.count()
        self._now = -np.inf
        self._count = _Counters()
        self._last_t: dict[str, float] = {}
        self._last_imu: ImuSample | None = None
        self._prediction: _Prediction | None = None  # estimate()'s, see _Prediction
        self._alignment_imu: deque[ImuSample] = deque()
        self._last_tags: CameraSample | None = None  # newest camera frame with known tags
        self._tags_in_view: tuple[int, ...] = ()
        self._tags_t = -np.inf
        self._last_usbl_t = -np.inf
        self._usbl_buffer = DisplacementBuffer(
            config.usbl.max_delay + config.fusion_lag, config.imu.rate
        )
        self._velocity_buffer = DisplacementBuffer(
            config.zero_velocity.max_delay + config.fusion_lag, config.imu.rate, dim=3
        )
        # the switch's unbroken run of "closed" reports: since when, the latest, and how many
        # zero-velocity updates in a row the χ² gate has refused
        self._closed_since: float | None = None
        self._last_switch_t = -np.inf
        self._still_rejections = 0
        self._usbl_consensus = PositionConsensus(
            config.usbl.consensus_count, config.usbl.consensus_window, config.usbl.gate_probability
        )
        # the DVL's two velocity streams, over ground and through the water: each has its own
        # consensus and its own last fused time (the acceleration bound's interval)
        self._velocity_streams = {
            name: _VelocityStream(
                VelocityConsensus(
                    config.dvl.consensus_count,
                    config.dvl.consensus_window,
                    self.max_acceleration + config.dvl.acceleration_margin,
                )
            )
            for name in ("dvl", "water_track")
        }
        self.reanchorings: list[Reanchoring] = []
        self._blend = CorrectionBlend(config.usbl.blend_time_constant)
        self._rest: _RestStart | None = None  # a start at rest, see start_at_rest

    # ================================================================== public API
    def push(self, sample: Sample) -> None:
        """Hand over a sample (any type, in arrival order).  A sample with no place in time is
        refused here, before it could enter the queues ordered by time: a non-finite time of
        arrival or validity (``invalid_time``), or a time of validity after its arrival
        (``future``: nothing is measured before it is true).  A sample whose arrival is still
        ahead waits for it, however far ahead.  A sample whose fields are not what its type
        says (text for a number, two components for three) is refused as ``malformed``; an
        object that is no sensor sample at all is the caller's error (TypeError)."""
        if not isinstance(sample, _FUSED_TYPES):
            raise TypeError(f"not a sensor sample the estimator fuses: {sample!r:.80}")
        if not _well_formed(sample):
            return self._reject(sensor_name(sample), "malformed", _time_or_nan(sample))
        if not (np.isfinite(sample.t_arrival) and np.isfinite(sample.t_valid)):
            return self._reject(sensor_name(sample), "invalid_time", sample.t_valid)
        if time_tick(sample.t_valid) > time_tick(sample.t_arrival):
            return self._reject(sensor_name(sample), "future", sample.t_valid)
        heapq.heappush(self._inbox, (sample.t_arrival, next(self._seq), sample))

    def advance(self, t: float) -> None:
        """Fuse everything that has arrived by t, in time-of-validity order, up to
        t − fusion_lag (after aligning, on the first call at or after a start at rest)."""
        rest = self._rest
        if rest is not None and time_tick(t) >= time_tick(rest.t):
            self._rest = None
            self._start_from_rest(rest)
        self._receive(t)
        self._fuse_until(t - self.cfg.fusion_lag)

    def _receive(self, t: float) -> None:
        self._now = max(self._now, t)
        now = time_tick(t)
        while self._inbox and time_tick(self._inbox[0][0]) <= now:
            _, seq, s = heapq.heappop(self._inbox)
            # At equal times of validity the IMU goes first: predict to t, then update at t.
            key = (time_tick(s.t_valid), not isinstance(s, ImuSample), seq, s)
            heapq.heappush(self._ready, key)

    def _fuse_until(self, horizon: float) -> None:
        due = time_tick(horizon)
        while self._ready and self._ready[0][0] <= due:
            self._process(heapq.heappop(self._ready)[-1])

    @property
    def initialized(self) -> bool:
        """Whether a pose was given or aligned: before that there is no estimate."""
        return self.filter is not None

    def initialize(
        self,
        t: float,
        position: ArrayLike,
        c_b_n: ArrayLike,
        covariance: np.ndarray,
        velocity_n: ArrayLike = (0.0, 0.0, 0.0),
        gyro_bias: ArrayLike = (0.0,) * 3,
    ) -> None:
        """Start from a given pose; ``covariance`` is 9×9 over (δp, δθ, δv) (δθ in n)."""
        imu = self.cfg.imu
        p0 = np.zeros((NAV_DIM, NAV_DIM))
        p0[:9, :9] = start_covariance(covariance)
        p0[BG, BG] = imu.gyro_bias_sigma**2 * np.eye(3)
        p0[BA, BA] = imu.accel_bias_sigma**2 * np.eye(3)
        p0[BP, BP] = self.cfg.pressure.offset_sigma**2
        p0[BPR, BPR] = self.cfg.pressure.offset_rate_sigma**2
        p0[UT, UT] = max(self.transceiver.sigma_position, 1e-4) ** 2 * np.eye(2)
        p0[UY, UY] = max(self.transceiver.sigma_heading, 1e-6) ** 2
        p0[DA, DA] = max(self.calibration.dvl_alignment_sigma, 1e-6) ** 2 * np.eye(3)
        p0[DS, DS] = max(self.cfg.dvl.scale_sigma, 1e-6) ** 2
        p0[CA, CA] = max(self.calibration.camera_alignment_sigma, 1e-6) ** 2 * np.eye(3)
        p0[CW, CW] = max(self.cfg.water_track.current_sigma, 1e-6) ** 2 * np.eye(2)
        x = NavState.single(c_b_n, position, velocity_n, gyro_bias)
        self.filter = NavFilter(
            self.ukf,
            self.noise,
            t,
            x,
            p0,
            schmidt_markers=self.cfg.markers.mode == "schmidt",
            jacobian_predict=self.cfg.ukf.propagation == "jacobian",
        )
        self._usbl_buffer.reset(t)
        self._velocity_buffer.reset(t)
        for stream in self._velocity_streams.values():
            stream.last_t = t
        self._blend.reset()

    def start_at_rest(
        self, t: float, position: ArrayLike, yaw: float, covariance: np.ndarray
    ) -> None:
        """Start at ``t`` by aligning (:meth:`align`) over the samples of a vehicle resting
        until then, at the given position and heading; ``covariance`` (9×9, as for
        :meth:`initialize`) gives their 1σ (δp's first and δψ's diagonal entries; the velocity
        is the standstill's, as :meth:`align` takes it), and is the start if no IMU sample came.

        A vehicle that leaves its dock has rested in it with the INS running.  Started instead
        from a prior levelled only to the dock's fit (1°), gravity leaks 0.17 m/s² of
        velocity uncertainty per degree into the first seconds without a velocity aid, and the
        first delayed USBL fix is taken as a sideways velocity (docs/localization.md, "A start
        at rest").  Levelled from the accelerometer it is known to the bias over g.
        """
        self._rest = _RestStart(
            t, np.asarray(position, float), float(yaw), start_covariance(covariance)
        )

    def _start_from_rest(self, rest: _RestStart) -> None:
        self._receive(rest.t)
        self._fuse_until(rest.t)
        sigma = np.sqrt(np.diag(rest.covariance))
        if self._alignment_window(rest.t):
            self.align(rest.t, rest.position, float(sigma[0]), rest.yaw, float(sigma[5]))
        else:
            c_start = euler_to_matrix(0.0, 0.0, rest.yaw)
            self.initialize(rest.t, rest.position, c_start, rest.covariance)

    def _alignment_window(self, t: float) -> list[ImuSample]:
        return [s for s in self._alignment_imu if s.t_valid >= t - self.cfg.alignment_duration]

    def align(
        self,
        t: float,
        position: ArrayLike,
        sigma_position: float,
        heading: float | None = None,
        sigma_heading: float | None = None,
    ) -> None:
        """Self-alignment from a standstill over the last ``alignment_duration`` s before t.

        Roll and pitch from the mean specific force, the gyro bias from the mean rate (no Earth
        rate is modelled), heading as given or else from the tags of the newest camera frame.
        The levelling error is the accelerometer bias over g, which sets the attitude 1σ.
        """
        self._receive(t)
        self._fuse_until(t)
        window = self._alignment_window(t)
        if not window:
            raise RuntimeError("alignment needs IMU samples from a standstill")
        accel = np.mean([s.accel for s in window], axis=0)
        gyro = np.mean([s.gyro for s in window], axis=0)
        roll, pitch = level_from_specific_force(accel)
        if heading is None:
            if self._last_tags is None:
                raise RuntimeError(
                    "alignment without a heading needs a camera frame with known tags"
                )
            usable = self._usable_tags(self._last_tags, count=False)
            pose = levelled_pose_from_tags(
                [c.observation for c, _ in usable],
                [p for _, p in usable],
                self.camera,
                roll,
                pitch,
                [c.sigma_px for c, _ in usable],
            )
            if pose is None:
                raise RuntimeError("the tags in view do not give a pose")
            heading = float(matrix_to_euler(pose[1])[2])
            sigma_heading = (
                self.cfg.markers.reinit_sigma_yaw if sigma_heading is None else sigma_heading
            )
        if sigma_heading is None:
            raise ValueError("a given heading needs its sigma_heading")
        imu = self.cfg.imu
        duration = max(window[-1].t_valid - window[0].t_valid, 1.0 / imu.rate)
        sigma_level = (
            np.hypot(imu.accel_bias_sigma, imu.accel_noise_density / np.sqrt(duration)) / GRAVITY
        )
        cov = np.diag(
            [sigma_position**2] * 3 + [sigma_level**2] * 2 + [sigma_heading**2] + [1e-4] * 3
        )
        self.initialize(
            window[-1].t_valid, position, euler_to_matrix(roll, pitch, heading), cov, gyro_bias=gyro
        )
        self._require().p[BG, BG] = (
            imu.gyro_noise_density**2 / duration + imu.gyro_bias_walk**2 * duration
        ) * np.eye(3)
        self._last_imu = window[-1]

    def estimate(self) -> PoseEstimate:
        """The pose now: the lagged filter predicted through the IMU samples already received.

        The runtime asks at 50 Hz and behaviours ask again within the same tick, so the
        prediction is kept with the filter state and the queued IMU samples it was made from,
        and reused while neither changes (the filter replaces its state on every predict and
        update, so identity is the test).  The covariance is read afresh on every call.
        """
        f = self._require()
        queued = tuple(
            s
            for tv, _, _, s in sorted(self._ready)
            if tv > time_tick(f.t) and isinstance(s, ImuSample)
        )
        cached = self._prediction
        if (
            cached is None
            or cached[0] is not f.x
            or len(cached[1]) != len(queued)
            or not all(map(operator.is_, cached[1], queued))
        ):
            self._prediction = cached = (f.x, queued, self._predict_through(f, queued))
        x, t, q_dt, imu = cached[2]
        gyro = imu.gyro if imu is not None else np.zeros(3)
        c = x.c[0]
        position, covariance = self._blend.output(
            t,
            x.p[0].copy(),
            (f.p[:9, :9] + self.noise(q_dt)[:9, :9]) if q_dt else f.p[:9, :9].copy(),
        )
        return PoseEstimate(
            t=t,
            position=position,
            c_b_n=c.copy(),
            velocity_b=c.T @ x.v[0],
            angular_rate_b=gyro - x.e[0, E_BG],
            covariance=covariance,
        )

    def _predict_through(
        self, f: NavFilter, queued: tuple[ImuSample, ...]
    ) -> tuple[NavState, float, float, ImuSample | None]:
        """(x, t, Σdt, last sample used): the filter's vehicle state mechanised through ``queued``.

        Samples at a time already reached (duplicates), non-finite or out of range are skipped,
        as fusion will skip them.
        """
        gyro = np.array([s.gyro for s in queued], dtype=float).reshape(-1, 3)
        accel = np.array([s.accel for s in queued], dtype=float).reshape(-1, 3)
        usable = self.cfg.imu.in_range(gyro, accel)
        used, times = [], [f.t]
        for i, s in enumerate(queued):
            if s.t_valid > times[-1] and usable[i]:
                used.append(i)
                times.append(s.t_valid)
        if not used:
            return f.x.vehicle(), f.t, 0.0, self._last_imu
        x = dead_reckon(f.x.vehicle(), gyro[used], accel[used], np.diff(times))
        return x, times[-1], times[-1] - f.t, queued[used[-1]]

    def pressure_offset(self) -> tuple[float, float]:
        """(estimate, 1σ) of the atmospheric-pressure offset state δp_atm, Pa: what the filter
        believes the barometric drift to be (plotted beside depth in a recording)."""
        f = self._require()
        return float(f.x.e[0, E_BP]), float(np.sqrt(f.p[BP, BP]))

    def held_correction(self) -> np.ndarray:
        """Filter minus published position (m, n/e/d): the USBL corrections the output blend
        still holds back, as of the last :meth:`estimate` (plotted in a recording)."""
        return self._blend.offset.copy()

    def health(self) -> Health:
        """Counters and statistics so far (a copy: later samples do not change it)."""
        c = self._count
        t = self.filter.t if self.filter else self._now
        in_view = self._tags_in_view if t - self._tags_t <= self.cfg.markers.view_timeout else ()
        return Health(
            t=t,
            initialized=self.initialized,
            tags_in_view=in_view,
            usbl_age=t - self._last_usbl_t,
            nis={k: NisStats(v.count, v.nis_sum, v.dof_sum, v.last) for k, v in c.nis.items()},
            accepted=dict(c.accepted),
            rejected={k: dict(v) for k, v in c.rejected.items()},
            reinitializations=len(self.reanchorings),
            covariance_repairs=self.ukf.repairs,
        )

    # ================================================================== dispatch
    def _require(self) -> NavFilter:
        if self.filter is None:
            raise RuntimeError(
                "the localization service is not initialised (initialize() or align())"
            )
        return self.filter

    def _reject(self, sensor: str, reason: str, t_valid: float) -> None:
        self._count.rejected[sensor][reason] += 1
        for listener in self.rejection_listeners:
            listener(sensor, reason, t_valid)

    def _record(
        self, sensor: str, t_valid: float, nis: float, dof: int, accepted: bool, reason: str
    ) -> None:
        stats = self._count.nis[sensor]
        stats.count, stats.nis_sum, stats.dof_sum, stats.last = (
            stats.count + 1,
            stats.nis_sum + nis,
            stats.dof_sum + dof,
            nis,
        )
        if accepted:
            self._count.accepted[sensor] += 1
        else:
            self._count.rejected[sensor][reason] += 1
        event = InnovationEvent(sensor, t_valid, nis, dof, accepted, reason)
        for listener in self.listeners:
            listener(event)

    def _process(self, s: Sample) -> None:
        if isinstance(s, ImuSample):
            return self._imu(s)
        aiding = _aiding(s)
        sensor = aiding.name
        if sensor not in self.cfg.sensors:
            return self._reject(sensor, "disabled", s.t_valid)
        if not aiding.valid(s):  # before anything is done at its time, or it marks it used
            return self._reject(sensor, "invalid", s.t_valid)
        if self.filter is None:
            return self._collect_for_alignment(sensor, s)
        if s.t_valid == self._last_t.get(sensor):
            return self._reject(sensor, "duplicate", s.t_valid)
        if not aiding.delayed:
            if s.t_valid < self.filter.t - 1e-9:
                return self._reject(sensor, "stale", s.t_valid)
            self._sync_to(s.t_valid)
        self._last_t[sensor] = s.t_valid
        saved = self.filter.snapshot()
        try:
            aiding.update(self, s)
        except (np.linalg.LinAlgError, FloatingPointError, OverflowError):
            # well-formed numbers the arithmetic cannot carry (a σ of 1e-6 px, a fix 1e9 m
            # out): refused and counted, the filter as it was, never an exception out of it
            self.filter.restore(saved)
            self._reject(sensor, "numerical", s.t_valid)

    def _collect_for_alignment(self, sensor: str, s: Sample) -> None:
        if isinstance(s, ImuSample):  # finite and in order (checked by _imu)
            self._alignment_imu.append(s)
            while (
                self._alignment_imu
                and self._alignment_imu[0].t_valid < s.t_valid - self.cfg.alignment_duration
            ):
                self._alignment_imu.popleft()
        elif isinstance(s, CameraSample) and self._usable_tags(s, count=False):
            self._last_tags = s
        else:
            self._reject(sensor, "uninitialized", s.t_valid)

    # ================================================================== prediction
    def _imu(self, s: ImuSample) -> None:
        """The prediction: every IMU sample, before or after alignment (it is not an aiding)."""
        if not _finite(s.gyro, s.accel):
            return self._reject("imu", "invalid", s.t_valid)
        if not self.cfg.imu.in_range(s.gyro, s.accel):
            return self._reject("imu", "out_of_range", s.t_valid)
        # after the newest sample taken, during the rest's alignment as after it
        window = self._alignment_imu
        last = self.filter.t if self.filter is not None else window[-1].t_valid if window else None
        dt = s.t_valid - last if last is not None else np.inf
        if dt <= 0.0:
            return self._reject("imu", "duplicate" if dt == 0.0 else "stale", s.t_valid)
        if self.filter is None:
            return self._collect_for_alignment("imu", s)
        self._predict(s, dt)
        self._last_imu = s
        self._count.accepted["imu"] += 1

    def _predict(self, s: ImuSample, dt: float) -> None:
        f = self._require()
        p_before, v_before = f.x.p[0, :2].copy(), f.x.v[0].copy()
        f.predict(s.gyro, s.accel, dt)
        self._usbl_buffer.push(f.t, f.x.p[0, :2] - p_before)
        self._velocity_buffer.push(f.t, f.x.v[0] - v_before)

    def _sync_to(self, t: float) -> None:
        """Predict exactly to a measurement's time of validity, holding the last IMU sample."""
        dt = t - self._require().t
        if dt > self.cfg.sync_tolerance and self._last_imu is not None:
            self._predict(self._last_imu, dt)

    # ================================================================== updates
    def _dvl(self, s: DvlSample) -> None:
        if not s.bottom_lock:
            return self._reject("dvl", "no_bottom_lock", s.t_valid)
        self._fuse_velocity("dvl", s)

    def _water_track(self, s: WaterTrackSample) -> None:
        self._fuse_velocity("water_track", s)

    def _fuse_velocity(self, name: str, s: DvlSample | WaterTrackSample) -> None:
        """A DVL velocity, over ground (``dvl``) or through the water (``water_track``), through
        the DVL's checks: the paper's jump rule alone, or the acceleration bound, the χ² gate
        and the consensus that tells a drifted filter from a bad sample."""
        f, cfg, stream = self._require(), self.cfg.dvl, self._velocity_streams[name]
        water = name == "water_track"
        gyro = self._last_imu.gyro if self._last_imu is not None else np.zeros(3)
        h, r = dvl_model(gyro, np.asarray(cfg.position_b), water), s.sigma**2 * np.eye(3)
        innov, a = f.innovation(h, s.velocity, r)
        nis = innov.nis
        z_pred = s.velocity - innov.nu
        reason = "ok"
        if cfg.jump_mps is not None:  # the paper's rule alone (paper-replica)
            if np.linalg.norm(s.velocity) - np.linalg.norm(z_pred) > cfg.jump_mps:
                return self._record(name, s.t_valid, nis, 3, False, "jump")
        elif implausible_speed_increase(
            s.velocity, z_pred, innov.S, s.t_valid - stream.last_t, cfg, self.max_acceleration
        ):
            return self._record(name, s.t_valid, nis, 3, False, "implausible_acceleration")
        elif nis > chi2_threshold(cfg.gate_probability, 3):
            stream.consensus.add(s.t_valid, s.velocity, s.sigma)
            if not stream.consensus.agree(s.t_valid):
                return self._record(name, s.t_valid, nis, 3, False, "chi2")
            reason = "consensus"
        elif stream.consensus.continued_by(s.t_valid, s.velocity, s.sigma):
            reason = "consensus"
        if reason != "ok":
            # A physically coherent stream the filter rejected says what the filter has wrong,
            # and it says so before the sample is fused, or the gain would spread the surprise
            # over whatever it believes least (the tilt, through g·δθ).  That is the velocity
            # (a stop on the cone, or a velocity gone wrong), unless bottom track holds it
            # (fused since this stream began to disagree): then the current changed.
            surprise = f.x.c[0] @ np.outer(innov.nu, innov.nu) @ f.x.c[0].T
            since = min((r[0] for r in stream.consensus.recent(s.t_valid)), default=s.t_valid)
            if water and self._velocity_streams["dvl"].fused_t >= since:
                f.p[CW, CW] += surprise[:2, :2]
            else:
                f.p[VEL, VEL] += surprise
            innov, a = f.innovation(h, s.velocity, r)
        stream.consensus.clear()
        f.correct(innov, a)
        stream.last_t = stream.fused_t = s.t_valid
        self._record(name, s.t_valid, nis, 3, True, reason)

    def _pressure(self, s: PressureSample) -> None:
        f, cfg = self._require(), self.cfg.pressure
        innov, a = f.linear_innovation(
            pressure_model(cfg),
            pressure_jacobian(cfg),
            np.array([s.pressure]),
            np.array([[cfg.sigma**2]]),
        )
        nis = innov.nis
        if nis > chi2_threshold(cfg.gate_probability, 1):
            return self._record("pressure", s.t_valid, nis, 1, False, "chi2")
        f.correct(innov, a)
        self._record("pressure", s.t_valid, nis, 1, True, "ok")

    def _usbl(self, s: UsblSample) -> None:
        f, cfg = self._require(), self.cfg.usbl
        offset = np.asarray(s.position) - self.transceiver.position[:2]
        if np.hypot(*offset) > cfg.max_delay * MAX_SOUND_SPEED:  # further than sound goes
            return self._reject("usbl", "out_of_range", s.t_valid)
        d_then = self._usbl_buffer.at(s.t_valid)
        if d_then is None:
            return self._reject("usbl", "too_old", s.t_valid)
        d_now = self._usbl_buffer.total
        z = np.asarray(s.position) + d_now - d_then  # paper eq. 2
        imu = self._last_imu
        f_b = np.zeros(3) if imu is None else np.asarray(imu.accel) - f.x.e[0, E_BA]
        jac = usbl_jacobian(
            f.x, self.transceiver.position, f.t - s.t_valid, f.x.c[0], f.x.c[0] @ f_b
        )
        innov, a = f.linear_innovation(self._usbl_model, jac, z, np.asarray(s.covariance))
        nis = innov.nis
        if nis <= chi2_threshold(cfg.gate_probability, 2):
            self._usbl_consensus.clear()
            reason = "ok"
        else:
            self._usbl_consensus.add(s.t_valid, s.position, s.covariance, d_then)
            if not self._usbl_consensus.agree(s.t_valid):
                return self._record("usbl", s.t_valid, nis, 2, False, "chi2")
            # The filter is wrong, not the fixes: admit the discrepancy, then fuse.
            f.p[:2, :2] += np.outer(innov.nu, innov.nu)
            self._usbl_consensus.clear()
            innov, a = f.linear_innovation(self._usbl_model, jac, z, np.asarray(s.covariance))
            reason = "consensus"
        before = f.x.p[0].copy()
        f.correct(innov, a)
        if reason == "ok":  # a consensus fix corrects a filter gone wrong: the vehicle must know
            self._blend.hold(f.x.p[0] - before)
        self._last_usbl_t = max(self._last_usbl_t, s.t_valid)
        self._record("usbl", s.t_valid, nis, 2, True, reason)

    def _dock_contact(self, s: DockContactSample) -> None:
        """A zero-velocity update while the end-stop switch holds the vehicle
        (:class:`~icedock.estimation.config.ZeroVelocityConfig`).

        The report is late by the dock's link, so it is fused as USBL fixes are: the velocity
        change the INS integrated since its time of validity stands for the zero then
        (:func:`~icedock.estimation.updates.zero_velocity_jacobian`).  Reports before the
        switch has been held closed for ``hold`` s are not an update (the hull still bounces).
        """
        cfg = self.cfg.zero_velocity
        if s.t_valid < self._last_switch_t:
            return self._reject("dock_contact", "stale", s.t_valid)
        since = self._closed_since
        if since is None or s.t_valid - self._last_switch_t > cfg.max_gap:
            since = s.t_valid  # a new run of closed reports starts here (if this one is)
            self._still_rejections = 0
        self._last_switch_t = s.t_valid
        self._closed_since = since if s.closed else None
        if not s.closed or s.t_valid - since < cfg.hold:
            return
        f = self._require()
        v_then = self._velocity_buffer.at(s.t_valid)
        if v_then is None:
            return self._reject("dock_contact", "too_old", s.t_valid)
        imu = self._last_imu
        f_b = np.zeros(3) if imu is None else np.asarray(imu.accel) - f.x.e[0, E_BA]
        jac = zero_velocity_jacobian(f.t - s.t_valid, f.x.c[0], f.x.c[0] @ f_b)
        z, r = self._velocity_buffer.total - v_then, cfg.sigma**2 * np.eye(3)
        innov, a = f.linear_innovation(velocity_model, jac, z, r)
        nis, reason = innov.nis, "ok"
        if nis > chi2_threshold(cfg.gate_probability, 3):
            self._still_rejections += 1
            if self._still_rejections < cfg.consensus_count:
                return self._record("dock_contact", s.t_valid, nis, 3, False, "chi2")
            reason = "consensus"
        elif self._still_rejections:
            reason = "consensus"  # through the gate after refusals: the covariance grew into it
        if reason == "consensus":
            # A hull pressed on a fixed stop is still: the filter's velocity is what is wrong,
            # not its tilt (as for the DVL's consensus).
            f.p[VEL, VEL] += np.outer(innov.nu, innov.nu)
            innov, a = f.linear_innovation(velocity_model, jac, z, r)
            reason = "consensus"
        self._still_rejections = 0
        f.correct(innov, a)
        self._record("dock_contact", s.t_valid, nis, 3, True, reason)

    def _usable_tags(
        self, s: CameraSample, count: bool = True
    ) -> list[tuple[CalibratedTag, TagPrior]]:
        """The frame's known, unambiguous, finite detections, the detector's bias undone, with
        their noise (px), and their priors.

        Rejections are counted unless ``count`` is false (alignment re-reads a frame already
        seen).
        """
        reject = self._reject if count else (lambda sensor, reason, t_valid: None)
        for o in s.tags:
            if o.tag_id not in self.priors:
                reject("camera", "unknown_tag", s.t_valid)
        obs = [o for o in s.tags if o.tag_id in self.priors]
        ids = [o.tag_id for o in obs]
        twice = {
            i for i in ids if ids.count(i) > 1
        }  # one id decoded twice in a frame: trust neither
        usable = []
        for o in obs:
            p = self.priors[o.tag_id]
            if o.tag_id in twice:
                reject("camera", "ambiguous_id", s.t_valid)
            elif _well_formed_tag(o):
                usable.append(
                    (calibrated_observation(o, self.camera, self.cfg.markers.detector), p)
                )
            else:
                reject("camera", "invalid", s.t_valid)
        return usable

    def _camera(self, s: CameraSample) -> None:
        usable = self._usable_tags(s)
        if not usable:
            return
        f, cfg = self._require(), self.cfg.markers
        persistent = cfg.mode != "per_frame"
        # State order, then id: the posterior is the same whatever order the detector lists
        # the tags in (OpenCV's contour order changes from frame to frame), bit for bit.
        rank = {tag_id: i for i, tag_id in enumerate(f.marker_ids)} if persistent else {}
        usable.sort(key=lambda u: (rank.get(u[1].tag_id, len(rank)), u[1].tag_id))
        self._tags_in_view, self._tags_t = tuple(p.tag_id for _, p in usable), s.t_valid
        slots = [
            f.marker_ids.index(p.tag_id)
            if persistent and p.tag_id in f.marker_ids
            else f.augment(p)
            for _, p in usable
        ]
        frame = [(c, p, slot) for (c, p), slot in zip(usable, slots)]
        prior, final, a, dof = self._frame_innovation(frame)
        if prior.nis > chi2_threshold(cfg.gate_probability, dof) and len(frame) > 1:
            frame, prior, final, a, dof = self._drop_outlying_tags(frame, prior, final, a, dof)
        nis, reason = prior.nis, "ok"
        if nis > chi2_threshold(cfg.reinit_probability, dof) and len(frame) >= cfg.reinit_min_tags:
            obs, priors, sigmas = (
                [c.observation for c, _, _ in frame],
                [p for _, p, _ in frame],
                [c.sigma_px for c, _, _ in frame],
            )
            if self._reanchor(obs, priors, sigmas, nis, dof):
                prior, final, a, dof = self._frame_innovation(frame)
                nis, reason = prior.nis, "reinit"
        accepted = nis <= chi2_threshold(cfg.gate_probability, dof)
        if accepted:
            f.correct(final, a)
        if not persistent:
            f.marginalize(slots)
        self._record("camera", s.t_valid, nis, dof, accepted, reason if accepted else "chi2")

    def _frame_innovation(
        self, frame: list[_FrameTag], iterations: int | None = None
    ) -> tuple[Innovation, Innovation, np.ndarray, int]:
        """(prior, final innovation, active set, dof) of a frame's tags fused as one update."""
        meas = TagMeasurement(
            [c.observation for c, _, _ in frame],
            [p for _, p, _ in frame],
            self.camera,
            [c.sigma_px for c, _, _ in frame],
            [c.pull_sigma_px for c, _, _ in frame],
        )
        its = self.cfg.markers.iterations if iterations is None else iterations
        prior, final, a = self._require().iterated_innovation(
            meas.h, meas.z, meas.r, [slot for _, _, slot in frame], its
        )
        return prior, final, a, len(meas.z)

    def _drop_outlying_tags(
        self,
        frame: list[_FrameTag],
        prior: Innovation,
        final: Innovation,
        a: np.ndarray,
        dof: int,
    ) -> tuple[list[_FrameTag], Innovation, Innovation, np.ndarray, int]:
        """A frame that fails its gate: drop the tags that fail on their own, if others pass.

        A rod or funnel arm over a tag's corner still lets it decode, with that corner pulled
        several pixels onto the occluder (docs/sensors.md): one such tag must not cost the
        frame, nor pass for a filter gone wrong.  When every tag fails alone, the filter is
        the suspect, and the frame goes on whole (to re-anchoring).
        """
        gate = chi2_threshold(self.cfg.markers.gate_probability, 8)
        keep = [u for u in frame if self._frame_innovation([u], iterations=0)[0].nis <= gate]
        if not keep or len(keep) == len(frame):
            return frame, prior, final, a, dof
        for _ in range(len(frame) - len(keep)):
            self._reject("camera", "tag_outlier", self._require().t)
        return (keep, *self._frame_innovation(keep))

    def _reanchor(
        self,
        obs: list[TagObservation],
        priors: list[TagPrior],
        sigmas: list[float],
        nis: float,
        dof: int,
    ) -> bool:
        """Re-initialise position and heading from the tags when the filter is too far off to
        linearise.

        Only what the tags pin down is reset: position and heading
        (:func:`~icedock.estimation.markers.levelled_pose_from_tags`, no initial guess but the
        filter's heading as a hint) become the tags' values with the configured σ and forget
        their correlations; the caller then fuses the same frame, now linearised near the
        truth, which narrows them to what the bearings really tell.  Roll and pitch stay the
        filter's, with their correlations: they are levelled by gravity to a few hundredths of
        a degree, while free PnP on a coplanar ring a few metres away is degrees off, and a
        0.3° tilt is 0.07 m/s² of false acceleration.  The velocity keeps its body-frame
        value (it and its covariance turn with the heading).  If the tags put the vehicle at
        another depth than the filter believed, the pressure offset that explained the
        pressure readings at the old depth was wrong: it is moved so that the pressure
        prediction is unchanged and released to its prior σ, with its rate.
        """
        f, cfg = self._require(), self.cfg.markers
        c_old = f.x.c[0]
        roll, pitch, yaw = matrix_to_euler(c_old)
        pose = levelled_pose_from_tags(obs, priors, self.camera, roll, pitch, sigmas, yaw_hint=yaw)
        if pose is None:
            return False
        position, c_tags = pose
        d_yaw = wrap_angle(matrix_to_euler(c_tags)[2] - yaw)
        turn = euler_to_matrix(0.0, 0.0, d_yaw)  # left (navigation-frame) rotation: heading only
        e = f.x.e.copy()
        depth_shift = position[2] - e[0, E_POS][2]
        position_shift = float(np.linalg.norm(position - e[0, E_POS]))
        e[0, E_POS] = position
        # the velocity and the current were learnt through body-frame measurements (the DVL's
        # two tracks), so both turn with the heading: P ← J P Jᵀ, J the identity but for them
        e[0, E_VEL] = turn @ e[0, E_VEL]
        e[0, E_CW] = turn[:2, :2] @ e[0, E_CW]
        f.p[VEL, :] = turn @ f.p[VEL, :]
        f.p[:, VEL] = f.p[:, VEL] @ turn.T
        f.p[CW, :] = turn[:2, :2] @ f.p[CW, :]
        f.p[:, CW] = f.p[:, CW] @ turn[:2, :2].T
        sig_p = cfg.reinit_sigma_position
        # with the tilt known the tags fix depth about as well as they are calibrated
        sig_depth = max(p.sigma_position for p in priors)
        release = depth_shift**2 > chi2_threshold(cfg.gate_probability, 1) * (
            f.p[2, 2] + sig_depth**2
        )
        idx, reset_sigmas = [*range(POS.start, POS.stop), YAW], [sig_p] * 3 + [cfg.reinit_sigma_yaw]
        if release:
            pc = self.cfg.pressure
            e[0, E_BP] -= pc.water_density * GRAVITY * depth_shift
            idx += [BP, BPR]
            reset_sigmas += [
                max(pc.offset_sigma, pc.water_density * GRAVITY * sig_p),
                pc.offset_rate_sigma,
            ]
        f.x = f.x.replace(c=(turn @ c_old)[None], e=e)
        f.reset_block(np.array(idx), np.array(reset_sigmas))
        self._blend.reset()
        event = Reanchoring(
            f.t,
            nis,
            dof,
            len(obs),
            position_shift,
            float(np.rad2deg(d_yaw)),
            float(depth_shift),
            bool(release),
        )
        self.reanchorings.append(event)
        return True


@dataclass(frozen=True)
class Aiding:
    """How the estimator fuses one sensor's samples: its name (as in ``LocalizationConfig.
    sensors``, the counters and the innovation events), whether a sample's numbers can be used
    at all (finite, a σ whose square is a float, a definite covariance), the update, and
    whether its samples come late by design and are fused at their own past time through a
    delay buffer (USBL, the dock's switch), so that an old time of validity is not stale."""

    name: str
    valid: Callable[[Any], bool]
    update: Callable[[LocalizationService, Any], None]
    delayed: bool = False


def _variance_ok(sigma: float) -> bool:
    return sigma > 0.0 and math.isfinite(sigma * sigma)  # 1e160 squared is inf, not a σ


def _well_formed_tag(o: TagObservation) -> bool:
    return (
        np.shape(o.pixels) == (4, 2)
        and _finite(o.pixels, o.bearings)
        and quad_size(o.pixels) > 0.0
        and (o.sigma_px is None or _variance_ok(float(o.sigma_px)))
    )


def _velocity_ok(s: DvlSample | WaterTrackSample) -> bool:
    return _finite(s.velocity, s.sigma) and _variance_ok(float(s.sigma))


def _dvl_ok(s: DvlSample) -> bool:
    # without bottom lock the velocity is NaN by contract: a genuine ping, refused as no lock
    return not s.bottom_lock or _velocity_ok(s)


def _fix_ok(s: UsblSample) -> bool:
    return _finite(s.position, s.covariance) and bool(
        np.all(np.linalg.eigvalsh(s.covariance) > 0.0)
    )


# The aiding sensors, by sample type: a new sensor the estimator fuses is one entry here and its
# update method.  (IMU samples are the prediction, not an aiding.)  A frame is usable if one of
# its tags is (the others are counted one by one).
AIDING: dict[type[Sample], Aiding] = {
    DvlSample: Aiding("dvl", _dvl_ok, LocalizationService._dvl),
    WaterTrackSample: Aiding("water_track", _velocity_ok, LocalizationService._water_track),
    PressureSample: Aiding(
        "pressure", lambda s: _finite(s.pressure), LocalizationService._pressure
    ),
    UsblSample: Aiding("usbl", _fix_ok, LocalizationService._usbl, delayed=True),
    CameraSample: Aiding(
        "camera",
        lambda s: not s.tags or any(map(_well_formed_tag, s.tags)),
        LocalizationService._camera,
    ),
    DockContactSample: Aiding(
        "dock_contact", lambda s: True, LocalizationService._dock_contact, delayed=True
    ),
}


def _aiding(s: Sample) -> Aiding:
    aiding = AIDING.get(type(s))
    if aiding is None:
        raise TypeError(f"not a sensor sample the estimator fuses: {type(s).__name__}")
    return aiding


# The array fields of each sample type and their shapes; every other field is checked
# against its annotation (a real number, a bool).
_SHAPES: dict[type, dict[str, tuple[int, ...]]] = {
    ImuSample: {"gyro": (3,), "accel": (3,)},
    DvlSample: {"velocity": (3,)},
    WaterTrackSample: {"velocity": (3,)},
    PressureSample: {},
    UsblSample: {"position": (2,), "covariance": (2, 2)},
    CameraSample: {},
    DockContactSample: {},
}
_FUSED_TYPES = tuple(_SHAPES)
_TAG_SHAPES: dict[str, tuple[int, ...]] = {"pixels": (4, 2), "bearings": (4, 3)}


def _real(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _array(value: Any, shape: tuple[int, ...]) -> bool:
    return (
        isinstance(value, (np.ndarray, list, tuple))
        and np.shape(value) == shape
        and np.asarray(value).dtype.kind in "fiu"
    )


# each checked class's fields and their annotations (text: the contracts postpone them)
_ANNOTATIONS = {
    cls: {f.name: str(f.type) for f in dataclasses.fields(cls)}
    for cls in (*_FUSED_TYPES, TagObservation)
}


def _fields_match(
    obj: Any, shapes: dict[str, tuple[int, ...]], annotations: dict[str, str]
) -> bool:
    for name, kind in annotations.items():
        value = getattr(obj, name)
        if name in shapes:
            ok = _array(value, shapes[name])
        elif kind == "float":
            ok = _real(value)
        elif kind == "float | None":
            ok = value is None or _real(value)
        elif kind == "bool":
            ok = isinstance(value, (bool, np.bool_))
        elif kind == "int":
            ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
        else:  # the camera's tags, checked below
            ok = True
        if not ok:
            return False
    return True


def _well_formed(s: Sample) -> bool:
    """Whether every field of ``s`` has its type's kind and shape (values are checked later:
    NaN, range and time are their own reasons)."""
    kind = next(c for c in type(s).__mro__ if c in _SHAPES)  # a subclass: as its base
    if not _fields_match(s, _SHAPES[kind], _ANNOTATIONS[kind]):
        return False
    if isinstance(s, CameraSample):
        return isinstance(s.tags, (tuple, list)) and all(
            isinstance(o, TagObservation)
            and _fields_match(o, _TAG_SHAPES, _ANNOTATIONS[TagObservation])
            for o in s.tags
        )
    return True


def _time_or_nan(s: Sample) -> float:
    return float(s.t_valid) if _real(s.t_valid) else float("nan")


def start_covariance(covariance: ArrayLike) -> np.ndarray:
    """A start's covariance as the filter needs it, 9×9 over (δp, δθ, δv), finite, symmetric
    and positive definite, else ValueError saying which: a negative variance gave NaN σ and
    a replay of NaN everywhere."""
    p = np.asarray(covariance, float)
    if p.shape != (9, 9) or not np.isfinite(p).all():
        raise ValueError(f"start covariance: expected 9×9 finite numbers, got shape {p.shape}")
    if not np.allclose(p, p.T, rtol=1e-9, atol=1e-12):
        raise ValueError("start covariance: not symmetric")
    smallest = float(np.linalg.eigvalsh(p)[0])
    if smallest <= 0.0:
        raise ValueError(
            f"start covariance: not positive definite (its smallest eigenvalue is {smallest:.3g})"
        )
    return p


def sensor_name(s: Sample) -> str:
    """The name the counters, the events and the run summary give ``s``'s sensor."""
    return "imu" if isinstance(s, ImuSample) else _aiding(s).name


@dataclass(frozen=True)
class LocalizationSetup:
    """Everything a vehicle's localization service is built and started from: its
    configuration, the tags and camera it is told, the vehicle's acceleration bound and the
    start (pose, heading, 9×9 covariance over δp, δθ, δv), and the calibration priors of its
    USBL, DVL and camera.  ``rest_s`` > 0: the vehicle rests (in its dock) from t = 0, and the
    service aligns over that rest and starts at t = ``rest_s``; 0: it starts at t = 0 from the
    covariance.  A sensor log keeps it, so that a replay builds the very service the run had."""

    config: LocalizationConfig
    tags: tuple[TagPrior, ...]
    camera: CameraModel
    max_acceleration: tuple[float, float, float]
    start_position: np.ndarray
    start_yaw: float
    start_covariance: np.ndarray
    calibration: CalibrationPrior = CalibrationPrior()
    rest_s: float = 0.0

    def __post_init__(self) -> None:
        start_covariance(self.start_covariance)
        ids = [t.tag_id for t in self.tags]
        twice = sorted({i for i in ids if ids.count(i) > 1})
        if twice:  # the later pose would replace the earlier, and its frames fail χ²
            raise ValueError(f"tags: tag ids listed twice: {twice}")
        for k, tag in enumerate(self.tags):
            c = np.asarray(tag.c_m_n, float)
            # to 1e-3: a hand-written setup's rotations are rounded (0.7071)
            if not np.allclose(c.T @ c, np.eye(3), atol=1e-3) or np.linalg.det(c) < 0.0:
                raise ValueError(
                    f"tags[{k}] (id {tag.tag_id}): c_m_n is not a rotation matrix (orthonormal"
                    " to 1e-3, determinant +1)"
                )

    def build(self, start_s: float = 0.0) -> LocalizationService:
        """The service, initialized at t = ``start_s`` (level, at the start heading), or to
        align at the end of the rest.  A run's clock starts at 0; a ROS bag's stamps are on
        its recorder's clock (wall-clock time), so its replay starts at the first IMU sample."""
        service = LocalizationService(
            self.config,
            list(self.tags),
            self.camera,
            self.max_acceleration,
            self.calibration,
        )
        if self.rest_s > 0.0:
            service.start_at_rest(
                self.rest_s, self.start_position, self.start_yaw, self.start_covariance
            )
        else:
            c_start = euler_to_matrix(0.0, 0.0, self.start_yaw)
            service.initialize(start_s, self.start_position, c_start, self.start_covariance)
        return service
