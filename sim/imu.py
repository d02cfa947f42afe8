"""The simulated IMU: gyro and accelerometer triads with white noise, bias random walk and
turn-on bias, sampling the body's true rate and specific force.

Noise model per axis (the usual continuous-time model, e.g. IEEE Std 952 / Kalibr):

    measured = true + b_on + b(t) + n(t),   n white with density N,   ḃ white with density K,

so the Allan deviation is σ(τ)² = N²/τ + K² τ/3 (angle/velocity random walk, then rate random
walk); b_on is drawn once per run (turn-on bias).  Datasheets give N and the *bias instability*
B (the floor of the Allan curve, as Xsens defines it), not K; the random walk is chosen so the
model's Allan curve has its minimum exactly at B: min σ² = 2 N K / √3 = B², i.e.
K = √3 B² / (2 N), reached at τ* = √3 N / K.  (A flicker floor is not modelled; IEEE 952's
0.664 factor is not applied.)  That gives τ* ≈ 400 s for the KVH 1750's gyros and ≈ 13 s for
an MTi's: the places those units' Allan minima are typically reported.

Each sample is the *mean* over the interval since the previous one, as a real IMU's integrated
delta-angle and delta-velocity outputs are: the rate is the rotation between the two
attitudes over the interval, the specific force the change of the IMU point's velocity over
the interval, less gravity, turned into the body frame at the sample time.  Instantaneous
samples would alias the few-millisecond contact impulses of docking (hitting the end stop at
0.2 m/s is a 100 N spike for ~5 ms): a missed spike is a velocity error the INS keeps.

Not modelled: Earth rate (see the contracts), scale-factor and misalignment errors,
g-sensitivity, coning and sculling within one interval.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from icedock.config import Ranged
from icedock.contracts import GRAVITY, ImuSample
from icedock.estimation import so3  # the tested SO(3) log, 2x cheaper than scipy's at 100 Hz
from icedock.sim.faults import FaultSchedule, GyroBiasStep
from icedock.sim.sensing import G_N, ScheduledSensor, SensorSpec, Truth

DEG_PER_H = np.pi / 180.0 / 3600.0  # rad/s
MILLI_G = 1e-3 * GRAVITY  # m/s²


@dataclass(frozen=True)
class TriadNoise(Ranged):
    """Noise of one sensor triad (three identical axes), SI units."""

    noise_density: float = field(metadata={"min": 0.0})  # N: rad/s/√Hz (gyro), m/s²/√Hz (accel)
    bias_instability: float = field(
        metadata={"min": 0.0}
    )  # B: Allan deviation floor, rad/s or m/s²
    turn_on_bias: float = field(metadata={"min": 0.0})  # 1σ per axis of the bias at power-up

    @property
    def bias_walk(self) -> float:
        """K (rad/s²/√Hz or m/s³/√Hz): the random walk whose Allan minimum is B."""
        return (
            np.sqrt(3.0) * self.bias_instability**2 / (2.0 * self.noise_density)
            if self.noise_density
            else 0.0
        )

    def allan_deviation(self, tau: np.ndarray) -> np.ndarray:
        """The model's Allan deviation at averaging times ``tau`` (s)."""
        tau = np.asarray(tau, float)
        return np.sqrt(self.noise_density**2 / tau + self.bias_walk**2 * tau / 3.0)


@dataclass(frozen=True)
class ImuModel:
    """A unit's error model: one :class:`TriadNoise` for the gyros, one for the accelerometers."""

    gyro: TriadNoise
    accel: TriadNoise


IMU_PRESETS: dict[str, ImuModel] = {
    # KVH 1750 (FOG gyros, 10 g MEMS accelerometers), datasheet: gyro angle random walk
    # ≤ 0.7 °/h/√Hz (0.012 °/√h), bias instability ≤ 0.05 °/h (1σ), bias offset ±2 °/h;
    # accelerometer velocity random walk ≤ 0.12 mg/√Hz, bias instability ≤ 0.05 mg, bias offset
    # ±2 mg.  Turn-on 1σ is taken as half the offset bound.
    "kvh1750": ImuModel(
        gyro=TriadNoise(
            noise_density=0.7 * DEG_PER_H,
            bias_instability=0.05 * DEG_PER_H,
            turn_on_bias=1.0 * DEG_PER_H,
        ),
        accel=TriadNoise(
            noise_density=0.12 * MILLI_G,
            bias_instability=0.05 * MILLI_G,
            turn_on_bias=1.0 * MILLI_G,
        ),
    ),
    # Xsens MTi-1 series (MEMS), datasheet: gyro noise density 0.007 °/s/√Hz, in-run bias
    # stability 10 °/h; accelerometer noise density 120 µg/√Hz, in-run bias stability 0.03 mg.
    # Turn-on bias (not on the datasheet; the unit's "bias repeatability" class): 0.2 °/s, 5 mg.
    "mti": ImuModel(
        gyro=TriadNoise(
            noise_density=0.007 * np.pi / 180.0,
            bias_instability=10.0 * DEG_PER_H,
            turn_on_bias=0.2 * np.pi / 180.0,
        ),
        accel=TriadNoise(
            noise_density=0.12 * MILLI_G,
            bias_instability=0.03 * MILLI_G,
            turn_on_bias=5.0 * MILLI_G,
        ),
    ),
}


