"""The localization service: alignment, re-anchoring, DVL outliers, bad samples, aiding sets."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from icedock.config import InputError, load_text
from icedock.contracts import DvlSample, ImuSample, PressureSample, UsblSample
from icedock.estimation import so3
from icedock.estimation.config import DvlConfig, LocalizationConfig
from icedock.estimation.service import LocalizationService
from icedock.estimation.updates import implausible_speed_increase
from scipy.stats import chi2
from synthetic_nav import (
    Axis,
    NavScenario,
    Trajectory,
    generate,
    nav_error,
    run_service,
    with_dvl_outliers,
)

P0 = np.diag([0.1**2] * 3 + [np.deg2rad(0.5) ** 2] * 2 + [np.deg2rad(2.0) ** 2] + [0.02**2] * 3)
Z3 = chi2.ppf(0.9973, 1) ** 0.5  # 3σ


def standstill(roll: float, pitch: float, yaw: float) -> Trajectory:
    return Trajectory(Axis(4.5), Axis(0.0), Axis(3.0), Axis(roll), Axis(pitch), Axis(yaw))


@pytest.mark.parametrize("heading_from_tags", [False, True])
def test_alignment_from_standstill(heading_from_tags):
    roll, pitch, yaw = np.deg2rad([3.0, -4.0, 175.0])
    run = generate(3, NavScenario(duration=4.0, trajectory=standstill(roll, pitch, yaw)))
    cfg = LocalizationConfig()
    svc = LocalizationService(cfg, run.tag_priors, run.scenario.camera)
    for s in run.samples:
        svc.push(s)
    if heading_from_tags:
        svc.align(2.0, run.position[0], 0.1)
    else:
        svc.align(2.0, run.position[0], 0.1, heading=yaw, sigma_heading=np.deg2rad(1.0))
    f = svc.filter
    err = nav_error(run, run.index(f.t), f)
    sig = np.sqrt(np.diag(f.p[:9, :9]))
    assert np.all(np.abs(err[3:5]) <= Z3 * sig[3:5]), (
        err[3:6],
        sig[3:6],
    )  # roll/pitch from gravity
    assert abs(err[5]) <= Z3 * sig[5]
    if heading_from_tags:
        assert sig[5] == pytest.approx(cfg.markers.reinit_sigma_yaw)
    bg_err = run.gyro_bias[run.index(f.t)] - f.x.e[0, 6:9]
    assert np.all(np.abs(bg_err) <= Z3 * np.sqrt(np.diag(f.p[9:12, 9:12])))
    svc.advance(4.0)  # and it navigates on
    assert np.linalg.norm(svc.estimate().position - run.position[-1]) < 0.05


def test_alignment_needs_a_heading_source():
    run = generate(
        3, NavScenario(duration=3.0, trajectory=standstill(0.0, 0.0, 0.0), camera_every=10**6)
    )
    svc = LocalizationService(LocalizationConfig(), run.tag_priors, run.scenario.camera)
    for s in run.samples:
        svc.push(s)
    with pytest.raises(RuntimeError, match="heading"):
        svc.align(2.0, run.position[0], 0.1)


def test_reanchors_after_a_3m_jump():
    """A 3 m, 20° jump of the estimate (as after a bad fix) is undone from the tags in view."""
    run = generate(7, NavScenario(duration=12.0))
    jumped = []

    def jump(svc, t):
        if t == pytest.approx(5.0):
            f = svc.filter
            e = f.x.e.copy()
            e[0, :3] += np.array([2.0, -2.0, 1.0])  # 3 m
            f.x = f.x.replace(e=e, c=so3.exp(np.array([0.0, 0.0, np.deg2rad(20.0)])) @ f.x.c)
            jumped.append(t)

    result = run_service(
        run, LocalizationConfig(aiding="markers"), P0, seed=7, hook=jump, epoch=0.1
    )
    h = result.service.health()
    assert jumped and h.reinitializations == 1
    after = result.t >= 7.0  # within 2 s
    # The tags fix lateral position against yaw only weakly (a coplanar ring at 4.5 m, 2 cm /
    # 1° calibration): the re-anchored pose is decimetres off, not centimetres.
    assert np.all(np.linalg.norm(result.error[after, :3], axis=1) < 0.5)
    assert np.all(np.abs(result.error[after, 5]) < np.deg2rad(5.0))
    assert "camera" not in h.rejected  # the frames are fused again


def test_dvl_outliers_make_no_position_jump():
    """1–3 m/s outliers at 0.2 Hz, dead reckoning: the estimate stays within 2 cm of the clean
    run."""
    run = generate(11, NavScenario(duration=60.0))
    samples, n_out = with_dvl_outliers(
        run, lambda s: round(s.t_valid / 0.2) % 25 == 0 and s.t_valid < 59.0, seed=0
    )  # 1 in 25 at 5 Hz
    cfg = LocalizationConfig(aiding="dead_reckoning")
    clean = run_service(run, cfg, P0, seed=1, epoch=0.2)
    dirty = run_service(run, cfg, P0, seed=1, epoch=0.2, samples=samples)
    jump = np.max(np.linalg.norm(dirty.error[:, :3] - clean.error[:, :3], axis=1))
    assert jump < 0.02
    assert sum(dirty.service.health().rejected["dvl"].values()) == n_out


def test_dvl_gate_rejects_increases_not_stops():
    cfg, a_max = DvlConfig(), np.array([0.5, 0.5, 0.5])
    s = np.eye(3) * 0.01**2
    moving = np.array([0.5, 0.0, 0.0])
    assert implausible_speed_increase(np.array([2.0, 0.0, 0.0]), moving, s, 0.2, cfg, a_max)
    assert not implausible_speed_increase(np.zeros(3), moving, s, 0.2, cfg, a_max)  # hit the cone
    # A sudden stop the filter did not expect (0.5 m/s believed, 0.05 m/s σ) fails χ², but a
    # vehicle held on the cone goes on reading it: one physical stream, fused by consensus
    # within ``consensus_count`` samples, so a stuck vehicle is not hidden behind the gate.
    run = generate(2, NavScenario(duration=3.0))
    svc = LocalizationService(
        LocalizationConfig(aiding="dead_reckoning"), run.tag_priors, run.scenario.camera
    )
    k = run.index(1.0)
    svc.initialize(
        0.0,
        run.position[0],
        run.c_b_n[0],
        P0 * 1e-2,
        run.velocity[0] + run.c_b_n[0] @ np.array([0.5, 0.0, 0.0]),
    )
    for t in np.arange(0.1, 1.0, 0.2):
        svc.push(DvlSample(t, t, np.zeros(3), True, 3.0, 0.01))
    for s in run.of_type(ImuSample)[:k]:
        svc.push(s)
    svc.advance(1.0)
    h = svc.health()
    assert h.accepted.get("dvl") >= 1
    assert h.rejected["dvl"]["chi2"] <= svc.cfg.dvl.consensus_count - 1
    assert np.linalg.norm(svc.filter.x.v[0]) < 0.05  # taken as the stop it is


def test_bad_samples_are_rejected_counted_and_harmless():
    run = generate(5, NavScenario(duration=20.0))
    imu = run.of_type(ImuSample)
    dvl = run.of_type(DvlSample)
    bad = [
        replace(imu[500], gyro=np.array([np.nan, 0.0, 0.0])),
        replace(
            imu[600],
            accel=np.array([np.inf, 0.0, 0.0]),
            t_valid=imu[600].t_valid + 0.001,
            t_arrival=imu[600].t_arrival + 0.001,  # not valid after it arrived: not `future`
        ),
        imu[700],  # duplicate
        replace(dvl[10], velocity=np.array([np.nan, 0.0, 0.0]), t_valid=dvl[10].t_valid + 0.001),
        replace(dvl[20], t_valid=dvl[20].t_valid - 1.0),  # arrives 1 s late: stale
        dvl[30],  # duplicate
        PressureSample(7.001, 7.001, np.inf),
        UsblSample(2.0, 9.0, np.array([np.nan, 0.0]), np.eye(2)),
        UsblSample(0.5, 12.0, np.array([4.5, 0.0]), np.eye(2)),  # older than the buffer
    ]
    samples = sorted(run.samples + bad, key=lambda s: s.t_arrival)
    cfg = LocalizationConfig()
    clean = run_service(run, cfg, P0, seed=2)
    dirty = run_service(run, cfg, P0, seed=2, samples=samples)
    rej = dirty.service.health().rejected
    assert rej["imu"] == {"invalid": 2, "duplicate": 1}
    assert rej["dvl"] == {"invalid": 1, "stale": 1, "duplicate": 1}
    assert rej["pressure"] == {"invalid": 1}
    assert rej["usbl"] == {"invalid": 1, "too_old": 1}
    p = dirty.service.filter.p
    assert np.all(np.isfinite(p)) and np.all(np.linalg.eigvalsh(p) > 0.0)
    assert np.allclose(dirty.error, clean.error, atol=5e-3)  # one stale DVL sample lost, no more


@pytest.mark.parametrize(
    "aiding, fused",
    [
        ("dead_reckoning", {"imu", "dvl", "pressure"}),
        ("markers", {"imu", "dvl", "pressure", "camera"}),
        ("usbl", {"imu", "dvl", "pressure", "usbl"}),
        ("full", {"imu", "dvl", "pressure", "camera", "usbl"}),
    ],
)
def test_aiding_set_is_configuration(aiding, fused):
    cfg = load_text(LocalizationConfig, f"aiding: {aiding}\nusbl:\n  max_delay: 4.0\n")
    run = generate(4, NavScenario(duration=6.0))
    h = run_service(run, cfg, P0).service.health()
    assert set(h.accepted) == fused
    assert set(h.rejected) == {"camera", "usbl"} - fused and all(
        r == {"disabled": r["disabled"]} for r in h.rejected.values()
    )


def test_config_errors_name_the_line():
    with pytest.raises(InputError, match=r"<string>:2:.*'makers'.*did you mean 'markers'"):
        load_text(LocalizationConfig, "aiding: full\nmakers:\n  mode: schmidt\n")
    with pytest.raises(InputError, match="aiding"):
        load_text(LocalizationConfig, "aiding: gps\n")
    # a detector table whose sizes do not increase: the line and the field
    bad = "markers:\n  detector:\n    corner_sigma: {sizes_px: [30, 20], values: [0.1, 0.2]}\n"
    with pytest.raises(InputError, match=r"<string>:3:.*corner_sigma.*sizes_px must increase"):
        load_text(LocalizationConfig, bad)


def test_detector_table_set_in_yaml_is_what_the_estimator_uses():
    cfg = load_text(
        LocalizationConfig,
        "markers:\n  detector:\n    corner_bias: {sizes_px: [20, 40], values: [0.3, 0.1]}\n",
    )
    curve = cfg.markers.detector.corner_bias
    assert curve(10.0) == 0.3 and curve(30.0) == pytest.approx(0.2) and curve(400.0) == 0.1


def test_estimate_predicts_through_the_fusion_lag():
    run = generate(6, NavScenario(duration=5.0))
    svc = run_service(run, LocalizationConfig(), P0, seed=3).service
    svc.advance(run.t[-1])
    est = svc.estimate()
    assert est.t == pytest.approx(run.t[-1]) and svc.filter.t < est.t
    k = run.index(est.t)
    assert np.all(
        np.abs(est.position - run.position[k]) <= Z3 * np.sqrt(np.diag(est.covariance)[:3])
    )
    assert np.allclose(est.velocity_b, run.c_b_n[k].T @ run.velocity[k], atol=0.01)
    heading_error = so3.log(run.c_b_n[k] @ est.c_b_n.T)[2]  # δθ in n, as the covariance's
    assert est.covariance.shape == (9, 9) and abs(heading_error) <= Z3 * np.sqrt(
        est.covariance[5, 5]
    )
    h = svc.health()
    assert h.tags_in_view and np.isfinite(h.usbl_age) and h.nis["dvl"].count > 0


def test_estimation_imports_neither_mujoco_nor_the_simulator():
    import subprocess
    import sys

    code = (
        "import sys, icedock.estimation.service; "
        "print(any(m == 'mujoco' or m.startswith('icedock.sim') for m in sys.modules))"
    )
    assert (
        subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout.strip()
        == "False"
    )
