"""What the vehicle and the USBL base are told of the world: the calibration draws of a
scenario (sim/scenario.py ``realise``) have the documented σ, and adding them left every
earlier draw of a seed as it was."""

import dataclasses

import numpy as np
import pytest
from icedock.sim.scenario import Calibration, MountCalibration, load_scenario, realise
from icedock.streams import stream
from scipy.spatial.transform import Rotation

N = 400  # seeds; the std of a std estimate from N samples is 1/sqrt(2N) = 3.5 %


def draws(scenario, n=N):
    return [realise(scenario, stream(seed, "world")) for seed in range(n)]


def test_the_mounting_and_survey_errors_have_the_scenarios_sigma():
    scenario = load_scenario("basin")
    cal = scenario.calibration
    rs = draws(scenario)
    p_true, c_true = scenario.usbl_pose()
    dp = np.array([r.surveyed_usbl[0] - p_true for r in rs])
    dth = np.array([Rotation.from_matrix(r.surveyed_usbl[1] @ c_true.T).as_rotvec() for r in rs])
    cam_p = np.array([r.camera_mount_error[0] for r in rs])
    cam_th = np.array([r.camera_mount_error[1] for r in rs])
    dvl = np.array([r.dvl_mount_error[1] for r in rs])
    tol = 4.0 / np.sqrt(2 * N)  # 4σ of the std estimate, relative
    for errors, sigma in (
        (dp, cal.usbl.sigma_position_m),
        (dth, np.deg2rad(cal.usbl.sigma_angle_deg)),
        (cam_p, cal.camera.sigma_position_m),
        (cam_th, np.deg2rad(cal.camera.sigma_angle_deg)),
        (dvl, np.deg2rad(cal.dvl.sigma_angle_deg)),
    ):
        assert sigma > 0.0  # the basin tells nothing exactly
        np.testing.assert_allclose(errors.std(axis=0), sigma, rtol=tol)
        np.testing.assert_allclose(errors.mean(axis=0), 0.0, atol=4 * sigma / np.sqrt(N))


def test_the_calibration_draws_come_after_every_earlier_draw():
    scenario = load_scenario("basin")
    exact = dataclasses.replace(
        scenario,
        calibration=Calibration(
            scenario.calibration.sigma_position_m,
            scenario.calibration.sigma_angle_deg,
            MountCalibration(),
            MountCalibration(),
            MountCalibration(),
        ),
    )
    for a, b in zip(draws(scenario, 20), draws(exact, 20)):
        np.testing.assert_array_equal(a.start_position, b.start_position)
        np.testing.assert_array_equal(a.current_ned, b.current_ned)
        np.testing.assert_array_equal(a.calibrated_dock[0], b.calibrated_dock[0])
        for ta, tb in zip(a.calibrated_tags, b.calibrated_tags):
            np.testing.assert_array_equal(ta.position, tb.position)
        assert not np.array_equal(a.surveyed_usbl[0], b.surveyed_usbl[0])
        np.testing.assert_array_equal(b.surveyed_usbl[0], scenario.usbl_pose()[0])
        assert b.dvl_mount_error[1] == pytest.approx(np.zeros(3))


def test_a_tag_may_have_its_own_orientation_and_calibration_sigma():
    """Issue 3: 'each tag's calibrated pose and its calibration uncertainty' (an audit found
    tags fixed facing out of the dock, one σ for all)."""
    from icedock.config import load_text
    from icedock.sim.scenario import Scenario, scenario_path

    text = (
        scenario_path("basin")
        .read_text()
        .replace(
            "{id: 1, size: 0.70, position: [1.783, 1.3000, 0.0000]}",
            "{id: 1, size: 0.70, position: [1.783, 1.3000, 0.0000], rpy_deg: [0, 0, 10],"
            " sigma_position_m: 0.005, sigma_angle_deg: 0.25}",
        )
    )
    scenario = load_text(Scenario, text)
    true = {t.tag_id: t for t in scenario.true_tags()}
    # tag 1 turned 10° about the dock's z from the others' facing
    turned = Rotation.from_matrix(true[0].c_m_n.T @ true[1].c_m_n).magnitude()
    assert np.rad2deg(turned) == pytest.approx(10.0, abs=1e-9)
    errors = {i: [] for i in (1, 2)}
    for seed in range(N):
        told = {t.tag_id: t for t in realise(scenario, stream(seed, "calibration")).calibrated_tags}
        assert told[1].sigma_position == 0.005 and told[2].sigma_position == 0.02
        for i in errors:
            errors[i].append(told[i].position - true[i].position)
    # each drawn with its own σ: the sample σ within its 99 % chi interval for N × 3 draws
    for i, sigma in ((1, 0.005), (2, 0.02)):
        assert np.std(errors[i]) == pytest.approx(sigma, rel=3.0 / np.sqrt(2 * 3 * N))


def test_a_dvl_lever_arm_error_moves_the_head_and_not_what_the_vehicle_is_told(tmp_path):
    """An audit: calibration.dvl.sigma_position_m was drawn and thrown away, so the DVL sat
    exactly where the vehicle was told."""
    from icedock.app.runtime import Run, RunOptions
    from icedock.contracts import DVL_POSITION_B
    from icedock.sim.scenario import scenario_path

    text = scenario_path("basin").read_text()
    old = "dvl: {sigma_position_m: 0.0,"
    assert old in text
    path = tmp_path / "lever.yaml"
    path.write_text(text.replace(old, "dvl: {sigma_position_m: 0.05,"))
    mission = tmp_path / "m.yaml"
    mission.write_text("main: M\ntrees:\n  M: {Sleep: {msec: 100}}\n")
    run = Run(RunOptions(mission=mission, scenario=str(path), seed=3))
    lever, _ = run.world.realisation.dvl_mount_error
    assert 0.0 < np.linalg.norm(lever) < 5 * 0.05 * np.sqrt(3)
    head = run.world.sensors.get("dvl").position_b
    np.testing.assert_allclose(head, np.add(DVL_POSITION_B, lever))
    np.testing.assert_array_equal(run.vehicle.loc.cfg.dvl.position_b, DVL_POSITION_B)  # told
    assert run.world.calibration_record()["truth_errors"]["dvl_lever_arm_m"] == lever.tolist()
