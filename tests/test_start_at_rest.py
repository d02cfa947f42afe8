"""A start in the dock: the vehicle rests pressed on the end stop while the INS aligns, and
leaves the dock without the transient a start levelled only to the dock's fit had."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np
import pytest
from cli_runner import icedock
from icedock.app import campaign
from icedock.app.runtime import Run, RunOptions
from icedock.contracts import euler_to_matrix
from icedock.estimation import so3
from icedock.estimation.config import LocalizationConfig
from icedock.estimation.service import LocalizationService
from scipy.stats import chi2
from synthetic_nav import Axis, NavScenario, Trajectory, generate

os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).parents[1]
P0 = np.diag([0.05**2] * 3 + [np.deg2rad(1.0) ** 2] * 3 + [0.01**2] * 3)
Z3 = chi2.ppf(0.9973, 1) ** 0.5  # 3σ


def _tilted_rest():
    roll, pitch, yaw = np.deg2rad([1.5, -1.6, 30.0])  # as the vehicle settles in the basin's dock
    trajectory = Trajectory(Axis(4.5), Axis(0.0), Axis(3.0), Axis(roll), Axis(pitch), Axis(yaw))
    return generate(5, NavScenario(duration=5.0, trajectory=trajectory)), yaw


def _service(run, yaw: float, rest: float) -> LocalizationService:
    svc = LocalizationService(LocalizationConfig(), run.tag_priors, run.scenario.camera)
    svc.start_at_rest(rest, run.position[0], yaw, P0)
    return svc


def test_aligns_at_the_end_of_the_rest_the_same_whether_advanced_step_by_step_or_at_once():
    """The run advances the service at 50 Hz through the rest, a replay only at its first
    step: both start from the same alignment (a log replays to the bit)."""
    run, yaw = _tilted_rest()
    stepped, at_once = _service(run, yaw, 4.0), _service(run, yaw, 4.0)
    for s in run.samples:
        stepped.push(s)
        at_once.push(s)
    for t in np.arange(1, 200) * 0.02:  # to 3.98 s: still resting
        stepped.advance(t)
        assert not stepped.initialized
    stepped.advance(4.0)
    at_once.advance(4.0)
    assert stepped.initialized and at_once.initialized
    assert stepped.filter.t == at_once.filter.t
    np.testing.assert_array_equal(stepped.filter.x.c[0], at_once.filter.x.c[0])
    np.testing.assert_array_equal(stepped.filter.p, at_once.filter.p)
    # levelled from gravity to the accelerometer bias over g, 0.12° instead of the prior's 1°
    f = stepped.filter
    k = run.index(f.t)
    tilt = so3.log(run.c_b_n[k] @ f.x.c[0].T)[:2]
    sigma = np.sqrt(np.diag(f.p)[3:5])
    assert np.all(sigma < np.deg2rad(0.2))
    assert np.all(np.abs(tilt) <= Z3 * sigma)


def test_duplicate_and_stale_imu_samples_during_the_rest_are_counted_and_change_nothing():
    """An audit: a copy of an IMU sample, or one half a second old with a wrong gyro, entered
    the alignment's average uncounted (issue 5: rejected and counted, never poisoning)."""
    run, yaw = _tilted_rest()
    clean, bad = _service(run, yaw, 4.0), _service(run, yaw, 4.0)
    imu = [s for s in run.samples if type(s).__name__ == "ImuSample"]
    late = dataclasses.replace(imu[300], t_valid=imu[300].t_valid - 0.505, gyro=np.full(3, 0.1))
    for s in run.samples:
        clean.push(s)
        bad.push(s)
        if s is imu[300]:
            bad.push(s)  # again
            bad.push(late)  # arriving with it, half a second after it was valid
    for t in np.arange(1, 201) * 0.02:  # at the control rate, as a run and a replay advance
        clean.advance(t)
        bad.advance(t)
    np.testing.assert_array_equal(bad.filter.x.c[0], clean.filter.x.c[0])
    np.testing.assert_array_equal(bad.filter.p, clean.filter.p)
    assert bad.health().rejected["imu"] == {"duplicate": 1, "stale": 1}


def test_a_rest_without_imu_samples_starts_from_the_prior():
    run, yaw = _tilted_rest()
    svc = _service(run, yaw, 4.0)
    svc.advance(4.0)
    assert svc.initialized and svc.filter.t == 4.0
    np.testing.assert_allclose(svc.filter.p[:9, :9], P0)
    np.testing.assert_allclose(svc.filter.x.c[0], euler_to_matrix(0.0, 0.0, yaw))


