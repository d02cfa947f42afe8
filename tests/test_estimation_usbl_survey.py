"""The USBL transceiver's survey error as filter states (estimation/ins.py: ut, uψ).

The base turns every measurement into a fix with its survey of the transceiver, so a survey
error is the same on every fix: an offset, and a heading error that turns each fix about the
transceiver.  The filter carries both with the survey's σ as prior; fixes from two directions
around the transceiver, with the vehicle's position pinned by another aid (the tags, here a
direct 1 cm position measurement), make both observable.
"""

from __future__ import annotations

import numpy as np
from icedock.estimation.config import LocalizationConfig
from icedock.estimation.filter import NavFilter
from icedock.estimation.ins import E_UT, E_UY, NAV_DIM, POS, UT, UY, NavState, ProcessNoise
from icedock.estimation.ukf import ManifoldUKF
from icedock.estimation.updates import usbl_jacobian, usbl_model

TRANSCEIVER = np.array([10.0, -5.0, 0.0])
OFFSET, HEADING = np.array([0.04, -0.03]), np.deg2rad(0.15)  # the survey's true error
SIGMA_P, SIGMA_H, SIGMA_FIX, SIGMA_PIN = 0.05, np.deg2rad(0.1), 0.3, 0.01


def _filter(position: np.ndarray) -> NavFilter:
    cfg = LocalizationConfig()
    p0 = np.eye(NAV_DIM) * 1e-6
    p0[POS, POS] = SIGMA_PIN**2 * np.eye(3)
    p0[UT, UT] = SIGMA_P**2 * np.eye(2)
    p0[UY, UY] = SIGMA_H**2
    x = NavState.single(np.eye(3), position)
    return NavFilter(ManifoldUKF(), ProcessNoise(cfg.imu, cfg.pressure), 0.0, x, p0)


def _fix(p: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    c, s = np.cos(HEADING), np.sin(HEADING)
    turned = np.array([[c, -s], [s, c]]) @ (p[:2] - TRANSCEIVER[:2]) + TRANSCEIVER[:2]
    fix: np.ndarray = turned + OFFSET + rng.normal(0.0, SIGMA_FIX, 2)
    return fix


def _fly(f: NavFilter, legs: list[np.ndarray], rng: np.random.Generator) -> None:
    """At each place, 40 fixes, each followed by the other aid's position (1 cm)."""
    model = usbl_model(TRANSCEIVER)
    pin = np.zeros((3, NAV_DIM))
    pin[:, POS] = np.eye(3)
    for place in legs:
        f.x = f.x.replace(e=np.concatenate([place, f.x.e[0, 3:]])[None])
        for _ in range(40):
            jac = usbl_jacobian(f.x, TRANSCEIVER, 0.0, np.eye(3), np.zeros(3))
            f.correct(*f.linear_innovation(model, jac, _fix(place, rng), SIGMA_FIX**2 * np.eye(2)))
            z = place + rng.normal(0.0, SIGMA_PIN, 3)
            f.correct(*f.linear_innovation(lambda x: x.p, pin, z, SIGMA_PIN**2 * np.eye(3)))


def test_fixes_from_two_directions_estimate_the_survey_error():
    """200 m east and 200 m north of the transceiver: the 0.15° heading error (0.52 m across the
    fix at 200 m) and the offset come out within 3σ.  σ_ψ is what 80 fixes can tell: no better
    than their information with the offset and the position known (0.3 m / (200 m √80) with the
    prior), and not much worse for having to share it with the offset and the pin."""
    rng = np.random.default_rng(3)
    f = _filter(TRANSCEIVER + [0.0, 200.0, 3.0])
    _fly(f, [TRANSCEIVER + [0.0, 200.0, 3.0], TRANSCEIVER + [200.0, 0.0, 3.0]], rng)
    sigma_h = np.sqrt(f.p[UY, UY])
    assert abs(f.x.e[0, E_UY] - HEADING) < 3.0 * sigma_h
    best = 1.0 / np.sqrt(SIGMA_H**-2 + 80 * (200.0 / SIGMA_FIX) ** 2)
    assert best * (1 - 1e-6) <= sigma_h < 1.5 * best
    sigma_t = np.sqrt(np.diag(f.p[UT, UT]))
    assert np.all(np.abs(f.x.e[0, E_UT] - OFFSET) < 3.0 * sigma_t)


def test_near_the_transceiver_the_heading_error_stays_at_its_prior():
    """At 2 m the heading error moves a fix by 5 mm: the fixes cannot tell it, and the filter
    does not pretend to (σ_ψ stays within 1 % of the survey's)."""
    rng = np.random.default_rng(4)
    f = _filter(TRANSCEIVER + [2.0, 0.0, 3.0])
    _fly(f, [TRANSCEIVER + [2.0, 0.0, 3.0]], rng)
    assert np.sqrt(f.p[UY, UY]) > 0.99 * SIGMA_H
