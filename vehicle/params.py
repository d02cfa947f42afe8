"""Vehicle parameters: the *nominal* set the vehicle's software believes, and the *truth* set.

The nominal set is read from ``vehicle/data/auv.yaml`` (every number there names its source or
formula).  The truth set is what the simulator integrates: the nominal set perturbed by a
seeded :class:`Mismatch`, because a perfect model would inflate every success rate we report.
Only ``icedock.sim`` may call :func:`draw_truth`; controller, allocation and estimator take the
nominal set.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
from icedock import config
from icedock.config import Ranged
from icedock.contracts import GRAVITY


@dataclass(frozen=True)
class Thruster(Ranged):
    """One thruster as allocation and simulator see it: where it pushes, along which axis, how
    hard and how quickly."""

    name: str
    position: tuple[float, float, float]  # m, in body FRD, from CO
    direction: tuple[
        float, float, float
    ]  # unit thrust direction in body FRD for a positive command
    max_thrust: float = field(metadata={"min": 0.0, "unit": "N"})
    time_constant: float = field(
        default=0.15, metadata={"min": 0.0, "unit": "s"}
    )  # first-order lag

    def __post_init__(self):
        super().__post_init__()
        if abs(np.linalg.norm(self.direction) - 1.0) > 1e-6:
            raise ValueError(f"thruster {self.name}: direction must be a unit vector")


@dataclass(frozen=True)
class VehicleParams(Ranged):
    """A 6-DOF Fossen model of a hovering torpedo AUV, about the centre of the hull (CO = CB).

    Diagonal added mass and damping are stored as positive magnitudes (Fossen writes
    X_u̇ = −added_mass[0], X_u = −linear_damping[0], X_|u|u = −quadratic_damping[0]).
    """

    name: str
    length: float = field(metadata={"min": 0.0, "unit": "m"})
    diameter: float = field(metadata={"min": 0.0, "unit": "m"})
    mass: float = field(metadata={"min": 0.0, "unit": "kg"})
    volume: float = field(metadata={"min": 0.0, "unit": "m^3"})  # displaced volume when submerged
    inertia: tuple[float, float, float]  # kg m², principal moments about CG (Ixx, Iyy, Izz)
    cg: tuple[float, float, float]  # m, centre of gravity in FRD from CO (z > 0: below CB)
    added_mass: tuple[float, float, float, float, float, float]  # kg, kg m², about CO
    linear_damping: tuple[float, float, float, float, float, float]  # N s/m, N m s
    quadratic_damping: tuple[float, float, float, float, float, float]  # N s²/m², N m s²
    thrusters: list[Thruster]

    @property
    def r_g(self) -> np.ndarray:
        """The centre of gravity from CO in FRD, m, as an array (rigid-body and gravity terms)."""
        return np.asarray(self.cg)

    def weight(self) -> float:
        """Gravity force on the vehicle, N; against :meth:`buoyancy` it gives the trim."""
        return self.mass * GRAVITY

    def buoyancy(self, water_density: float) -> float:
        """Buoyancy when fully submerged, N."""
        return water_density * GRAVITY * self.volume

    def allocation_matrix(self) -> np.ndarray:
        """B (6×n): body wrench about CO per newton of each thruster's thrust."""
        cols = []
        for t in self.thrusters:
            d = np.asarray(t.direction)
            cols.append(np.concatenate([d, np.cross(t.position, d)]))
        return np.array(cols).T

    def max_thrusts(self) -> np.ndarray:
        """Each thruster's thrust limit, N, in :attr:`thrusters` order (allocation columns)."""
        return np.array([t.max_thrust for t in self.thrusters])

    def time_constants(self) -> np.ndarray:
        """Each thruster's first-order lag, s, in :attr:`thrusters` order."""
        return np.array([t.time_constant for t in self.thrusters])


