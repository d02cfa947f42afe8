"""The strapdown step's error Jacobian against the step itself, and the two IMU propagations
(Jacobian and unscented) against each other on the same samples."""

from __future__ import annotations

import numpy as np
import pytest
from icedock.contracts import GRAVITY, euler_to_matrix
from icedock.estimation.config import LocalizationConfig
from icedock.estimation.filter import NavFilter
from icedock.estimation.ins import (
    NAV_DIM,
    POS,
    VEL,
    NavState,
    ProcessNoise,
    error_jacobian,
    first,
    inv_retract,
    mechanize,
    retract,
)
from icedock.estimation.ukf import ManifoldUKF

DT = 0.01  # s, the IMU step
# a turning, pitching vehicle with biases: every block of F is exercised
STATE = NavState.single(
    euler_to_matrix(0.2, -0.3, 1.1),
    (1.0, -2.0, 3.0),
    v=(0.4, -0.2, 0.1),
    bg=(1e-3, -2e-3, 5e-4),
    ba=(0.02, -0.01, 0.03),
    bp=50.0,
    bp_rate=0.3,
)
GYRO, ACCEL = np.array([0.3, -0.2, 0.5]), np.array([0.4, 0.2, -9.6])


def test_error_jacobian_is_the_derivative_of_the_step():
    """Central differences of ξ ↦ f(x ⊞ ξ) ⊟ f(x): exact up to ε² (the step is smooth) and
    the first-order right Jacobian of SO(3), |ω dt|² / 6 ≈ 6e-6 relative in the δbg column."""
    after = mechanize(STATE, GYRO, ACCEL, DT)
    eps = 1e-6
    numeric = np.empty((NAV_DIM, NAV_DIM))
    for j in range(NAV_DIM):
        d = np.zeros((2, NAV_DIM))
        d[0, j], d[1, j] = eps, -eps
        moved = inv_retract(after, mechanize(retract(STATE, d), GYRO, ACCEL, DT))
        numeric[:, j] = (moved[0] - moved[1]) / (2 * eps)
    jac = error_jacobian(STATE, after.c, GYRO, ACCEL, DT)
    # tolerance: the J_r truncation, |ω dt|²/6 of a column of size dt, plus round-off of the
    # differences (1e-16 × |state| / ε ≈ 1e-9)
    omega_dt = np.linalg.norm(GYRO - STATE.e[0, 6:9]) * DT
    np.testing.assert_allclose(jac, numeric, rtol=0, atol=DT * omega_dt**2 / 6 + 1e-8)


def _with_markers(f: NavFilter, count: int) -> None:
    """Markers correlated with the vehicle's position (0.5), as after tag updates."""
    for k in range(count):
        f.x = f.x.append_marker(np.array([5.0, float(k), 2.0]), np.eye(3))
        n = f.p.shape[0]
        p = np.zeros((n + 6, n + 6))
        p[:n, :n] = f.p
        p[n:, n:] = 0.04 * np.eye(6)
        p[n : n + 3, :3] = p[:3, n : n + 3] = 0.5 * 0.2 * np.sqrt(f.p[0, 0]) * np.eye(3)
        f.p = p
        f.marker_ids.append(k)


@pytest.mark.parametrize("markers", [0, 2])
def test_jacobian_and_unscented_propagation_agree_between_updates(markers):
    """One second of IMU steps of a manoeuvring vehicle (the longest gap between aiding
    updates: USBL at 1 Hz; DVL, pressure and camera come at 5-50 Hz) from an operating prior
    (0.5 m, tilt 0.3°, heading 2°, 0.02 m/s): the two propagations keep the same covariance
    within 1 %, the markers' cross-covariance included, and the same mean within 1 % of σ
    plus what the unscented transform adds beyond first order: the attitude error's mean
    shortening of the specific force, ½ (σ_ψ² a_h + σ_tilt² g) t on velocity (3e-4 m/s)
    and half that times t on position."""
    cfg = LocalizationConfig()
    noise = ProcessNoise(cfg.imu, cfg.pressure)
    tilt, heading = np.deg2rad(0.3), np.deg2rad(2.0)
    p0 = np.diag(
        [0.25] * 3
        + [tilt**2, tilt**2, heading**2]
        + [4e-4] * 3
        + [1e-8] * 3
        + [1e-4] * 3
        + [100.0, 0.01]
        + [0.05**2] * 2
        + [np.deg2rad(0.1) ** 2]
        + [np.deg2rad(0.2) ** 2] * 3
        + [1e-6]
        + [np.deg2rad(0.2) ** 2] * 3
        + [0.05**2] * 2
    )
    filters = [
        NavFilter(ManifoldUKF(1e-3, 2.0, 0.0), noise, 0.0, STATE, p0, jacobian_predict=j)
        for j in (True, False)
    ]
    for f in filters:
        _with_markers(f, markers)
    a_h, seconds = 0.3, 1.0  # m/s², the horizontal acceleration
    for tk in np.arange(int(seconds / DT)) * DT:
        gyro = np.array([0.05 * np.sin(tk), 0.03, 0.2 * np.cos(0.5 * tk)])
        a_n = np.array([a_h * np.cos(tk), a_h * np.sin(tk), 0.0])
        accel = filters[1].x.c[0].T @ (a_n - np.array([0.0, 0.0, GRAVITY]))  # f = C^T (a - g)
        for f in filters:
            f.predict(gyro, accel, DT)
    jac, ut = filters
    sigma = np.sqrt(np.diag(ut.p))
    second_order = np.zeros_like(sigma)
    second_order[VEL] = 0.5 * (heading**2 * a_h + tilt**2 * GRAVITY) * seconds
    second_order[POS] = second_order[VEL] * seconds / 2.0
    np.testing.assert_array_less(
        np.abs(inv_retract(first(ut.x), jac.x)[0]), 0.01 * sigma + second_order
    )
    # within 1 % on the scale of each entry, σ_i σ_j (a correlation off by less than 0.01)
    off = np.abs(jac.p - ut.p) / np.outer(sigma, sigma)
    assert off.max() < 0.01, np.unravel_index(off.argmax(), off.shape)
