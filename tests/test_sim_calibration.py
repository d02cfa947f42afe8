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
    dvl = np.array([r.dvl_misalignment for r in rs])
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
        assert b.dvl_misalignment == pytest.approx(np.zeros(3))
