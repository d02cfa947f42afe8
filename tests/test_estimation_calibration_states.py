"""The DVL's and the camera's alignment errors as filter states (estimation/ins.py: dθ, ds, cθ).

A mounting error is the same on every measurement, so no amount of averaging removes it; as a
state with its calibration σ as prior, it is learned wherever another aid pins what the
sensor measures.  Here the vehicle's position and velocity are pinned by direct measurements
(1 mm, 1 mm/s) and its attitude by its prior (0.01°), and the filter must find each true
error within 3σ, with a σ well under its prior (the USBL survey's states:
tests/test_estimation_usbl_survey.py).
"""

from __future__ import annotations

import numpy as np
from icedock.contracts import CameraModel, TagObservation, euler_to_matrix
from icedock.estimation import so3
from icedock.estimation.config import LocalizationConfig
from icedock.estimation.filter import NavFilter
from icedock.estimation.ins import (
    ATT,
    CA,
    DA,
    DS,
    E_CA,
    E_DA,
    E_DS,
    NAV_DIM,
    POS,
    VEL,
    NavState,
    ProcessNoise,
)
from icedock.estimation.markers import TagMeasurement, tag_corners
from icedock.estimation.ukf import ManifoldUKF
from icedock.estimation.updates import dvl_model
from synthetic_nav import tag_ring

SIGMA_ALIGN, SIGMA_SCALE = np.deg2rad(0.2), 1e-3  # the priors: docs/localization_eval.md
PIN_P, PIN_V, PIN_ATT = 1e-3, 1e-3, np.deg2rad(0.01)


def _filter(c_b_n: np.ndarray, position: np.ndarray) -> NavFilter:
    cfg = LocalizationConfig()
    p0 = np.eye(NAV_DIM) * 1e-8
    p0[POS, POS] = PIN_P**2 * np.eye(3)
    p0[ATT, ATT] = PIN_ATT**2 * np.eye(3)
    p0[VEL, VEL] = PIN_V**2 * np.eye(3)
    p0[DA, DA] = SIGMA_ALIGN**2 * np.eye(3)
    p0[DS, DS] = SIGMA_SCALE**2
    p0[CA, CA] = SIGMA_ALIGN**2 * np.eye(3)
    x = NavState.single(c_b_n, position)
    return NavFilter(ManifoldUKF(), ProcessNoise(cfg.imu, cfg.pressure), 0.0, x, p0)


def _move(f: NavFilter, dp: np.ndarray, dv: np.ndarray, turn_b: np.ndarray | None = None):
    """Move the estimate as the vehicle moves (by dp, dv in n and turn_b in b), keeping its
    error: setting it to the truth would cancel errors the covariance still says it has."""
    e = f.x.e.copy()
    e[0, :3] += dp
    e[0, 3:6] += dv
    f.x = f.x.replace(c=f.x.c @ (np.eye(3) if turn_b is None else turn_b), e=e)


def _pin(f: NavFilter, rng: np.random.Generator, position: np.ndarray, velocity_n: np.ndarray):
    """The other aids: the true position and velocity (n), each a direct measurement."""
    jac = np.zeros((6, NAV_DIM))
    jac[:3, POS] = np.eye(3)
    jac[3:, VEL] = np.eye(3)
    z = np.concatenate(
        [position + rng.normal(0.0, PIN_P, 3), velocity_n + rng.normal(0.0, PIN_V, 3)]
    )
    r = np.diag([PIN_P**2] * 3 + [PIN_V**2] * 3)
    f.correct(*f.linear_innovation(lambda x: np.hstack([x.p, x.v]), jac, z, r))


def test_dvl_pings_in_three_directions_estimate_its_alignment_and_scale():
    """1 m/s forward, sideways and down in turn: each direction shows the misalignment about the
    other two axes and the scale along itself.  0.1°, −0.15° and 0.25° off, 0.2 % long."""
    rng = np.random.default_rng(5)
    true_da, true_ds, sigma_dvl = np.deg2rad([0.1, -0.15, 0.25]), 2e-3, 0.002
    f = _filter(np.eye(3), np.zeros(3))
    head = (1.0 + true_ds) * so3.exp(-true_da[None])[0]
    v_before = np.zeros(3)
    for v_b in np.eye(3):
        _move(f, np.zeros(3), v_b - v_before)
        v_before = v_b
        for _ in range(50):
            z = head @ v_b + rng.normal(0.0, sigma_dvl, 3)
            innov, a = f.innovation(
                dvl_model(np.zeros(3), np.zeros(3)), z, sigma_dvl**2 * np.eye(3)
            )
            f.correct(innov, a)
            _pin(f, rng, np.zeros(3), v_b)
    sigma_da = np.sqrt(np.diag(f.p[DA, DA]))
    assert np.all(np.abs(f.x.e[0, E_DA] - true_da) < 3.0 * sigma_da)
    assert np.all(sigma_da < 0.2 * SIGMA_ALIGN)
    sigma_ds = np.sqrt(f.p[DS, DS])
    assert abs(f.x.e[0, E_DS] - true_ds) < 3.0 * sigma_ds and sigma_ds < 0.5 * SIGMA_SCALE


def test_tag_frames_estimate_the_cameras_alignment():
    """The ring of tags 4 m ahead, seen from three places: a camera turned 0.15°, −0.2°, 0.1°
    from its told mounting sees every corner turned, which the pinned pose cannot explain."""
    rng = np.random.default_rng(6)
    camera, true_ca, sigma_px = CameraModel(), np.deg2rad([0.15, -0.2, 0.1]), 0.3
    tags = tag_ring()
    turn = so3.exp(-true_ca[None])[0]
    f = _filter(np.eye(3), np.array([-4.0, 0.0, 0.0]))
    slots = [f.augment(t) for t in tags]
    f.p[f.marker_indices(slots), f.marker_indices(slots)] = 1e-8  # the tags told exactly
    position, c_b_n = np.array([-4.0, 0.0, 0.0]), np.eye(3)
    for place, yaw in [
        ([-4.0, 0.0, 0.0], 0.0),
        ([-4.0, -1.0, 0.3], 8.0),
        ([-3.5, 1.0, -0.3], -8.0),
    ]:
        turn_b = c_b_n.T @ euler_to_matrix(0.0, 0.0, np.deg2rad(yaw))
        _move(f, np.asarray(place) - position, np.zeros(3), turn_b)
        position, c_b_n = np.asarray(place), c_b_n @ turn_b
        for _ in range(20):
            seen = []
            for t in tags:
                corners_n = t.position + tag_corners(t.size) @ t.c_m_n.T
                p_b = (corners_n - np.asarray(position)) @ c_b_n
                p_c = (p_b - np.asarray(camera.position_b)) @ camera.c_b_c.T @ turn.T
                px = camera.project(p_c) + rng.normal(0.0, sigma_px, (4, 2))
                seen.append(TagObservation(t.tag_id, px, camera.bearings(px)))
            meas = TagMeasurement(seen, tags, camera, [sigma_px] * len(tags))
            f.correct(*f.innovation(meas.h, meas.z, meas.r, slots))
            _pin(f, rng, np.asarray(position), np.zeros(3))
    sigma_ca = np.sqrt(np.diag(f.p[CA, CA]))
    assert np.all(np.abs(f.x.e[0, E_CA] - true_ca) < 3.0 * sigma_ca)
    assert np.all(sigma_ca < 0.2 * SIGMA_ALIGN)
