"""The localization service's configuration: noise densities, gates, buffers, aiding set.

Loaded from YAML with :func:`load_file` (``icedock run --localization FILE``, ``icedock
replay --config FILE``), so a typo names its file and line.  Defaults describe a
tactical-grade IMU, a 600 kHz DVL, a 30 bar pressure sensor and a basin USBL.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from icedock import config
from icedock.config import Ranged
from icedock.contracts import DVL_POSITION_B, DetectorModel

Aiding = Literal["dead_reckoning", "markers", "usbl", "full"]

# Which sensors each aiding set fuses (the paper's Table I).  IMU, DVL and pressure are the
# dead-reckoning core of every set.
AIDING_SENSORS: dict[str, frozenset[str]] = {
    "dead_reckoning": frozenset({"imu", "dvl", "pressure"}),
    "markers": frozenset({"imu", "dvl", "pressure", "camera"}),
    "usbl": frozenset({"imu", "dvl", "pressure", "usbl"}),
    "full": frozenset({"imu", "dvl", "pressure", "camera", "usbl"}),
}


@dataclass(frozen=True)
class ImuConfig(Ranged):
    """The INS's IMU error model, per axis: white-noise densities, bias random walks and the
    biases' initial 1σ.

    The bounds of this module's noise figures: a measurement's σ and a state's initial 1σ are
    positive (zero makes a singular covariance, and the filter diverged on it); the largest
    are two or more orders beyond a consumer MEMS unit or sensor, so that no square or
    covariance leaves the floats (an audit: 1e300 overflowed, 1e100 diverged)."""

    gyro_noise_density: float = field(
        default=3e-4, metadata={"min": 1e-8, "max": 0.1, "unit": "rad/s/√Hz"}
    )
    accel_noise_density: float = field(
        default=2e-3, metadata={"min": 1e-7, "max": 1.0, "unit": "m/s²/√Hz"}
    )
    gyro_bias_walk: float = field(
        default=3e-6, metadata={"min": 0.0, "max": 1e-2, "unit": "rad/s²/√Hz"}
    )
    accel_bias_walk: float = field(
        default=3e-5, metadata={"min": 0.0, "max": 1.0, "unit": "m/s³/√Hz"}
    )
    gyro_bias_sigma: float = field(
        default=5e-4, metadata={"min": 1e-8, "max": 0.5, "unit": "rad/s"}
    )  # initial 1σ
    accel_bias_sigma: float = field(
        default=0.02, metadata={"min": 1e-7, "max": 10.0, "unit": "m/s²"}
    )  # initial 1σ
    rate: float = field(
        default=100.0, metadata={"min": 1.0, "max": 1000.0, "unit": "Hz"}
    )  # nominal; sizes buffers
    # A sample beyond these is no measurement (a unit's range is ±2000 °/s and ±16 g at most):
    # refused as out_of_range, as a real driver's saturation flag would make it.
    max_rate: float = field(default=35.0, metadata={"min": 0.1, "max": 100.0, "unit": "rad/s"})
    max_specific_force: float = field(
        default=160.0, metadata={"min": 10.0, "max": 2000.0, "unit": "m/s²"}
    )

    def in_range(self, gyro: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """Whether each sample (the last axis: x, y, z) is inside the unit's range; NaN is not."""
        with np.errstate(invalid="ignore"):  # NaN compares False: refused as it should be
            rate_ok = (np.abs(gyro) <= self.max_rate).all(axis=-1)
            force_ok = (np.abs(accel) <= self.max_specific_force).all(axis=-1)
        return np.asarray(rate_ok & force_ok)


@dataclass(frozen=True)
class DvlConfig(Ranged):
    """DVL updates: lever arm, χ² gate, and the checks that tell a bad velocity from a drifted
    filter (the acceleration bound, the consensus fallback)."""

    # Largest acceleration the nominal vehicle can reach per body axis (thrust against drag);
    # the vehicle package provides it from nominal parameters.
    max_acceleration: tuple[float, float, float] = (0.5, 0.5, 0.5)  # m/s²
    acceleration_margin: float = field(
        default=0.2, metadata={"min": 0.0, "max": 100.0, "unit": "m/s²"}
    )
    gate_probability: float = field(default=0.9999, metadata={"min": 0.5, "max": 1.0})
    position_b: tuple[float, float, float] = DVL_POSITION_B  # m, lever arm in b
    # 1σ of the scale-factor error, a state (a 600 kHz DVL's datasheet: ±0.1 % … 0.2 %)
    scale_sigma: float = field(default=0.001, metadata={"min": 1e-6, "max": 0.5})
    # Robust fallback of the χ² gate (as for USBL): this many χ²-rejected samples within the
    # window whose innovations agree with each other mean the filter's velocity is wrong.
    consensus_count: int = field(default=5, metadata={"min": 2, "max": 1000})
    consensus_window: float = field(default=2.0, metadata={"min": 0.0, "max": 600.0, "unit": "s"})
    # The paper's simple rule instead of all of the above (the paper-replica configuration):
    # reject a sample whose speed exceeds the predicted speed by more than this, fuse
    # every other one (no χ² gate, no consensus).  None: icedock's checks.
    jump_mps: float | None = field(default=None, metadata={"min": 0.0, "max": 100.0, "unit": "m/s"})


