"""The estimate the vehicle flies on: each USBL fix's correction blended in over a time
constant (estimation/output.py), against the paper's "jitter" at USBL arrivals."""

from __future__ import annotations

import numpy as np
from icedock.estimation.config import LocalizationConfig, UsblConfig
from icedock.estimation.output import CorrectionBlend
from icedock.estimation.service import LocalizationService
from synthetic_nav import NavRun, NavScenario, generate

POSITION = np.array([4.0, -1.0, 3.0])
COVARIANCE = np.diag(np.arange(1.0, 10.0)) * 1e-4
CORRECTION = np.array([0.03, -0.04, 0.002])


def test_a_correction_is_let_through_with_the_time_constant_and_counted_in_the_covariance():
    blend = CorrectionBlend(2.0)
    blend.output(10.0, POSITION, COVARIANCE)
    blend.hold(CORRECTION)  # the filter has just moved by CORRECTION
    out, cov = blend.output(10.0, POSITION + CORRECTION, COVARIANCE)
    np.testing.assert_array_equal(out, POSITION)  # no time has passed: no jump
    np.testing.assert_allclose(cov[:3, :3], COVARIANCE[:3, :3] + np.outer(CORRECTION, CORRECTION))
    np.testing.assert_array_equal(cov[3:, :], COVARIANCE[3:, :])
    for _ in range(2):  # asked twice at the same time (behaviours within a tick): one decay
        out, cov = blend.output(12.0, POSITION + CORRECTION, COVARIANCE)
        np.testing.assert_allclose(out, POSITION + CORRECTION * (1.0 - np.exp(-1.0)))
    held = CORRECTION * np.exp(-1.0)
    np.testing.assert_allclose(cov[:3, :3], COVARIANCE[:3, :3] + np.outer(held, held))
    out, cov = blend.output(60.0, POSITION + CORRECTION, COVARIANCE)  # 24 τ: let go
    np.testing.assert_array_equal(out, POSITION + CORRECTION)
    assert cov is COVARIANCE


def test_no_time_constant_or_a_reset_passes_the_filter_through():
    for blend in (CorrectionBlend(0.0), CorrectionBlend(2.0)):
        blend.output(0.0, POSITION, COVARIANCE)
        blend.hold(CORRECTION)
        if blend.tau:
            blend.reset()  # a re-anchoring or a new start is a jump the vehicle must see
        out, cov = blend.output(0.02, POSITION + CORRECTION, COVARIANCE)
        np.testing.assert_array_equal(out, POSITION + CORRECTION)
        assert cov is COVARIANCE


def fly(run: NavRun, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The service's estimate at 50 Hz over the run, as the runtime reads it: the horizontal
    steps beyond the estimate's own motion at the steps that fused a fix and at the others, the
    horizontal error against truth, and the position NEES."""
    cfg = LocalizationConfig(aiding="usbl", usbl=UsblConfig(blend_time_constant=tau))
    svc = LocalizationService(cfg, run.tag_priors, run.scenario.camera)
    p0 = np.diag([0.05**2] * 3 + [np.deg2rad(0.5) ** 2] * 3 + [0.02**2] * 3)
    svc.initialize(0.0, run.position[0], run.c_b_n[0], p0, run.velocity[0])
    fused: list[bool] = []
    svc.listeners.append(lambda e: fused.append(e.accepted and e.sensor == "usbl"))
    for s in run.samples:
        svc.push(s)
    t, p, v, cov, truth, at_fix = [], [], [], [], [], []
    for now in np.arange(0.02, run.t[-1] - 0.1, 0.02):
        before = sum(fused)
        svc.advance(now)
        e = svc.estimate()
        t.append(e.t)
        p.append(e.position)
        v.append(e.c_b_n @ e.velocity_b)
        cov.append(e.covariance[:3, :3])
        truth.append(run.position[run.index(e.t)])
        at_fix.append(sum(fused) > before)
    t, p, v = np.array(t), np.array(p), np.array(v)
    motion = 0.5 * (v[1:] + v[:-1]) * np.diff(t)[:, None]
    step = np.linalg.norm((np.diff(p, axis=0) - motion)[:, :2], axis=1)
    err = np.array(truth) - p
    nees = np.einsum("ki,kij,kj->k", err, np.linalg.inv(np.array(cov)), err)
    fix = np.array(at_fix[1:])
    return step[fix], step[~fix], np.linalg.norm(err[:, :2], axis=1), nees


def test_blended_fixes_no_longer_jump_the_estimate_and_cost_neither_accuracy_nor_consistency():
    """A minute of hovering on DVL and 1 Hz fixes.  Taken at once, each fix steps the estimate
    by its correction (about 6 mm here).  Blended over the default τ = 0.5 s, a 20 ms step
    releases 1 − e^(−0.04) ≈ 4 % of the offset held, which is about one correction (the last
    fix's; the one before has decayed by e^(−2)): the step at a fix falls about 25-fold
    (measured 20–25 over seeds 1–4); 10-fold is asked.  The offset is millimetres against
    errors of centimetres, and uncorrelated with them, so the error may not grow by more than
    a tenth, and the covariance carries the offset, so the NEES may not either."""
    run = generate(1, NavScenario(duration=60.0, camera_range=0.0))
    at_once, between_once, err_once, nees_once = fly(run, 0.0)
    blended, between, err, nees = fly(run, UsblConfig().blend_time_constant)
    assert len(blended) == len(at_once) >= 50
    assert np.median(blended) * 10.0 <= np.median(at_once), (np.median(blended), at_once)
    assert np.percentile(blended, 95) <= np.percentile(between_once, 95)  # as between fixes
    assert np.mean(err) <= 1.1 * np.mean(err_once)
    assert np.mean(nees) <= 1.1 * np.mean(nees_once)
