"""PID with feedback linearization (paper III-A; Fossen 2011 §12.3) and thrust allocation.

The controller turns a reference (position, attitude, velocity feed-forward in NED) and the
vehicle's *estimated* state into normalised thruster commands, using only the **nominal**
parameters:

    τ = M a_cmd + C_RB(ν)ν + C_A(ν)ν + D(ν)ν − g_nominal(η)
    a_cmd = −K_p e − K_d (ν − ν_ref) − K_i ∫e          (per DOF, in the body frame)

where e stacks the body-frame position error Cᵀ(p − p_ref) and the attitude error
log(C_refᵀ C).  With the model exact the closed loop is six decoupled mass-spring-dampers, so
the gains are natural frequencies and damping ratios.  Roll is not actuated (the thruster layout
has no roll authority; CG below CB makes it passively stable) and drops out of the allocation.

Allocation: the weighted least-squares thrust for the requested wrench; when that would exceed a
thruster's limit, a bounded least-squares problem (scipy's ``lsq_linear``) finds the best
feasible thrusts, weighting heave and pitch (depth, attitude) over yaw over surge and sway, so
saturation degrades the least safety-relevant axes first instead of clipping thrusters one by
one (which rotates the wrench).  The integrators stop while the allocation saturates
(conditional integration anti-windup) and are clamped to a configured bound.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from icedock.config import Ranged
from icedock.estimation import so3  # the tested SO(3) log: scipy's Rotation costs 10x more here
from icedock.vehicle import model
from icedock.vehicle.params import VehicleParams
from scipy.optimize import lsq_linear

ACTUATED = [0, 1, 2, 4, 5]  # X, Y, Z, M, N (no roll authority)


@dataclass(frozen=True)
class ControlConfig(Ranged):
    """Gains as closed-loop natural frequency (rad/s) and damping ratio.

    Per DOF, in the order x y z roll pitch yaw.
    """

    natural_frequency: tuple[float, float, float, float, float, float] = (
        0.6,
        0.6,
        0.6,
        0.0,
        1.5,
        2.0,
    )
    damping_ratio: tuple[float, float, float, float, float, float] = (1.0, 1.0, 1.0, 0.0, 1.0, 1.0)
    # integral gain as a fraction of ω_n³ (0.1: the integrator's pole an order below the PD's)
    integral_fraction: float = field(default=0.1, metadata={"min": 0.0, "max": 1.0})
    integral_limit: tuple[float, float, float, float, float, float] = (
        0.5,
        0.5,
        0.5,
        0.0,
        0.2,
        0.2,
    )  # m, rad
    allocation_weights: tuple[float, float, float, float, float] = (
        1.0,
        1.0,
        4.0,
        4.0,
        2.0,
    )  # X Y Z M N
    water_density: float = field(
        default=1000.0, metadata={"min": 900.0, "max": 1100.0, "unit": "kg/m^3"}
    )
    rate_hz: float = field(default=50.0, metadata={"min": 1.0, "unit": "Hz"})


@dataclass(frozen=True)
class Reference:
    """What guidance asks of the controller at one instant."""

    position: np.ndarray  # m, NED
    c_ref_n: np.ndarray  # desired attitude C_b^n
    velocity_n: np.ndarray = field(default_factory=lambda: np.zeros(3))  # m/s, NED feed-forward
    yaw_rate: float = 0.0  # rad/s feed-forward
    wrench_b: np.ndarray = field(
        default_factory=lambda: np.zeros(6)
    )  # N, N m: body wrench feed-forward (e.g. "thrust forward")
    # N: when set, surge is open loop: exactly this force, no position, velocity or drag terms
    # (pushing into the dock, where the end stop, not the controller, decides where it stops)
    surge_force: float | None = None


class Allocator:
    """Body wrench → thrusts within limits (see the module docstring for the saturation policy)."""

    def __init__(self, params: VehicleParams, weights):
        self.b = params.allocation_matrix()[ACTUATED]
        self.w = np.diag(weights)
        self.f_max = params.max_thrusts()
        self.pinv = np.linalg.pinv(self.w @ self.b) @ self.w

    def allocate(self, tau: np.ndarray) -> tuple[np.ndarray, bool]:
        """Thrusts (N) for a 6-D wrench, and whether the limits were active."""
        t = tau[ACTUATED]
        f = self.pinv @ t
        if np.all(np.abs(f) <= self.f_max):
            return f, False
        sol = lsq_linear(
            self.w @ self.b, self.w @ t, bounds=(-self.f_max, self.f_max), method="bvls"
        )
        return sol.x, True


class Controller:
    """Feedback-linearizing PID on the nominal model; call :meth:`update` at ``rate_hz``."""

    def __init__(self, nominal: VehicleParams, cfg: ControlConfig = ControlConfig()):
        self.p = nominal
        self.cfg = cfg
        self.m = model.mass_matrix(nominal)
        wn, zeta = np.asarray(cfg.natural_frequency), np.asarray(cfg.damping_ratio)
        self.kp, self.kd, self.ki = wn**2, 2.0 * zeta * wn, cfg.integral_fraction * wn**3
        self.allocator = Allocator(nominal, cfg.allocation_weights)
        self.integral = np.zeros(6)
        self.dt = 1.0 / cfg.rate_hz
        self.saturated = False

    def reset(self) -> None:
        """Zero the integrators, so a new manoeuvre does not inherit the last one's wind-up."""
        self.integral[:] = 0.0

    def error(self, position, c_b_n, ref: Reference) -> np.ndarray:
        """Body-frame pose error (position, rotation vector of C_refᵀ C)."""
        e_p = c_b_n.T @ (position - ref.position)
        e_r = so3.log(ref.c_ref_n.T @ c_b_n)
        return np.concatenate([e_p, e_r])

    def update(self, position, c_b_n, nu, ref: Reference) -> np.ndarray:
        """Normalised thruster commands (−1…1) for the estimated state (p, C_b^n, ν)."""
        e = self.error(position, c_b_n, ref)
        nu_ref = np.concatenate(
            [c_b_n.T @ ref.velocity_n, c_b_n.T @ np.array([0.0, 0.0, ref.yaw_rate])]
        )
        if not self.saturated:
            lim = np.asarray(self.cfg.integral_limit)
            self.integral = np.clip(self.integral + e * self.dt, -lim, lim)
        a_cmd = -self.kp * e - self.kd * (nu - nu_ref) - self.ki * self.integral
        if ref.surge_force is not None:
            self.integral[0] = a_cmd[0] = 0.0
        tau = (
            self.m @ a_cmd
            + model.coriolis_rigid_body(self.p, nu)
            + model.coriolis_added(np.asarray(self.p.added_mass), nu)
            + model.damping(self.p, nu)
            - model.weight_wrench(self.p, c_b_n)
            - model.buoyancy_wrench(self.p, position, c_b_n, self.cfg.water_density)
            + ref.wrench_b
        )
        if ref.surge_force is not None:
            tau[0] = ref.surge_force
        f, self.saturated = self.allocator.allocate(tau)
        return f / self.allocator.f_max