@dataclass(frozen=True)
class WaterTrackConfig(Ranged):
    """DVL water-track updates (beyond the paper): the head's velocity through the water, which
    a DVL still measures where the bottom is out of its range.  It is velocity over ground less
    the current, so the current is a state (north, east), learnt while bottom track and water
    track run together and carried through a stretch without bottom lock.  The samples go
    through the DVL's checks (``dvl``: gate, acceleration bound, consensus)."""

    enabled: bool = True
    current_sigma: float = field(
        default=0.1, metadata={"min": 1e-4, "max": 10.0, "unit": "m/s"}
    )  # initial 1σ
    # The tracked water's velocity wanders: a first-order process of 1σ s and time constant τ
    # walks at √(2/τ)·s; 5 mm/s over 60 s is 0.9 mm/s/√s.
    current_walk: float = field(default=1e-3, metadata={"min": 0.0, "max": 1.0, "unit": "m/s/√s"})


@dataclass(frozen=True)
class PressureConfig(Ranged):
    """Pressure updates: the depth conversion (ρ, p_atm), the sensor σ and gate, and the
    atmospheric offset and its rate, which the filter estimates as states."""

    water_density: float = field(
        default=1000.0, metadata={"min": 900.0, "max": 1100.0, "unit": "kg/m³"}
    )
    atmospheric_pressure: float = field(
        default=101325.0, metadata={"min": 3e4, "max": 1.2e5, "unit": "Pa"}
    )
    sigma: float = field(default=20.0, metadata={"min": 0.1, "max": 1e5, "unit": "Pa"})
    # The atmospheric offset: initial 1σ and a walk for short fluctuations.
    offset_sigma: float = field(default=300.0, metadata={"min": 0.1, "max": 1e5, "unit": "Pa"})
    offset_walk: float = field(default=2.0, metadata={"min": 0.0, "max": 1e3, "unit": "Pa/√s"})
    # Its rate, a state too: weather moves the air pressure in ramps (a rapid change is
    # ~2 hPa/h = 0.06 Pa/s, a storm front ~10 hPa/h).  The 1σ covers 72 hPa/h, so a
    # 120 hPa/h ramp is a 1.7σ draw, not a model violation; the walk lets the rate change.
    offset_rate_sigma: float = field(
        default=2.0, metadata={"min": 1e-4, "max": 1e3, "unit": "Pa/s"}
    )
    offset_rate_walk: float = field(
        default=0.01, metadata={"min": 0.0, "max": 100.0, "unit": "Pa/s/√s"}
    )
    gate_probability: float = field(default=0.9999, metadata={"min": 0.5, "max": 1.0})


@dataclass(frozen=True)
class UsblConfig(Ranged):
    """USBL updates: how late a fix may arrive, its χ² gate and the consensus that accepts a
    persistent correction."""

    # Longest delay between time of validity and arrival; sizes the state buffer
    # (max range / sound speed + modem latency).
    max_delay: float = field(default=5.0, metadata={"min": 0.0, "max": 60.0, "unit": "s"})
    gate_probability: float = field(default=0.999, metadata={"min": 0.5, "max": 1.0})
    # Robust fallback: this many gate-rejected fixes within the window that agree with each
    # other are a genuine correction (after long dead reckoning), not an outlier.
    consensus_count: int = field(default=3, metadata={"min": 2, "max": 1000})
    consensus_window: float = field(default=10.0, metadata={"min": 0.0, "max": 600.0, "unit": "s"})
    # The estimate the vehicle flies on takes each fix's position correction over this time
    # constant instead of at once (estimation/output.py, the paper's "jitter"); the filter
    # takes it whole.  0: at once.
    blend_time_constant: float = field(default=0.5, metadata={"min": 0.0, "max": 60.0, "unit": "s"})