@dataclass(frozen=True)
class ImuConfig(Ranged):
    """The ``imu`` section: which unit (``preset``), rate, lever arm and latency."""

    preset: Literal["kvh1750", "mti"] = "kvh1750"
    rate_hz: float = field(default=100.0, metadata={"min": 1.0, "max": 500.0, "unit": "Hz"})
    position_b: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, lever arm from CO (FRD)
    latency_s: float = field(default=0.0, metadata={"min": 0.0, "unit": "s"})  # serial transfer

    @property
    def model(self) -> ImuModel:
        """The preset's error model (:data:`IMU_PRESETS`)."""
        return IMU_PRESETS[self.preset]


class TriadNoiseGenerator:
    """Draws a triad's errors (bias + white noise) for consecutive samples at ``rate_hz``.

    Drawn in blocks: the sensor takes one row per sample, the Allan tests one long block; both
    are the same recursion, b_k = b_(k−1) + K √Δt w_k, e_k = b_k + N √f_s v_k.
    """

    def __init__(self, noise: TriadNoise, rate_hz: float, rng: np.random.Generator):
        self.noise = noise
        self.rng = rng
        self._white = noise.noise_density * np.sqrt(rate_hz)
        self._walk = noise.bias_walk / np.sqrt(rate_hz)
        self.bias = noise.turn_on_bias * rng.standard_normal(3)

    def draw(self, n: int) -> np.ndarray:
        """Errors of the next ``n`` samples, (n, 3)."""
        w = self.rng.standard_normal((2, n, 3))
        bias = self.bias + np.cumsum(self._walk * w[0], axis=0)
        self.bias = bias[-1].copy()
        return bias + self._white * w[1]


class Imu(ScheduledSensor[ImuConfig]):
    """100 Hz gyro and accelerometer samples of the truth at the IMU's position."""

    NAME = "imu"
    BLOCK = 256  # samples of noise drawn at once: one RNG call every 2.56 s instead of every sample

    def __init__(self, config: ImuConfig, rng: np.random.Generator, faults: FaultSchedule):
        super().__init__(config)
        self.faults = faults
        self._r = np.asarray(config.position_b, float)
        gyro_rng, accel_rng = rng.spawn(2)  # independent triads, whatever the block size
        self.gyro_noise = TriadNoiseGenerator(config.model.gyro, config.rate_hz, gyro_rng)
        self.accel_noise = TriadNoiseGenerator(config.model.accel, config.rate_hz, accel_rng)
        self._block = np.empty((0, 6))
        self._previous: tuple[float, np.ndarray, np.ndarray] | None = (
            None  # t, C_b^n, IMU point velocity in n
        )

    def _interval_means(self, truth: Truth) -> tuple[np.ndarray, np.ndarray]:
        """(rate, specific force) in b, averaged since the previous sample (the first:
        instantaneous)."""
        c, v_n = truth.c_b_n, truth.c_b_n @ truth.point_velocity_b(self._r)
        previous, self._previous = self._previous, (truth.t, c, v_n)
        if previous is None or truth.t <= previous[0]:
            return truth.omega_b, truth.specific_force_b(self._r)
        t0, c0, v0 = previous
        dt = truth.t - t0
        rate = so3.log(c0.T @ c) / dt
        return rate, c.T @ ((v_n - v0) / dt - G_N)

    def _next_errors(self) -> np.ndarray:
        if not len(self._block):
            self._block = np.hstack(
                [self.gyro_noise.draw(self.BLOCK), self.accel_noise.draw(self.BLOCK)]
            )
        row, self._block = self._block[0], self._block[1:]
        return row

    def _bias_steps(self, t: float) -> np.ndarray:
        step = np.zeros(3)
        for f in self.faults.active(GyroBiasStep, t):
            step["xyz".index(f.axis)] += f.deg_per_h * DEG_PER_H
        return step

    def measure(self, data, truth: Truth) -> ImuSample:
        """One sample: the interval-mean rate and specific force, plus the triads' errors and any
        gyro bias step."""
        e = self._next_errors()
        self.counters.samples += 1
        rate, force = self._interval_means(truth)
        return ImuSample(
            t_valid=truth.t,
            t_arrival=truth.t + self.config.latency_s,
            gyro=rate + e[:3] + self._bias_steps(truth.t),
            accel=force + e[3:],
        )


def allan_deviation(x: np.ndarray, rate_hz: float, taus: np.ndarray) -> np.ndarray:
    """Overlapping Allan deviation of rate samples ``x`` ((n,) or (n, k): per column) at
    ``taus`` (s).

    σ²(τ) = ⟨(x̄_(i+m) − x̄_i)²⟩ / 2 over all i, with x̄ averages over m = τ·f_s samples,
    computed from the cumulative sum (IEEE Std 1139 / Riley, *Handbook of Frequency
    Stability Analysis*, eq. for the overlapping ADEV from rate data).
    """
    x = np.asarray(x, float)
    c = np.concatenate([np.zeros((1,) + x.shape[1:]), np.cumsum(x, axis=0)])
    out = []
    for tau in np.atleast_1d(taus):
        m = int(round(tau * rate_hz))
        avg = (c[m:] - c[:-m]) / m  # every m-sample average, overlapping
        d = avg[m:] - avg[:-m]
        out.append(np.sqrt(0.5 * np.mean(d**2, axis=0)))
    return np.array(out)


SENSOR = SensorSpec(
    Imu.NAME,
    ImuConfig,
    ImuSample,
    lambda config, run: Imu(config, run.rng(Imu.NAME), run.faults),
    faults=(GyroBiasStep,),
)
