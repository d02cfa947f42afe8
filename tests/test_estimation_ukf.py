"""The manifold UKF core against filterpy's UnscentedKalmanFilter on a Euclidean problem."""

from __future__ import annotations

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter
from icedock.estimation.ukf import ManifoldUKF, psd_cholesky

DT = 0.1


def fx(x, dt=DT):
    """A nonlinear 4-state model (pendulum-like coupling) so the sigma points matter."""
    return np.array(
        [x[0] + dt * x[2], x[1] + dt * x[3], x[2] - dt * np.sin(x[0]), x[3] * np.cos(0.1 * x[1])]
    )


def hx(x):
    return np.array([np.hypot(x[0], x[1]), np.arctan2(x[1], x[0])])


def euclidean():
    return (lambda x, xi: x + xi), (lambda x, xs: xs - x), (lambda xs: xs[0])


def test_matches_filterpy_over_100_steps():
    """Same weights, same square root (filterpy's upper Cholesky rows are our lower factor's
    columns), one update per predict.  filterpy's update re-uses the *propagated* sigma
    points, which leave out Q; the additive-noise UKF (and ours) redraws them from the
    predicted (x, P).  filterpy does that too when told to, via compute_process_sigmas with
    the identity — documented for exactly this "update after something changed P" case.
    """
    n, alpha, beta, kappa = 4, 0.3, 2.0, 0.0
    q, r = np.diag([1e-3, 2e-3, 1e-3, 5e-4]), np.diag([0.01, 0.001])
    x0, p0 = np.array([1.0, 2.0, 0.1, -0.2]), np.diag([0.1, 0.2, 0.05, 0.05])
    ref = UnscentedKalmanFilter(n, 2, DT, hx, fx, MerweScaledSigmaPoints(n, alpha, beta, kappa))
    ref.x, ref.P, ref.Q, ref.R = x0.copy(), p0.copy(), q, r
    ukf = ManifoldUKF(alpha, beta, kappa)
    ret, inv, first = euclidean()
    x, p = x0.copy(), p0.copy()
    rng = np.random.default_rng(0)
    truth = x0.copy()
    for _ in range(100):
        truth = fx(truth) + rng.multivariate_normal(np.zeros(n), q)
        z = hx(truth) + rng.multivariate_normal(np.zeros(2), r)
        ref.predict()
        ref.compute_process_sigmas(DT, fx=lambda s, dt: s)
        ref.update(z)
        x, p, _ = ukf.predict(x, p, lambda xs: np.stack([fx(s) for s in xs]), q, ret, inv, first)
        innov = ukf.innovation(x, p, lambda xs: np.stack([hx(s) for s in xs]), z, r, ret)
        x, p = ukf.correct(x, p, innov, ret, first)
        assert np.allclose(x, ref.x, rtol=0.0, atol=1e-9)
        assert np.allclose(p, ref.P, rtol=0.0, atol=1e-9)
        assert np.allclose(innov.nu, ref.y, atol=1e-9) and np.allclose(innov.S, ref.S, atol=1e-9)
        np.linalg.cholesky(p)  # stays SPD


def test_iterated_update_on_linear_model_is_the_kalman_update():
    """With a linear h the Gauss–Newton iterations stop at the first step: the KF answer."""
    ukf = ManifoldUKF()
    ret, _, first = euclidean()
    h_mat = np.array([[1.0, 0.5, 0.0], [0.0, 1.0, -1.0]])
    x, p, r = np.array([0.3, -0.2, 1.0]), np.diag([1.0, 2.0, 0.5]), np.eye(2) * 0.1
    z = np.array([1.0, 0.4])
    prior, final = ukf.iterated_innovation(
        x, p, lambda xs: xs @ h_mat.T, z, r, ret, first, iterations=5
    )
    k = p @ h_mat.T @ np.linalg.inv(h_mat @ p @ h_mat.T + r)
    x_new, p_new = ukf.correct(x, p, final, ret, first)
    assert np.allclose(x_new, x + k @ (z - h_mat @ x), atol=1e-9)
    assert np.allclose(p_new, p - k @ h_mat @ p, atol=1e-9)
    assert np.isclose(
        prior.nis, (z - h_mat @ x) @ np.linalg.solve(h_mat @ p @ h_mat.T + r, z - h_mat @ x)
    )


def test_schmidt_update_leaves_considered_states_alone():
    ukf = ManifoldUKF()
    ret, _, first = euclidean()
    x, p = np.zeros(3), np.array([[1.0, 0.3, 0.2], [0.3, 1.0, 0.1], [0.2, 0.1, 0.5]])
    innov = ukf.innovation(
        x, p, lambda xs: xs[:, :1] + xs[:, 2:3], np.array([1.0]), np.eye(1) * 0.1, ret
    )
    x_new, p_new = ukf.correct(x, p, innov, ret, first, consider=np.array([2]))
    assert x_new[2] == 0.0 and p_new[2, 2] == p[2, 2]
    assert p_new[0, 0] < p[0, 0] and p_new[0, 2] != p[0, 2]
    np.linalg.cholesky(p_new)


def test_psd_cholesky_repairs_round_off():
    a = np.array([[1.0, 1.0], [1.0, 1.0 - 1e-17]])  # not PD by round-off
    chol, repaired = psd_cholesky(a)
    assert repaired and np.allclose(chol @ chol.T, a, atol=1e-12)
