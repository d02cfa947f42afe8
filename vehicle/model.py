"""The 6-DOF Fossen model of the hovering AUV (Fossen 2011, ch. 6-8), in body FRD about CO.

    M_RB ν̇ + C_RB(ν) ν + M_A ν̇_r + C_A(ν_r) ν_r + D(ν_r) ν_r + g(η) = τ

with ν = (v, ω) the body velocity, ν_r = ν − ν_c the velocity relative to a current that is
constant in NED (so v̇_c = −ω × v_c in the body frame), M_A and D diagonal.  The terms are pure
functions of the parameters and the state: the controller uses them with the nominal set (for
feedback linearization), the simulator with the truth set (forces it applies to the MuJoCo body),
and :class:`FossenModel` integrates them with RK4 as an independent reference for the MuJoCo body.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from icedock.contracts import GRAVITY
from icedock.vehicle.params import VehicleParams
from scipy.spatial.transform import Rotation


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (numpy.cross costs ~50 µs a call: too much for the 500 Hz physics)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w) — scipy's order.

    scipy is the reference in tests.
    """
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def skew(v: np.ndarray) -> np.ndarray:
    """S(v) with S(v) w = v × w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def inertia_about_co(p: VehicleParams) -> np.ndarray:
    """I_o = I_g − m S(r_g)² (parallel-axis theorem, Fossen 2011 eq. 3.37)."""
    s = skew(p.r_g)
    return np.diag(p.inertia) - p.mass * s @ s


def rigid_body_mass(p: VehicleParams) -> np.ndarray:
    """M_RB about CO (Fossen 2011 eq. 3.44)."""
    m, s = p.mass, skew(p.r_g)
    return np.block([[m * np.eye(3), -m * s], [m * s, inertia_about_co(p)]])


def mass_matrix(p: VehicleParams) -> np.ndarray:
    """M = M_RB + M_A."""
    return rigid_body_mass(p) + np.diag(p.added_mass)


def coriolis_rigid_body(p: VehicleParams, nu: np.ndarray) -> np.ndarray:
    """C_RB(ν) ν, in the velocity-independent-of-v parametrisation (Fossen 2011 eq. 3.57)."""
    v, w = nu[:3], nu[3:]
    m, rg = p.mass, p.r_g
    force = m * cross(w, v) + m * cross(w, cross(w, rg))
    moment = m * cross(rg, cross(w, v)) + cross(w, inertia_about_co(p) @ w)
    return np.concatenate([force, moment])


def coriolis_added(added_mass: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
    """C_A(ν_r) ν_r for diagonal added mass (Fossen 2011 eq. 6.43): the Munk moment and its kin.

    With a₁ = M_A,t v and a₂ = M_A,r ω the force is ω × a₁ and the moment v × a₁ + ω × a₂.
    """
    v, w = nu_r[:3], nu_r[3:]
    a1 = added_mass[:3] * v
    a2 = added_mass[3:] * w
    return np.concatenate([cross(w, a1), cross(v, a1) + cross(w, a2)])


def damping(p: VehicleParams, nu_r: np.ndarray) -> np.ndarray:
    """D(ν_r) ν_r: linear plus quadratic, diagonal."""
    return (np.asarray(p.linear_damping) + np.asarray(p.quadratic_damping) * np.abs(nu_r)) * nu_r


# --------------------------------------------------------------------------- hydrostatics
@functools.lru_cache(maxsize=16)
def _hull_slices(
    length: float, diameter: float, volume: float, n: int = 36
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slice centres x (body), local radius and volume weight (summing to ``volume``).

    The hull is a cylinder with semi-ellipsoidal ends of semi-axis equal to its radius.
    """
    half, r = length / 2.0, diameter / 2.0
    x = (np.arange(n) + 0.5) / n * length - half
    over = np.clip((np.abs(x) - (half - r)) / r, 0.0, 1.0)
    radius = r * np.sqrt(1.0 - over**2)
    w = radius**2
    return x, radius, w / w.sum() * volume


