"""Measurement models of the DVL, pressure, USBL and zero-velocity updates, and their gates.

Each model is a function of a batch of :class:`~icedock.estimation.ins.NavState` (the sigma
points) returning the predicted measurements (B, m); the UKF core does the rest.  The
pressure, USBL and zero-velocity models are affine in the tangent error, so they also give
their Jacobian H, and the filter updates them in closed form
(:meth:`~icedock.estimation.filter.NavFilter.linear_innovation`).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Callable

import numpy as np
from icedock.contracts import GRAVITY
from icedock.estimation import so3
from icedock.estimation.config import DvlConfig, PressureConfig
from icedock.estimation.ins import (
    ATT,
    BA,
    BP,
    E_BG,
    E_BP,
    E_CW,
    E_DA,
    E_DS,
    E_UT,
    E_UY,
    NAV_DIM,
    POS,
    UT,
    UY,
    VEL,
    NavState,
    cross,
)
from scipy.stats import chi2


@lru_cache(maxsize=256)
def chi2_threshold(probability: float, dof: int) -> float:
    """The χ²(dof) quantile a consistent filter's NIS stays below with ``probability``."""
    return float(chi2.ppf(probability, dof))


def dvl_model(
    gyro: np.ndarray, lever_b: np.ndarray, through_water: bool = False
) -> Callable[[NavState], np.ndarray]:
    """DVL: velocity over ground at the transducer, in b, as the head mounted off its told
    alignment by dθ and scaled by 1 + ds measures it: (1 + ds) exp(−[dθ]×) (C_n^b v + (ω − b_g)
    × r).  ``through_water``: the water track, the same with v − w (the current w, horizontal)."""

    def h(x: NavState) -> np.ndarray:
        v = x.v
        if through_water:
            v = v - np.pad(x.e[:, E_CW], ((0, 0), (0, 1)))
        u = np.einsum("bji,bj->bi", x.c, v) + cross(gyro - x.e[:, E_BG], lever_b)
        head = np.einsum("bij,bj->bi", so3.exp(-x.e[:, E_DA]), u)
        z: np.ndarray = (1.0 + x.e[:, E_DS, None]) * head
        return z

    return h


def pressure_model(cfg: PressureConfig) -> Callable[[NavState], np.ndarray]:
    """Absolute pressure p = p_atm + δp_atm + ρ g z (the sensor at the body origin)."""
    rho_g = cfg.water_density * GRAVITY

    def h(x: NavState) -> np.ndarray:
        return (cfg.atmospheric_pressure + x.e[:, E_BP] + rho_g * x.p[:, 2])[:, None]

    return h


def pressure_jacobian(cfg: PressureConfig) -> np.ndarray:
    """H of :func:`pressure_model` over the vehicle's tangent: ρg on depth, 1 on the offset."""
    jac = np.zeros((1, NAV_DIM))
    jac[0, POS.start + 2], jac[0, BP] = cfg.water_density * GRAVITY, 1.0
    return jac


_QUARTER_TURN = np.array([[0.0, -1.0], [1.0, 0.0]])  # d/dψ of a 2-D rotation by ψ, at ψ = 0


def usbl_model(transceiver_n: np.ndarray) -> Callable[[NavState], np.ndarray]:
    """USBL fix shifted to the filter's time (paper eq. 3), as the base computes it with its
    survey of the transceiver at ``transceiver_n``: ẑ = p + ut + uψ J (p − p_t), north and east
    (the survey's offset, and its heading error turning the fix about the transceiver, to first
    order in the angle)."""
    t_ne = np.asarray(transceiver_n, float)[:2]

    def h(x: NavState) -> np.ndarray:
        r = x.p[:, :2] - t_ne
        turn = x.e[:, E_UY, None] * (r @ _QUARTER_TURN.T)
        z: np.ndarray = x.p[:, :2] + x.e[:, E_UT] + turn
        return z

    return h