@dataclass(frozen=True)
class ZeroVelocityConfig(Ranged):
    """Zero-velocity updates from the dock's end-stop switch (beyond the paper, which has none).

    A switch reported closed says the nose is pressed on the end stop, which is fixed: the
    vehicle is still to within the hull's wobble in the tube.  That is the velocity aiding a
    docked vehicle otherwise lacks (the DVL is inside its blanking distance, the tags may be
    hidden).  Closed is not yet still: at first contact the hull bounces on the stop, closing
    and opening the switch for a few seconds (3.2 s, at up to 0.38 m/s, in the measured run of
    docs/localization.md), so a report is fused only once
    the switch has been reported closed without a break for ``hold`` s (an open report, or a
    silence longer than ``max_gap``, breaks it).  ``sigma`` bounds the settled motion
    (docs/localization.md: 0.4 mm/s rms, 1.5 mm/s at most, at the body origin).
    """

    enabled: bool = True
    hold: float = field(default=1.0, metadata={"min": 0.0, "max": 60.0, "unit": "s"})
    max_gap: float = field(default=0.5, metadata={"min": 0.0, "max": 10.0, "unit": "s"})
    sigma: float = field(default=0.005, metadata={"min": 1e-4, "max": 1.0, "unit": "m/s"})
    # Longest latency of a report (the dock's link); sizes the velocity buffer.
    max_delay: float = field(default=1.0, metadata={"min": 0.0, "max": 10.0, "unit": "s"})
    gate_probability: float = field(default=0.9999, metadata={"min": 0.5, "max": 1.0})
    # So many gate-rejected reports in a row while held: the filter's velocity is wrong, not
    # the switch (a hull pressed on a fixed stop), and it is corrected.
    consensus_count: int = field(default=5, metadata={"min": 2, "max": 1000})


@dataclass(frozen=True)
class MarkerConfig(Ranged):
    """Tag-corner updates: how markers enter the state (``mode``), gate, iterations,
    re-anchoring from the tags and the detector's calibration."""

    # "persistent": a marker's pose joins the state when first seen and stays, with its
    # correlations, and is estimated.  "schmidt": the same, but the markers are consider
    # states (their mean and covariance stay the calibration's; only the correlations are
    # kept).  "per_frame": the paper's augment-then-marginalise every frame with the same
    # prior (overconfident; kept to demonstrate the difference).
    mode: Literal["persistent", "schmidt", "per_frame"] = "schmidt"
    gate_probability: float = field(default=0.9999, metadata={"min": 0.5, "max": 1.0})
    # Re-linearisations of a frame's update at the posterior (iterated UKF); 0 = plain UKF.
    iterations: int = field(default=3, metadata={"min": 0, "max": 20})
    # Re-anchoring: with this many tags in view and a tag NIS beyond this χ² probability,
    # position and heading are re-initialised from the tags.
    reinit_min_tags: int = field(default=2, metadata={"min": 1, "max": 100})
    reinit_probability: float = field(default=1.0 - 1e-9, metadata={"min": 0.5, "max": 1.0})
    reinit_sigma_position: float = field(
        default=0.5, metadata={"min": 1e-3, "max": 100.0, "unit": "m"}
    )
    reinit_sigma_yaw: float = field(
        default=np.deg2rad(10.0), metadata={"min": 1e-4, "max": np.pi, "unit": "rad"}
    )
    view_timeout: float = field(
        default=0.5, metadata={"min": 0.0, "max": 600.0, "unit": "s"}
    )  # health's tags_in_view
    # The tag detector's calibration: corner bias and scatter by tag size (docs/camera.md).
    detector: DetectorModel = field(default_factory=DetectorModel)


@dataclass(frozen=True)
class UkfConfig(Ranged):
    """The sigma-point scaling (Merwe's α, β, κ) of :class:`~icedock.estimation.ukf.ManifoldUKF`,
    and how the IMU step propagates the covariance.

    ``propagation``: ``jacobian`` (P⁺ = F P Fᵀ + Q with the strapdown model's error Jacobian,
    :func:`~icedock.estimation.ins.error_jacobian`) or ``unscented`` (the sigma points through
    the strapdown model).  Over a 10 ms IMU step the model is linear in the error to well
    below the noise, and the Jacobian form costs a seventh as much (docs/performance.md); the
    updates, which are not linear, stay unscented either way.
    """

    # bounded so the weights exist: n + λ = α² (n + κ) must be > 0 (n ≥ 15 states)
    alpha: float = field(default=1e-3, metadata={"min": 1e-4, "max": 1.0})
    beta: float = field(default=2.0, metadata={"min": 0.0, "max": 10.0})
    kappa: float = field(default=0.0, metadata={"min": -5.0, "max": 100.0})
    propagation: Literal["jacobian", "unscented"] = "jacobian"


