"""The simulated pressure sensor: absolute pressure p = p_atm(t) + ρ g depth + noise.

The vehicle's software turns pressure into depth with its own ρ and p_atm; when the weather
moves the real atmospheric pressure (fault ``pressure_drift``, which integrates the rate over the
fault's window and keeps the reached offset afterwards), the estimator sees a depth bias of
Δp_atm / (ρ g): 1 hPa is 1.02 cm of fresh water.

Default: a Keller 33X-class piezoresistive transmitter, 0–10 bar absolute, resolution 0.002 % FS
= 20 Pa (2 mm of water), modelled as white noise of that σ; 50 Hz (the sensor's output rate is
configurable up to ~100 Hz; the paper's vehicle used 100 Hz).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from icedock.config import Ranged
from icedock.contracts import GRAVITY, PressureSample
from icedock.sim.faults import FaultSchedule, PressureDrift
from icedock.sim.sensing import ScheduledSensor, SensorSpec, Truth

HPA = 100.0  # Pa


@dataclass(frozen=True)
class PressureConfig(Ranged):
    """The ``pressure`` section: rate, lever arm, white-noise σ and latency."""

    rate_hz: float = field(default=50.0, metadata={"min": 10.0, "max": 100.0, "unit": "Hz"})
    position_b: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, lever arm from CO (FRD)
    sigma_pa: float = field(default=20.0, metadata={"min": 0.0, "unit": "Pa"})
    latency_s: float = field(default=0.0, metadata={"min": 0.0, "unit": "s"})


class PressureSensor(ScheduledSensor[PressureConfig]):
    """Absolute pressure at the sensor: atmosphere (with any drift fault) + ρ g depth + noise."""

    NAME = "pressure"

    def __init__(
        self,
        config: PressureConfig,
        water_density: float,
        atmospheric_pressure: float,
        rng: np.random.Generator,
        faults: FaultSchedule,
    ):
        super().__init__(config)
        self.rng = rng
        self.rho = water_density
        self.p_atm0 = atmospheric_pressure
        self._drifts = faults.of(PressureDrift)
        self._r = np.asarray(config.position_b, float)

    def atmospheric(self, t: float) -> float:
        """True atmospheric pressure at ``t``: each drift integrated over the part of its window
        before t."""
        p = self.p_atm0
        for f in self._drifts:
            end = t if f.end_s is None else min(t, f.end_s)
            p += f.rate_hpa_per_h * HPA / 3600.0 * max(0.0, end - f.start_s)
        return p

    def measure(self, data, truth: Truth) -> PressureSample:
        """One sample; out of the water the sensor reads the atmosphere alone."""
        depth = max(0.0, truth.point_position(self._r)[2])  # out of the water it reads p_atm
        self.counters.samples += 1
        return PressureSample(
            t_valid=truth.t,
            t_arrival=truth.t + self.config.latency_s,
            pressure=self.atmospheric(truth.t)
            + self.rho * GRAVITY * depth
            + self.config.sigma_pa * self.rng.standard_normal(),
        )


SENSOR = SensorSpec(
    PressureSensor.NAME,
    PressureConfig,
    PressureSample,
    lambda config, run: PressureSensor(
        config,
        run.water_density,
        run.atmospheric_pressure,
        run.rng(PressureSensor.NAME),
        run.faults,
    ),
    faults=(PressureDrift,),
)