def usbl_jacobian(
    x: NavState,
    transceiver_n: np.ndarray,
    delay: float,
    c_b_n: np.ndarray,
    specific_force_n: np.ndarray,
) -> np.ndarray:
    """H (2 × NAV_DIM) of the shifted fix (:func:`usbl_model`) over the tangent error, at x.

    The survey terms: I on ut, J (p − p_t) on uψ, and I + uψ J on the position (the model is
    bilinear in uψ and p; at uψ ~ 1e-3 rad the second-order term is far below a millimetre).
    The shift p(t) − p(t − k) added to the fix was dead reckoned by the filter itself, so the
    shifted fix errs by the filter's own velocity and acceleration error carried back over the
    delay k.  To first order, over a constant δa:

        δp(t − k) = δp(t) − k δv(t) + ½ k² δa,   δa = −[f_n]× δθ − Ĉ δb_a

    (f_n: the specific force in n; the INS's own δa, :func:`~icedock.estimation.ins.
    error_jacobian`).  With a velocity the DVL pins, this is Solution E's H = [I 0 0]; without
    it (in the dock, inside the DVL's blanking distance) a fix is no longer taken to pin p(t)
    when it speaks of p(t − k), and the filter does not mistake an offset for a velocity.
    """
    rotation = np.eye(2) + x.e[0, E_UY] * _QUARTER_TURN
    h = np.zeros((2, NAV_DIM))
    h[:, POS.start : POS.start + 2] = rotation
    h[:, VEL.start : VEL.start + 2] = -delay * rotation
    half_k2 = 0.5 * delay * delay
    h[:, ATT] = -half_k2 * rotation @ so3.hat(np.asarray(specific_force_n, float))[:2]
    h[:, BA] = -half_k2 * rotation @ c_b_n[:2]
    h[:, UT] = np.eye(2)
    h[:, UY] = _QUARTER_TURN @ (x.p[0, :2] - np.asarray(transceiver_n, float)[:2])
    return h


def velocity_model(x: NavState) -> np.ndarray:
    """The velocity in n: what a zero-velocity update compares with the INS's change since the
    switch's report (:func:`zero_velocity_jacobian`)."""
    v: np.ndarray = x.v
    return v


def zero_velocity_jacobian(
    delay: float, c_b_n: np.ndarray, specific_force_n: np.ndarray
) -> np.ndarray:
    """H (3 × NAV_DIM) of a zero velocity valid ``delay`` s before the filter's time.

    The switch says v(t − k) = 0, and v̂(t − k) = v̂(t) − Δv with Δv the INS's own velocity
    change over the delay (:class:`~icedock.estimation.delay.DisplacementBuffer`), so Δv is
    measured with h(x) = v(t).  Δv was integrated by the filter itself and errs by its
    acceleration error carried over the delay, to first order over a constant δa:

        δv(t − k) = δv(t) − k δa,   δa = −[f_n]× δθ − Ĉ δb_a

    (as :func:`usbl_jacobian`): a tilt error read as an acceleration is not a velocity error
    at the report's time.
    """
    h = np.zeros((3, NAV_DIM))
    h[:, VEL] = np.eye(3)
    h[:, ATT] = delay * so3.hat(np.asarray(specific_force_n, float))
    h[:, BA] = delay * c_b_n
    return h


def implausible_speed_increase(
    z: np.ndarray,
    z_pred: np.ndarray,
    s: np.ndarray,
    elapsed: float,
    cfg: DvlConfig,
    max_acceleration: np.ndarray,
) -> bool:
    """True when z implies a speed increase on some body axis that no thrust can produce.

    Per axis, |z| may exceed the predicted |ẑ| by at most what the vehicle's maximum
    acceleration (plus margin) achieves over the time since the last accepted DVL sample,
    plus 3σ of the predicted measurement.  Only *increases* are tested: a sudden stop is
    physical (the vehicle hit the cone), and a stream of them must reach the filter (through
    the χ² gate's consensus), or a stuck vehicle would be hidden behind the gate.
    """
    allowed = (max_acceleration + cfg.acceleration_margin) * elapsed + 3.0 * np.sqrt(np.diag(s))
    return bool(np.any(np.abs(z) - np.abs(z_pred) > allowed))
