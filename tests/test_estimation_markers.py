"""AprilTag corners on S²: the chart, the pixel-derived noise, PnP, and convergence near the
dock."""

from __future__ import annotations

import numpy as np
import pytest
from icedock.contracts import (
    CameraModel,
    CameraSample,
    DetectorModel,
    TagObservation,
    matrix_to_euler,
)
from icedock.estimation.config import LocalizationConfig
from icedock.estimation.markers import (
    TagMeasurement,
    calibrated_observation,
    levelled_pose_from_tags,
    s2_log,
    tangent_basis,
)
from scipy.stats import chi2
from synthetic_nav import NavScenario, generate, run_service, tag_ring

Z3 = chi2.ppf(0.9973, 1) ** 0.5


def test_s2_log_is_the_geodesic():
    rng = np.random.default_rng(0)
    b = rng.normal(size=(50, 3))
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    basis = tangent_basis(b)
    assert np.allclose(np.einsum("nij,nj->ni", basis, b), 0.0) and np.allclose(
        basis @ np.swapaxes(basis, 1, 2), np.eye(2)
    )
    v = rng.normal(size=(50, 2)) * 0.3  # exp_b(v) = cos|v| b + sin|v| Eᵀv/|v|
    n = np.linalg.norm(v, axis=1, keepdims=True)
    b_hat = np.cos(n) * b + np.sin(n) * np.einsum("nij,ni->nj", basis, v) / n
    assert np.allclose(s2_log(b, basis, b_hat[None])[0], v)


def test_bearing_noise_follows_the_pixel_noise():
    """R from σ_px and the pinhole Jacobian matches the scatter of bearings of noisy pixels."""
    cam = CameraModel()
    rng = np.random.default_rng(1)
    px = np.array([[320.0, 240.0], [20.0, 30.0], [600.0, 450.0], [100.0, 400.0]])
    b = cam.bearings(px)
    sigma_px = 0.5
    meas = TagMeasurement([TagObservation(0, px, b)], [_prior()], cam, [sigma_px])
    noisy = cam.bearings(
        (px[None] + rng.normal(0.0, sigma_px, (20000, 4, 2))).reshape(-1, 2)
    ).reshape(20000, 4, 3)
    chart = s2_log(b, meas.basis, noisy)  # (N, 4, 2)
    for i in range(4):
        model = meas.r[2 * i : 2 * i + 2, 2 * i : 2 * i + 2]
        # An entry of a sample covariance of N draws has a standard error ≤ max σ² √(2/N).
        tol = 4.0 * model.max() * np.sqrt(2.0 / len(chart))
        assert np.allclose(np.cov(chart[:, i].T), model, rtol=0.0, atol=tol)
    assert meas.r[2, 2] < 0.9 * meas.r[0, 0]  # off-centre corners are more precise in angle


def test_a_detections_reported_pixel_noise_is_its_weight():
    """A detection that reports σ_px is weighted by it (R ∝ σ²); one without is given the
    detector model's σ at its size."""
    cam, detector = CameraModel(), DetectorModel()
    px = np.array([[300.0, 220.0], [340.0, 220.0], [340.0, 260.0], [300.0, 260.0]])
    silent = TagObservation(0, px, cam.bearings(px))
    modelled = calibrated_observation(silent, cam, detector)
    assert modelled.sigma_px == detector.corner_sigma(40.0)
    reported = calibrated_observation(
        TagObservation(0, px, cam.bearings(px), 3.0 * modelled.sigma_px), cam, detector
    )
    assert reported.sigma_px == 3.0 * modelled.sigma_px
    r = [
        TagMeasurement([c.observation], [_prior()], cam, [c.sigma_px]).r
        for c in (modelled, reported)
    ]
    assert np.allclose(r[1], 9.0 * r[0], rtol=1e-12, atol=0.0)


def _prior():
    return tag_ring()[0]


def test_levelled_pose_recovers_heading_and_position_from_true_tags():
    """Roll and pitch given (as levelling gives them); pixel noise only, no initial guess."""
    run = generate(8, NavScenario(duration=2.0, calibration_error=False))
    priors = {t.tag_id: t for t in run.tag_priors}
    for s in run.of_type(CameraSample):
        k = run.index(s.t_valid)
        roll, pitch, yaw = matrix_to_euler(run.c_b_n[k])
        obs = [calibrated_observation(o, run.scenario.camera, DetectorModel()) for o in s.tags]
        position, c_b_n = levelled_pose_from_tags(
            [c.observation for c in obs],
            [priors[o.tag_id] for o in s.tags],
            run.scenario.camera,
            roll,
            pitch,
            [c.sigma_px for c in obs],
        )
        assert (
            np.linalg.norm(position - run.position[k]) < 0.3
        )  # a coplanar ring: weak in lateral/yaw
        assert (
            abs(position[2] - run.position[k, 2]) < 0.02
        )  # the vertical is not: the tilt is known
        assert abs(matrix_to_euler(c_b_n)[2] - yaw) < np.deg2rad(3.0)
        assert np.allclose(matrix_to_euler(c_b_n)[:2], (roll, pitch))


@pytest.mark.parametrize("seed", range(4))
def test_converges_from_1m_5deg_within_2s_of_seeing_the_ring(seed):
    """Start 1 m and 5° off with an honest covariance; tags from t = 1 s; judged at t = 3 s.

    The bound is the calibration the filter was given: a tag's σ_p and, at range r, r·σ_θ,
    σ_cal = √(σ_p² + (r σ_θ)²) per position axis and σ_θ in attitude, at 3σ.
    """
    run = generate(30 + seed, NavScenario(duration=3.5))
    samples = [s for s in run.samples if not (isinstance(s, CameraSample) and s.t_valid < 1.0)]
    p0 = np.diag([1.0**2] * 3 + [np.deg2rad(1.0) ** 2] * 2 + [np.deg2rad(5.0) ** 2] + [0.05**2] * 3)
    d = np.random.default_rng(seed).normal(size=3)
    err0 = np.zeros(9)
    err0[:3] = d / np.linalg.norm(d)
    err0[5] = np.deg2rad(5.0) * np.sign(d[0])
    result = run_service(
        run,
        LocalizationConfig(aiding="markers"),
        p0,
        initial_error=err0,
        samples=samples,
        epoch=0.5,
    )
    i = int(np.argmin(np.abs(result.t - 3.0)))
    tag = run.tag_priors[0]
    k = run.index(result.t[i])
    r = np.linalg.norm(run.position[k] - tag.position)
    sigma_cal = np.hypot(tag.sigma_position, r * tag.sigma_angle)
    assert np.all(np.abs(result.error[i, :3]) <= Z3 * sigma_cal)
    assert np.all(np.abs(result.error[i, 3:6]) <= Z3 * tag.sigma_angle)
    # and the filter knows it: the pose error's NEES within χ²(6)'s 99.9 % quantile
    e, p = result.error[i, :6], result.covariance[i][:6, :6]
    assert e @ np.linalg.solve(p, e) <= chi2.ppf(0.999, 6)