def test_the_first_sequence_leaves_the_dock_within_the_start_uncertainty(tmp_path):
    """The `paper` campaign's series 37 (seed 1) had the worst first-sequence error, 0.64 m at
    3 s, when the INS started from the 1° prior: the velocity's 1σ grew by g·1° = 0.17 m/s
    each second without an aid, and the first delayed USBL fix was taken as a 0.23 m/s
    sideways velocity.  Rested and aligned, the vehicle backs out of the dock within the
    start's own uncertainty: 5 cm per axis, whose 3-D 99.7 % radius is 0.19 m."""
    spec = campaign.CampaignSpec(protocol="paper", config="icedock", seed=1, series=38)
    (task,) = campaign.series_tasks(spec, spec.key(), set(range(37)), record=False)
    mission = tmp_path / "series.yaml"
    mission.write_text(campaign.series_mission(task.plan, task.protocol), encoding="utf-8")
    run = Run(
        RunOptions(
            mission=mission,
            seed=task.seed,
            max_sim_time=16.0,
            localization=campaign.localization_config(task.config),
        )
    )
    errors: list[float] = []
    run.evaluation.listeners.append(
        lambda t, truth, est: errors.append(float(np.linalg.norm(truth.position - est.position)))
    )
    run.execute()
    rest = run.told.rest_s
    assert rest == pytest.approx(4.0)
    assert len(errors) == pytest.approx((16.0 - rest) * 50, abs=2)  # the rest is not evaluated
    radius = 0.05 * chi2.ppf(0.997, 3) ** 0.5
    assert max(errors) < radius, max(errors)


def test_a_run_that_ends_within_the_rest_says_so(tmp_path):
    """No estimate exists before the rest ends: the summary's error series are null, the
    printed summary says why, and the time limit holds during the rest."""
    out = tmp_path / "s.json"
    log = tmp_path / "short.mcap"
    res = icedock("run", "basin_docking", "--max-sim-time", 2, "--summary", out, "--log", log)
    assert res.returncode == 1, res.stderr  # a timeout
    assert "no estimate yet" in res.stdout
    summary = json.loads(out.read_text())
    assert summary["outcome"] == "timeout" and summary["sim_time_s"] == pytest.approx(2.0)
    assert summary["localization"]["position_error_m"]["mean"] is None
    # its log holds no estimate to replay: a clear refusal, and nothing written
    res = icedock("replay", log, "--out", tmp_path / "r")
    assert res.returncode == 2 and not (tmp_path / "r").exists()
    assert "ended before its estimate began" in res.stderr


def test_a_start_placed_without_jitter_is_told_off_by_the_prior(tmp_path):
    """An audit: a start without jitter told the vehicle its true start, exactly (σ 5 cm and 1°
    told, nothing drawn).  Told minus true over 20 seeds is N(0, σ told): its sum of squares
    inside the χ² 99.9 % interval; with the packaged jitter the told start stays the nominal."""
    text = (ROOT / "sim" / "scenarios" / "basin.yaml").read_text()
    still = text.replace("position_jitter_m: 0.3", "position_jitter_m: 0.0")
    still = still.replace("yaw_jitter_deg: 10.0", "yaw_jitter_deg: 0.0")
    scenario = tmp_path / "still.yaml"
    scenario.write_text(still)
    mission = ROOT / "missions" / "basin_waypoints.yaml"
    position, yaw = [], []
    for seed in range(20):
        run = Run(RunOptions(mission=mission, scenario=str(scenario), seed=seed))
        truth = run.world.realisation
        position.append(run.told.start_position - truth.start_position)
        true_yaw = np.arctan2(truth.start_c_b_n[1, 0], truth.start_c_b_n[0, 0])
        yaw.append(np.angle(np.exp(1j * (run.told.start_yaw - true_yaw))))
        run.world.close()
    sigma_p, sigma_yaw = np.sqrt(run.told.start_covariance[[0, 5], [0, 5]])
    for errors, sigma in ((np.ravel(position), sigma_p), (np.array(yaw), sigma_yaw)):
        lo, hi = chi2.ppf([0.0005, 0.9995], errors.size)
        assert lo <= np.sum((errors / sigma) ** 2) <= hi
    packaged = Run(RunOptions(mission=mission, seed=0))
    assert packaged.told.start_position == pytest.approx([0.0, 0.0, 1.5])
    packaged.world.close()