@dataclass(frozen=True)
class Mismatch(Ranged):
    """How far the truth set may be from the nominal one.

    Each coefficient of a group is scaled by its own factor drawn uniformly from
    [1 − f, 1 + f].  Net buoyancy (the trim) is drawn separately, as an absolute error,
    because a real vehicle is trimmed: a 2 % mass error would otherwise mean a 20 N trim error
    no operator would leave.
    """

    mass: float = field(default=0.02, metadata={"min": 0.0, "max": 0.5})
    inertia: float = field(default=0.05, metadata={"min": 0.0, "max": 0.5})
    added_mass: float = field(default=0.10, metadata={"min": 0.0, "max": 0.5})
    damping: float = field(default=0.15, metadata={"min": 0.0, "max": 0.5})
    thruster_gain: float = field(default=0.05, metadata={"min": 0.0, "max": 0.5})
    net_buoyancy_n: float = field(default=1.5, metadata={"min": 0.0, "unit": "N"})
    # CG error along x and y (half that along z);
    # 0.5 mm against BG = 15 mm trims ±2° in pitch and roll
    cg_m: float = field(default=0.0005, metadata={"min": 0.0, "unit": "m"})

    @classmethod
    def uniform(cls, fraction: float) -> "Mismatch":
        """Every relative group at ``fraction`` (e.g. 0.2 for the "20 % model error" runs)."""
        return cls(
            mass=fraction,
            inertia=fraction,
            added_mass=fraction,
            damping=fraction,
            thruster_gain=fraction,
        )

    @classmethod
    def none(cls) -> "Mismatch":
        """A perfect model: :func:`draw_truth` then returns the nominal set, only renamed."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


DEFAULT_PARAMS = "auv.yaml"


def load_params(path: str | Path | None = None) -> VehicleParams:
    """The nominal parameter set (the packaged default unless a file is given)."""
    if path is None:
        with resources.as_file(resources.files("icedock.vehicle") / "data" / DEFAULT_PARAMS) as p:
            return config.load(VehicleParams, p)
    return config.load(VehicleParams, path)


def draw_truth(
    nominal: VehicleParams, mismatch: Mismatch, rng: np.random.Generator, water_density: float
) -> VehicleParams:
    """The truth set the simulator integrates (sim/ only).

    Trim is kept: the truth volume is chosen so that the truth net buoyancy equals the nominal
    one plus an error drawn from ±``mismatch.net_buoyancy_n``.
    """

    def scale(values, f):
        values = np.asarray(values, dtype=float)
        return tuple(values * rng.uniform(1.0 - f, 1.0 + f, size=values.shape))

    def scale_inertia(i):
        # one factor for Iyy and Izz: a body of revolution stays one (and Ixx + Iyy ≥ Izz holds)
        f_roll, f_bend = rng.uniform(1.0 - mismatch.inertia, 1.0 + mismatch.inertia, size=2)
        return (i[0] * f_roll, i[1] * f_bend, i[2] * f_bend)

    mass = nominal.mass * rng.uniform(1.0 - mismatch.mass, 1.0 + mismatch.mass)
    net_nominal = nominal.buoyancy(water_density) - nominal.weight()
    net_truth = net_nominal + rng.uniform(-mismatch.net_buoyancy_n, mismatch.net_buoyancy_n)
    volume = (net_truth + mass * GRAVITY) / (water_density * GRAVITY)
    cg = tuple(
        np.asarray(nominal.cg)
        + rng.uniform(-mismatch.cg_m, mismatch.cg_m, size=3) * np.array([1.0, 1.0, 0.5])
    )
    thrusters = [
        dataclasses.replace(
            t,
            max_thrust=t.max_thrust
            * rng.uniform(1 - mismatch.thruster_gain, 1 + mismatch.thruster_gain),
        )
        for t in nominal.thrusters
    ]
    return dataclasses.replace(
        nominal,
        name=nominal.name + " (truth)",
        mass=mass,
        volume=volume,
        cg=cg,
        inertia=scale_inertia(nominal.inertia),
        added_mass=scale(nominal.added_mass, mismatch.added_mass),
        linear_damping=scale(nominal.linear_damping, mismatch.damping),
        quadratic_damping=scale(nominal.quadratic_damping, mismatch.damping),
        thrusters=thrusters,
    )


def spheroid_added_mass(length: float, volume: float, water_density: float) -> np.ndarray:
    """Added mass (X_u̇, Y_v̇, Z_ẇ, K_ṗ, M_q̇, N_ṙ magnitudes) of the prolate spheroid of the hull's
    length and displaced volume, from Lamb's k-factors (Fossen 2011, §6.4.1, eqs. 6.88-6.93).
    K_ṗ is zero for a body of revolution.
    """
    a = length / 2.0
    b = np.sqrt(3.0 * volume / (4.0 * np.pi * a))
    e = np.sqrt(1.0 - (b / a) ** 2)
    log_term = np.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e**2) / e**3 * (0.5 * log_term - e)
    beta0 = 1.0 / e**2 - (1.0 - e**2) / (2.0 * e**3) * log_term
    k1 = alpha0 / (2.0 - alpha0)
    k2 = beta0 / (2.0 - beta0)
    k_rot = (
        e**4 * (beta0 - alpha0) / ((2.0 - e**2) * (2.0 * e**2 - (2.0 - e**2) * (beta0 - alpha0)))
    )
    m = 4.0 / 3.0 * np.pi * water_density * a * b * b
    i_y = 4.0 / 15.0 * np.pi * water_density * a * b * b * (a * a + b * b)
    return np.array([k1 * m, k2 * m, k2 * m, 0.0, k_rot * i_y, k_rot * i_y])