def submerged_fraction(depth_of_centre: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Fraction of a circular cross-section below the surface (z = 0, NED), by its centre depth."""
    phi = np.arccos(np.clip(-depth_of_centre / np.maximum(radius, 1e-9), -1.0, 1.0))
    return (phi - np.sin(phi) * np.cos(phi)) / np.pi


def fully_submerged(p: VehicleParams, position: np.ndarray, sin_pitch_down: float) -> bool:
    """Whether the whole hull is below the surface; ``sin_pitch_down`` is the hull axis's
    vertical component (C_b^n[2, 0], the same in FRD and FLU)."""
    return position[2] - abs(sin_pitch_down) * p.length / 2.0 > p.diameter / 2.0


def buoyancy_wrench(
    p: VehicleParams, position: np.ndarray, c_b_n: np.ndarray, water_density: float
) -> np.ndarray:
    """Buoyancy on the vehicle as a body wrench about CO (force up in NED, i.e. −z).

    Slices of the hull that break the surface lose their share, so a buoyant vehicle floats
    instead of rising forever; fully submerged it is ρ g V at CO.
    """
    up_b = -c_b_n[2]  # NED up (0, 0, −1) in the body frame
    if fully_submerged(p, position, c_b_n[2, 0]):
        return np.concatenate([p.buoyancy(water_density) * up_b, np.zeros(3)])
    x, radius, vol = _hull_slices(p.length, p.diameter, p.volume)
    depth = position[2] + x * c_b_n[2, 0]  # slice centres lie on the body x axis
    forces_per_slice = water_density * GRAVITY * vol * submerged_fraction(depth, radius)
    moment_arm = float(forces_per_slice @ x)
    return np.concatenate(
        [forces_per_slice.sum() * up_b, cross(np.array([moment_arm, 0.0, 0.0]), up_b)]
    )


def weight_wrench(p: VehicleParams, c_b_n: np.ndarray) -> np.ndarray:
    """Gravity on the vehicle as a body wrench about CO (acting at CG)."""
    f = c_b_n.T @ np.array([0.0, 0.0, p.weight()])
    return np.concatenate([f, cross(p.r_g, f)])


def current_in_body(c_b_n: np.ndarray, current_ned: np.ndarray) -> np.ndarray:
    """ν_c: the (irrotational) water current as a 6-vector in the body frame."""
    return np.concatenate([c_b_n.T @ current_ned, np.zeros(3)])


def hydrodynamic_wrench(
    p: VehicleParams, nu: np.ndarray, c_b_n: np.ndarray, current_ned: np.ndarray
) -> np.ndarray:
    """The velocity-dependent fluid wrench −C_A(ν_r)ν_r − D(ν_r)ν_r (body, about CO)."""
    return hydrodynamic_wrench_body(p, nu - current_in_body(c_b_n, current_ned))


def hydrodynamic_wrench_body(p: VehicleParams, nu_r: np.ndarray) -> np.ndarray:
    """−C_A(ν_r)ν_r − D(ν_r)ν_r from the velocity relative to the water, in any body frame a
    proper rotation away from FRD (diagonal M_A and D keep their form under it)."""
    return -coriolis_added(np.asarray(p.added_mass), nu_r) - damping(p, nu_r)


def max_acceleration(p: VehicleParams, water_density: float = 1025.0) -> np.ndarray:
    """Largest body acceleration (|u̇|, |v̇|, |ẇ|, m/s²) the thrusters can produce from rest.

    At rest damping and Coriolis vanish, so ν̇ = M⁻¹ (τ + net buoyancy).  The DVL outlier gate
    uses this bound: a measured velocity increase faster than this is not physical.
    """
    b, f = p.allocation_matrix(), p.max_thrusts()
    m_inv = np.linalg.inv(mass_matrix(p))
    # |ν̇_i| is maximised by each thruster at full thrust in the sign that helps axis i
    gains = np.abs(m_inv[:3] @ b) @ f
    net_buoyancy = abs(p.buoyancy(water_density) - p.weight())
    return gains + np.abs(m_inv[:3, 2]) * net_buoyancy


# --------------------------------------------------------------------------- reference model
@dataclass
class VehicleState:
    """The full state the reference model integrates."""

    position: np.ndarray  # m, NED
    c_b_n: np.ndarray  # C_b^n
    nu: np.ndarray  # (u, v, w, p, q, r), body FRD
    thrust: np.ndarray  # N, each thruster's present thrust (after its lag)


# (position, quaternion (x, y, z, w), ν, thrust): what RK4 integrates, or its time derivative
_Rk4State = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


class FossenModel:
    """RK4 integration of the Fossen model with thruster lag.

    The reference the MuJoCo body must match.
    """

    def __init__(
        self, params: VehicleParams, water_density: float = 1000.0, current_ned=(0.0, 0.0, 0.0)
    ):
        self.p = params
        self.rho = water_density
        self.current = np.asarray(current_ned, dtype=float)
        self.m_inv = np.linalg.inv(mass_matrix(params))
        self.b = params.allocation_matrix()
        self.f_max = params.max_thrusts()
        self.tau_thr = params.time_constants()

    def _derivatives(
        self,
        position: np.ndarray,
        quat: np.ndarray,
        nu: np.ndarray,
        thrust: np.ndarray,
        command: np.ndarray,
    ) -> _Rk4State:
        """Time derivatives of (position, quaternion, ν, thrust) under ``command``."""
        c = quat_to_matrix(quat)
        tau = self.b @ thrust
        nu_c = current_in_body(c, self.current)
        # M_A ν̇_r = M_A (ν̇ − ν̇_c) with ν̇_c = (−ω × v_c, 0) for a current constant in NED
        nu_c_dot = np.concatenate([-cross(nu[3:], nu_c[:3]), np.zeros(3)])
        rhs = (
            tau
            - coriolis_rigid_body(self.p, nu)
            + hydrodynamic_wrench(self.p, nu, c, self.current)
            + buoyancy_wrench(self.p, position, c, self.rho)
            + weight_wrench(self.p, c)
            + np.asarray(self.p.added_mass) * nu_c_dot
        )
        nu_dot = self.m_inv @ rhs
        w = nu[3:]
        # quaternion (x, y, z, w) kinematics: q̇ = ½ q ⊗ (ω, 0)
        qx, qy, qz, qw = quat
        q_dot = 0.5 * np.array(
            [
                qw * w[0] + qy * w[2] - qz * w[1],
                qw * w[1] + qz * w[0] - qx * w[2],
                qw * w[2] + qx * w[1] - qy * w[0],
                -qx * w[0] - qy * w[1] - qz * w[2],
            ]
        )
        target = np.clip(command, -1.0, 1.0) * self.f_max
        thrust_dot = (target - thrust) / self.tau_thr
        return c @ nu[:3], q_dot, nu_dot, thrust_dot

    def step(self, state: VehicleState, command: np.ndarray, dt: float) -> VehicleState:
        """Advance by ``dt`` with thruster commands (normalised −1…1) held constant."""
        y0 = (state.position, Rotation.from_matrix(state.c_b_n).as_quat(), state.nu, state.thrust)

        def add(y: _Rk4State, k: _Rk4State, h: float) -> _Rk4State:
            return (y[0] + h * k[0], y[1] + h * k[1], y[2] + h * k[2], y[3] + h * k[3])

        k1 = self._derivatives(*y0, command)
        k2 = self._derivatives(*add(y0, k1, dt / 2), command)
        k3 = self._derivatives(*add(y0, k2, dt / 2), command)
        k4 = self._derivatives(*add(y0, k3, dt), command)
        y = tuple(
            a + dt / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4)
            for a, b1, b2, b3, b4 in zip(y0, k1, k2, k3, k4)
        )
        quat = y[1] / np.linalg.norm(y[1])
        return VehicleState(y[0], Rotation.from_quat(quat).as_matrix(), y[2], y[3])
