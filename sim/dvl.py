"""The simulated DVL: four Janus beams ray-cast against the world, bottom-track velocity by least
squares, bottom lock within the altitude window, and water track where the water is clear.

Each ping (5 Hz by default; the DVL1000 triggers internally at 1–8 Hz):

1. every beam is cast with ``mujoco.mj_ray`` from the DVL along its direction (the vehicle's own
   geoms excluded); a beam *returns* when it hits something at a slant range inside the window
   [min_altitude, max_altitude] / cos(beam angle);
2. a returning beam measures the velocity of the DVL along the beam, b_i · v (v over ground, in
   b, at the DVL), plus white noise and the run's scale error;
3. with ≥ 3 returning beams the body velocity is their least-squares solution (the 3-beam
   solution real DVLs give); with fewer, the sample reports no bottom lock and NaN velocity.

Walls.  A DVL cannot tell a wall from the floor: it tracks whatever surface a beam sees.  For a
static surface the Doppler shift depends only on the DVL's own velocity along the beam, so a
beam on a wall still measures b_i · v correctly and the velocity stays right; what goes wrong is
the *altitude* (the mean slant-corrected range), which then reports the distance to the wall.
A wall closer than the minimum range (a beam in the blanking distance) gives no return.  That is
what is simulated: no wall detection, no special case.

Water track.  With ``water_track`` on, every ping also measures the head's velocity through a
layer of water ``water_layer_m`` below it (vertically), as DVLs do over deep water: each beam
whose water cell is clear (nothing hit nearer than the cell's far edge) measures b_i · (v − w)
with the water layer's velocity w, plus white noise ``water_beam_sigma_mps`` (the echo of the
water's scatterers is weaker and broader than the bottom's: 2× the bottom track's σ here) and
the head's scale error; with ≥ 3 such beams the least-squares velocity is a
:class:`~icedock.contracts.WaterTrackSample`.  The layer moves with the run's current plus a
horizontal first-order (Gauss–Markov) wander of 1σ ``water_layer_sigma_mps`` and time constant
``water_layer_tau_s`` (eddies; the vehicle does not know it, and its filter models the current
as a random walk).  A dropout fault silences the water track too.

Defaults: a Nortek DVL1000-class unit (1 MHz, 25° beams, altitude 0.1–75 m, long-term accuracy
±0.1 % ±0.1 cm/s; single-ping precision of order 1 cm/s horizontally at low speed, here a
0.5 cm/s per-beam σ, which maps to 0.5 / (√2 sin 25°) = 0.84 cm/s horizontally and
0.5 / (2 cos 25°) = 0.28 cm/s vertically for four beams).  Outliers come only from the fault
spec (``dvl_outlier``): a reverberating tank gives false bottom detections, which appear as a
velocity jump the DVL reports with its usual σ.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import mujoco
import numpy as np
from icedock.config import Ranged
from icedock.contracts import DVL_POSITION_B, DvlSample, Sample, WaterTrackSample
from icedock.sim import frames
from icedock.sim.faults import DvlDropout, DvlOutlier, FaultSchedule
from icedock.sim.sensing import ScheduledSensor, SensorCounters, SensorSpec, Truth

NO_WATER_LAYER = "no_water_layer"
WATER_TRACK_STREAM = "dvl_water_track"


@dataclass(frozen=True)
class DvlConfig(Ranged):
    """The ``dvl`` section: ping rate, mounting, beams, altitude window, noise and latency."""

    rate_hz: float = field(default=5.0, metadata={"min": 1.0, "max": 8.0, "unit": "Hz"})
    position_b: tuple[float, float, float] = DVL_POSITION_B  # m, on the hull's underside below CO
    beam_angle_deg: float = field(default=25.0, metadata={"min": 5.0, "max": 45.0, "unit": "deg"})
    beam_azimuth_deg: float = (
        45.0  # of beam 1 from body x; the others follow at 90° steps (X layout)
    )
    min_altitude_m: float = field(default=0.1, metadata={"min": 0.0, "unit": "m"})
    max_altitude_m: float = field(default=75.0, metadata={"min": 0.0, "unit": "m"})
    # σ > 0: the DVL reports it, and the vehicle refuses a velocity claiming no noise at all
    beam_sigma_mps: float = field(default=0.005, metadata={"min": 1e-4, "unit": "m/s"})
    scale_error: float = field(
        default=0.001, metadata={"min": 0.0}
    )  # 1σ of the run's scale factor error
    latency_s: float = field(
        default=0.02, metadata={"min": 0.0, "unit": "s"}
    )  # processing and transfer
    water_track: bool = True
    water_layer_m: tuple[float, float] = (1.0, 3.0)  # m below the head: the tracked cell
    water_beam_sigma_mps: float = field(default=0.01, metadata={"min": 1e-4, "unit": "m/s"})
    water_layer_sigma_mps: float = field(default=0.005, metadata={"min": 0.0, "unit": "m/s"})
    water_layer_tau_s: float = field(default=60.0, metadata={"min": 1.0, "unit": "s"})

    def __post_init__(self):
        super().__post_init__()
        if self.max_altitude_m <= self.min_altitude_m:
            raise ValueError("max_altitude_m must exceed min_altitude_m")
        if not 0.0 <= self.water_layer_m[0] < self.water_layer_m[1]:
            raise ValueError("water_layer_m must be (near, far) with 0 <= near < far")

    @property
    def beams_b(self) -> np.ndarray:
        """Unit beam directions in b (DVL aligned with the body, looking down), (4, 3)."""
        a = np.deg2rad(self.beam_angle_deg)
        az = np.deg2rad(self.beam_azimuth_deg) + np.arange(4) * np.pi / 2.0
        return np.column_stack(
            [np.sin(a) * np.cos(az), np.sin(a) * np.sin(az), np.full(4, np.cos(a))]
        )


class Dvl(ScheduledSensor[DvlConfig]):
    """Bottom-track (and water-track) pings from the four beams ray-cast against the world (see
    the module docstring)."""

    NAME = "dvl"

    def __init__(
        self,
        config: DvlConfig,
        model: mujoco.MjModel,
        vehicle_body: int,
        rng: np.random.Generator,
        faults: FaultSchedule,
        misalignment: np.ndarray | None = None,
        water_rng: np.random.Generator | None = None,
        lever_error: np.ndarray | None = None,
    ):
        """``misalignment``: C from the DVL head to b, the mounting's error from the nominal
        alignment the vehicle is told (None: exact).  The head measures along its own beams and
        solves for the velocity in its own frame, which the vehicle takes for b.
        ``water_rng``: the water track's own stream (its noise and the layer's wander), so that
        the bottom track's draws do not depend on it (None: a child of ``rng``, which leaves
        its draws as they were).  ``lever_error``: where the head is, m in b, beyond the nominal
        ``position_b`` the vehicle is told (None: exact)."""
        super().__init__(config)
        self.faults = faults
        self.rng = rng
        self._water_rng = water_rng if water_rng is not None else rng.spawn(1)[0]
        tau, sigma = config.water_layer_tau_s, config.water_layer_sigma_mps
        self._layer = sigma * self._water_rng.standard_normal(2)  # the wander, NE (m/s)
        self._layer_decay = np.exp(-1.0 / (config.rate_hz * tau))  # per ping
        self._raw_ranges = np.full(4, np.nan)  # the last ping's, before the altitude window
        self.stream_counters = {"water_track": SensorCounters()}  # the summary's entry
        self._model = model
        self._body = vehicle_body
        self._r = np.asarray(config.position_b, float) + (
            0.0 if lever_error is None else np.asarray(lever_error, float)
        )
        self._head_beams = config.beams_b  # in the head's frame: what the DVL solves with
        self._beams = self._head_beams @ (np.eye(3) if misalignment is None else misalignment).T
        cos_a = np.cos(np.deg2rad(config.beam_angle_deg))
        self._cos = cos_a
        self._range = (config.min_altitude_m / cos_a, config.max_altitude_m / cos_a)
        self.scale = 1.0 + config.scale_error * rng.standard_normal()
        self._geom = np.zeros(1, np.int32)
        self.last_ping: tuple[float, np.ndarray] | None = (
            None  # (t, slant ranges): for the recording
        )

    @property
    def position_b(self) -> np.ndarray:
        """The DVL's lever arm from CO in b, m."""
        return self._r

    @property
    def beams(self) -> np.ndarray:
        """Unit beam directions in b as mounted, (4, 3)."""
        return self._beams

    def beam_ranges(self, data: mujoco.MjData, truth: Truth) -> np.ndarray:
        """Slant range of each beam to the first surface it hits (NaN: nothing within max range)."""
        origin = frames.ned_to_mj(truth.point_position(self._r))
        ranges = np.full(4, np.nan)
        for i, b in enumerate(self._beams):
            d = mujoco.mj_ray(
                self._model,
                data,
                origin,
                frames.ned_to_mj(truth.c_b_n @ b),
                None,
                1,
                self._body,
                self._geom,
            )
            if 0.0 <= d <= self._range[1]:
                ranges[i] = d
        return ranges

    def measure(self, data: mujoco.MjData, truth: Truth) -> DvlSample:
        """One ping: the least-squares velocity of the returning beams with noise, scale error and
        any outlier fault, or no bottom lock with fewer than three."""
        t = truth.t
        ranges = (
            np.full(4, np.nan)
            if self.faults.active(DvlDropout, t)
            else self.beam_ranges(data, truth)
        )
        valid = ranges >= self._range[0]  # NaN compares False: no return
        self._raw_ranges = ranges
        self.last_ping = (t, np.where(valid, ranges, np.nan))
        altitude = float(np.mean(ranges[valid]) * self._cos) if valid.any() else np.nan
        self.counters.samples += 1
        sigma = np.nan
        velocity = np.full(3, np.nan)
        noise = self.config.beam_sigma_mps * self.rng.standard_normal(
            4
        )  # every ping: later pings keep their noise
        if valid.sum() >= 3:
            velocity, sigma = self._solve(
                valid, truth.point_velocity_b(self._r), noise, self.config.beam_sigma_mps
            )
            velocity = velocity + self._outlier(t)
        return DvlSample(
            t_valid=t,
            t_arrival=t + self.config.latency_s,
            velocity=velocity,
            bottom_lock=bool(valid.sum() >= 3),
            altitude=altitude,
            sigma=sigma,
        )

    def samples(self, sim, truth: Truth) -> Sequence[Sample]:
        """A ping: its bottom-track sample and, with water track on, its water-track sample
        when the water cell is clear for three beams."""
        bottom = self.measure(sim.data, truth)
        if not self.config.water_track:
            return (bottom,)
        water = self.water_track(truth, sim.hydro.current_ned)
        return (bottom,) if water is None else (bottom, water)

    def water_track(self, truth: Truth, current_ned: np.ndarray) -> WaterTrackSample | None:
        """The water-track solution of the ping :meth:`measure` just made (its beam ranges), in
        water moving at ``current_ned`` plus the layer's wander; None with fewer than three
        beams whose water cell is clear (counted as ``no_water_layer``)."""
        cfg = self.config
        g = self._layer_decay
        self._layer = g * self._layer + cfg.water_layer_sigma_mps * np.sqrt(
            1.0 - g * g
        ) * self._water_rng.standard_normal(2)
        noise = cfg.water_beam_sigma_mps * self._water_rng.standard_normal(4)
        far_slant = cfg.water_layer_m[1] / self._cos
        # a beam sees its cell unless something is nearer than the cell's far edge (a dropout
        # silences the head: no returns of any kind)
        clear = ~(self._raw_ranges < far_slant)
        counters = self.stream_counters["water_track"]
        counters.samples += 1
        if clear.sum() < 3 or self.faults.active(DvlDropout, truth.t):
            counters.dropped[NO_WATER_LAYER] += 1
            return None
        water_n = np.asarray(current_ned, float) + np.r_[self._layer, 0.0]
        relative_b = truth.point_velocity_b(self._r) - truth.c_b_n.T @ water_n
        velocity, sigma = self._solve(clear, relative_b, noise, cfg.water_beam_sigma_mps)
        return WaterTrackSample(
            t_valid=truth.t, t_arrival=truth.t + cfg.latency_s, velocity=velocity, sigma=sigma
        )

    def _solve(
        self, used: np.ndarray, velocity_b: np.ndarray, noise: np.ndarray, beam_sigma: float
    ) -> tuple[np.ndarray, float]:
        """The head's least-squares velocity from the ``used`` beams, each measuring its mounted
        direction · ``velocity_b`` × scale + noise, and the σ per axis it reports (its worst:
        beam σ √max diag((BᵀB)⁻¹) of its own beam geometry)."""
        beams = self._head_beams[used]
        radial = self.scale * self._beams[used] @ velocity_b
        velocity, *_ = np.linalg.lstsq(beams, radial + noise[used], rcond=None)
        sigma = beam_sigma * np.sqrt(np.max(np.diag(np.linalg.inv(beams.T @ beams))))
        return velocity, float(sigma)

    def _outlier(self, t: float) -> np.ndarray:
        """A reverberation jump (random direction, the fault's magnitude), or zero."""
        jump = np.zeros(3)
        for f in self.faults.active(DvlOutlier, t):
            rng = self.faults.rng(f)
            if rng.random() < f.rate_hz / self.config.rate_hz:
                u = rng.standard_normal(3)
                jump += f.magnitude_mps * u / np.linalg.norm(u)
                self.counters.outliers += 1
        return jump


SENSOR = SensorSpec(
    Dvl.NAME,
    DvlConfig,
    DvlSample,
    lambda config, run: Dvl(
        config,
        run.sim.model,
        run.sim.hydro.body,
        run.rng(Dvl.NAME),
        run.faults,
        run.dvl_alignment,
        run.rng(WATER_TRACK_STREAM),
        run.dvl_lever_error,
    ),
    faults=(DvlOutlier, DvlDropout),
)