@dataclass(frozen=True)
class LocalizationConfig(Ranged):
    """The ``localization`` section: what is fused (``aiding``), when, and each sensor's update."""

    aiding: Aiding = "full"
    # Samples are fused in time-of-validity order this long after the newest IMU sample, so
    # a camera frame (detector latency) or a DVL sample arriving a little late is still fused
    # at its own time; estimate() predicts the lagged filter forward to the newest IMU sample.
    fusion_lag: float = field(default=0.05, metadata={"min": 0.0, "max": 2.0, "unit": "s"})
    # A non-IMU sample further than this ahead of the filter's time is fused after predicting
    # exactly to its time of validity with the last IMU sample.
    sync_tolerance: float = field(default=0.002, metadata={"min": 0.0, "max": 1.0, "unit": "s"})
    # A self-alignment levels the INS over this much IMU data at a standstill (the end of a
    # start's rest in the dock, whose length is the runtime's StartPrior.dock_rest_s).
    alignment_duration: float = field(default=2.0, metadata={"min": 0.0, "max": 600.0, "unit": "s"})
    imu: ImuConfig = field(default_factory=ImuConfig)
    dvl: DvlConfig = field(default_factory=DvlConfig)
    water_track: WaterTrackConfig = field(default_factory=WaterTrackConfig)
    pressure: PressureConfig = field(default_factory=PressureConfig)
    usbl: UsblConfig = field(default_factory=UsblConfig)
    markers: MarkerConfig = field(default_factory=MarkerConfig)
    zero_velocity: ZeroVelocityConfig = field(default_factory=ZeroVelocityConfig)
    ukf: UkfConfig = field(default_factory=UkfConfig)

    @property
    def sensors(self) -> frozenset[str]:
        """The sensors ``aiding`` fuses (:data:`AIDING_SENSORS`), the DVL's water track in every
        set (it is part of the DVL) unless it is off, and the dock's switch unless zero-velocity
        updates are off; the service refuses the others' samples as "disabled"."""
        water = frozenset({"water_track"} if self.water_track.enabled else ())
        switch = frozenset({"dock_contact"} if self.zero_velocity.enabled else ())
        return AIDING_SENSORS[self.aiding] | water | switch


def with_rig(
    cfg: LocalizationConfig, dvl_position_b: tuple[float, float, float], imu_rate: float
) -> LocalizationConfig:
    """``cfg`` with the vehicle's rig: the DVL head's lever arm and the IMU's rate are its
    hardware, not the estimator's tuning, so a run takes them from its scenario's sensors and
    a replay from its log, whatever configuration file tunes the rest."""
    return dataclasses.replace(
        cfg,
        dvl=dataclasses.replace(cfg.dvl, position_b=dvl_position_b),
        imu=dataclasses.replace(cfg.imu, rate=imu_rate),
    )


# the keys of a file that the vehicle's rig overrides (with_rig; the DVL check's bound is the
# vehicle's nominal performance), with where they come from instead
RIG_KEYS = {
    ("dvl", "position_b"): "the vehicle's DVL mounting (a run: its scenario's sensors:)",
    ("imu", "rate"): "the vehicle's IMU rate (a run: its scenario's sensors:)",
    ("dvl", "max_acceleration"): "the vehicle's nominal performance (thrust against drag)",
}


def rig_keys_in(path: str | Path) -> list[str]:
    """A note for each key of the file at ``path`` that is not taken from it (RIG_KEYS):
    ``"LINE:COL: dvl.position_b is ..."``; a file that does not load gives none (it is refused)."""
    try:
        node = config.read_yaml(path)
    except config.InputError:
        return []
    section = _section(node)
    node = node[section] if section else node
    src, notes = config.Source(str(path)), []
    for (section, key), instead in RIG_KEYS.items():
        part = node.get(section) if isinstance(node, dict) else None
        if isinstance(part, dict) and key in part:
            line, column = src.position(part, key)
            notes.append(f"{line}:{column}: {section}.{key} is not read from it: {instead}")
    return notes


def load_file(path: str | Path) -> LocalizationConfig:
    """A localization configuration file: the keys of :class:`LocalizationConfig` at its top
    level, or under one ``localization:`` section (as docs/localization.md shows them)."""
    loaded: LocalizationConfig = config.load(
        LocalizationConfig, path, section=_section(config.read_yaml(path))
    )
    return loaded


def _section(node: Any) -> str | None:
    """``"localization"`` where a file holds its keys under that one section, else None."""
    return "localization" if isinstance(node, dict) and list(node) == ["localization"] else None
