"""The fault spec: parsing with file:line:column errors, and one test per fault type showing its
effect on the raw samples (or, for calibration faults, on what the vehicle is told).

Sensor faults draw from their own streams, so a faulted run and a clean run with the same seed
share every sensor's noise: their difference *is* the fault's effect, exactly.
"""

from importlib import resources

import numpy as np
import pytest
from icedock.config import InputError
from icedock.contracts import (
    CameraSample,
    DvlSample,
    ImuSample,
    PressureSample,
    TagPrior,
    UsblSample,
)
from icedock.sim import camera_rig
from icedock.sim import faults as fl
from icedock.sim.imu import DEG_PER_H
from icedock.sim.sensor_suite import SensorSuite
from icedock.sim.usbl import UsblBase
from sensor_world import box, tank

BASE = (10.0, 0.0, 2.0)
TAGS = [
    TagPrior(tag_id=i, size=0.3, position=np.array([6.0, east, 2.0]), c_m_n=camera_rig.C_M_N_WALL)
    for i, east in ((3, -0.4), (4, 0.4))
]


def run(faults=(), seconds=3.0, seed=7, command=None, sim=None):
    """Samples by type of one run in the tank (geometric camera, USBL at BASE), plus the sim."""
    sim = sim or tank()
    schedule = fl.FaultSchedule(faults, seed)
    suite = SensorSuite(
        sim,
        camera_mode="geometric",
        tags=TAGS,
        usbl_base=UsblBase.at(BASE),
        seed=seed,
        faults=schedule,
    )
    world = fl.WorldFaults(sim, schedule)
    out = {}
    while sim.time < seconds:
        if command is not None:
            sim.command(world.apply_thruster_faults(np.asarray(command, float), sim.time))
        sim.step()
        world.update(sim)
        for s in suite.poll(sim):
            out.setdefault(type(s), []).append(s)
    out["suite"], out["sim"] = suite, sim
    return out


def pairs(faulted, clean, kind):
    assert len(faulted[kind]) == len(clean[kind])
    return list(zip(faulted[kind], clean[kind]))


# --------------------------------------------------------------------------- parsing
def errors(text):
    with pytest.raises(InputError) as exc:
        fl.load_faults_text(text, "faults.yaml")
    return [str(d) for d in exc.value.diagnostics]


def test_example_file_has_every_type_and_loads():
    path = resources.files("icedock.sim") / "fault_specs" / "faults_example.yaml"
    loaded = fl.load_faults(path)
    assert {f.type for f in loaded} == set(fl.FAULT_TYPES)


def test_unknown_type_names_file_line_column_and_suggests():
    assert errors("- {type: dvl_dropout}\n- {type: dvl_outlyer, rate_hz: 1}\n") == [
        "faults.yaml:2:4: faults[1]: unknown fault type 'dvl_outlyer' (did you mean 'dvl_outlier'?)"
    ]


def test_a_fault_written_without_its_list_says_what_was_expected():
    assert errors("type: dvl_outlier\nrate_hz: 1\n") == [
        "faults.yaml:1:1: faults: expected a list of faults (- type: ...), got a mapping"
    ]


def test_an_empty_list_of_tag_ids_is_refused():
    (found,) = errors("- {type: marker_occlusion, ids: []}\n")
    assert found.startswith("faults.yaml:1:") and "names no tag" in found


def test_unknown_field_wrong_type_and_range_are_all_reported():
    text = (
        "- type: dvl_outlier\n  rate_hz: fast\n  magnitude: 0.5\n"
        "- {type: usbl_outlier, probability: 1.5, magnitude_m: 2}\n"
    )
    found = errors(text)  # positions are the keys'
    assert "faults.yaml:2:3: faults[0](dvl_outlier).rate_hz: expected a number, got 'fast'" in found
    assert (
        "faults.yaml:3:3: faults[0](dvl_outlier): unknown field 'magnitude' "
        "(did you mean 'magnitude_mps'?)" in found
    )
    assert (
        "faults.yaml:4:24: faults[1](usbl_outlier).probability: value 1.5 out of range [0.0, 1.0]"
        in found
    )


def test_ids_window_and_calibration_checks():
    assert errors("- {type: marker_occlusion, ids: some}") == [
        "faults.yaml:1:28: faults[0].ids: "
        "expected 'all' or a list of tag ids (integers ≥ 0), got 'some'"
    ]
    assert (
        "end_s (2.0) must be after start_s (5.0)"
        in errors("- {type: dvl_dropout, start_s: 5, end_s: 2}")[0]
    )
    assert (
        "holds for the whole run"
        in errors("- {type: dock_calibration_error, yaw_deg: 1, start_s: 4}")[0]
    )
    assert errors("- {type: thruster_failure, thruster: surge_port, mode: broken}")[0].startswith(
        "faults.yaml:1:50:"
    )
    assert fl.load_faults_text("faults:\n  - {type: marker_occlusion, ids: [4, 2]}")[0].ids == (
        2,
        4,
    )
    # a key beside 'faults:' (an audit: 'fault:' and its occlusion were silently dropped)
    assert errors("faults:\n  - {type: dvl_dropout}\nfault:\n  - {type: marker_occlusion}") == [
        "faults.yaml:3:1: unknown top-level key 'fault': a fault file holds 'faults:'"
    ]


@pytest.mark.parametrize(
    "text, message",
    [
        ("{type: thruster_failure, thruster: surge_port, mode: dead, value: 0.7}", "no value"),
        ("{type: thruster_failure, thruster: surge_port, mode: stuck_at}", "stuck_at needs"),
        ("{type: marker_occlusion, ids: [1, 1]}", "tag ids listed twice"),
    ],
)
def test_a_fault_that_says_two_things_is_refused(text, message):
    """An audit: a dead thruster's value, a stuck one's missing value (it stuck at 0) and a tag
    occluded twice were taken without a word."""
    [problem] = errors(f"- {text}")
    assert problem.startswith("faults.yaml:1:") and message in problem, problem


def test_two_failures_of_one_thruster_at_once_are_refused():
    """An audit: a stuck_at 0.2 and a stuck_at -0.5 of one thruster at once were both taken, and
    the later in the file won; one after the other (end_s is exclusive) is two failures."""
    fail = "{type: thruster_failure, thruster: surge_port, mode: dead"
    text = f"- {fail}, start_s: 10}}\n- {fail}, start_s: 20, end_s: 30}}\n- {fail}, end_s: 10}}\n"
    assert errors(text) == [
        "faults.yaml:2:28: faults[1].thruster: 'surge_port' already fails then, in faults[0]:"
        " one failure of a thruster at a time"
    ]
    assert (
        len(
            fl.load_faults_text(
                text.replace(
                    "surge_port, mode: dead, start_s: 20", "sway_fore, mode: dead, start_s: 20"
                )
            )
        )
        == 3
    )


def test_schedule_windows():
    f = fl.DvlDropout(start_s=1.0, end_s=2.0)
    schedule = fl.FaultSchedule([f, fl.UsblDropout(start_s=3.0)])
    assert [bool(schedule.active(fl.DvlDropout, t)) for t in (0.99, 1.0, 1.99, 2.0)] == [
        False,
        True,
        True,
        False,
    ]
    assert schedule.transitions((fl.DvlDropout, fl.UsblDropout)) == [1.0, 2.0, 3.0]


# --------------------------------------------------------------------------- sensor-side faults
@pytest.fixture(scope="module")
def clean():
    return run(seconds=6.0)


def test_dvl_outlier_jumps_only_at_its_pings(clean):
    faulted = run([fl.DvlOutlier(rate_hz=1.0, magnitude_mps=0.5, start_s=1.0)], seconds=6.0)
    jumps = [
        (f.t_valid, np.linalg.norm(f.velocity - c.velocity))
        for f, c in pairs(faulted, clean, DvlSample)
    ]
    hits = [(t, j) for t, j in jumps if j > 1e-12]
    assert len(hits) == faulted["suite"].counters()["dvl"]["outliers"] >= 2
    assert all(t >= 1.0 and j == pytest.approx(0.5) for t, j in hits)


def test_a_fault_of_another_type_before_an_outlier_leaves_its_draws_as_they_were():
    """An audit: streams were named by the place in the whole list, so a USBL dropout put
    first (never even active) changed 33 of 99 DVL pings of the outlier after it."""
    outlier = fl.DvlOutlier(rate_hz=1.0, magnitude_mps=0.5, start_s=1.0)
    dropout = fl.UsblDropout(start_s=100.0, end_s=101.0)
    alone, after = run([outlier], seconds=4.0), run([dropout, outlier], seconds=4.0)
    assert alone["suite"].counters()["dvl"]["outliers"] >= 2
    for a, b in pairs(after, alone, DvlSample):
        np.testing.assert_array_equal(a.velocity, b.velocity)
    second = run([outlier, fl.DvlOutlier(rate_hz=1.0, magnitude_mps=0.5, start_s=1.0)], 4.0)
    assert (
        second["suite"].counters()["dvl"]["outliers"] > alone["suite"].counters()["dvl"]["outliers"]
    )  # a second of one type has a stream of its own


def test_dvl_dropout_loses_lock_in_its_window_only(clean):
    faulted = run([fl.DvlDropout(start_s=1.0, end_s=2.0)], seconds=6.0)
    for f, c in pairs(faulted, clean, DvlSample):
        assert f.bottom_lock == (not 1.0 <= f.t_valid < 2.0)
        if f.bottom_lock:
            np.testing.assert_array_equal(f.velocity, c.velocity)


def test_pressure_drift_is_an_atmospheric_offset_that_stays(clean):
    rate = 1000.0  # hPa/h, the largest allowed: 27.8 Pa/s, to see it in seconds
    faulted = run([fl.PressureDrift(rate_hpa_per_h=rate, start_s=1.0, end_s=2.0)], seconds=6.0)
    for f, c in pairs(faulted, clean, PressureSample):
        expected = 100.0 * rate / 3600.0 * min(max(f.t_valid - 1.0, 0.0), 1.0)
        assert f.pressure - c.pressure == pytest.approx(expected, abs=1e-6)


def test_usbl_outlier_displaces_fixes_by_its_magnitude(clean):
    faulted = run([fl.UsblOutlier(probability=1.0, magnitude_m=2.0)], seconds=6.0)
    for f, c in pairs(faulted, clean, UsblSample):
        assert np.linalg.norm(f.position - c.position) == pytest.approx(2.0)
    # counted when fixed: the last fix may still be on its way
    assert faulted["suite"].counters()["usbl"]["outliers"] >= len(faulted[UsblSample]) >= 4


def test_usbl_dropout_withholds_fixes_valid_in_its_window(clean):
    faulted = run([fl.UsblDropout(start_s=1.5, end_s=3.5)], seconds=6.0)
    kept = {round(s.t_valid, 9) for s in faulted[UsblSample]}
    expected = [s for s in clean[UsblSample] if not 1.5 <= s.t_valid < 3.5]
    assert kept == {round(s.t_valid, 9) for s in expected} and len(kept) < len(clean[UsblSample])
    for f, c in zip(faulted[UsblSample], expected):
        np.testing.assert_array_equal(f.position, c.position)


def test_sound_speed_error_scales_the_range(clean):
    faulted = run([fl.SoundSpeedError(mps=30.0)], seconds=6.0)
    for f, c in pairs(faulted, clean, UsblSample):
        d_f, d_c = np.linalg.norm(f.position - BASE[:2]), np.linalg.norm(c.position - BASE[:2])
        # Δr = Δc · (two-way time)/2 = (Δc / c) r_true; d_c carries the 0.3 % range noise
        assert d_f - d_c == pytest.approx(30.0 / 1482.0 * d_c, rel=0.015)  # ≈ 0.2 m at 10 m


def test_marker_occlusion_withholds_the_listed_tags(clean):
    faulted = run([fl.MarkerOcclusion(ids=[3], start_s=1.0, end_s=2.0)], seconds=6.0)
    for f, c in pairs(faulted, clean, CameraSample):
        assert sorted(o.tag_id for o in c.tags) == [3, 4]
        assert sorted(o.tag_id for o in f.tags) == ([4] if 1.0 <= f.t_valid < 2.0 else [3, 4])
    assert faulted["suite"].counters()["camera"]["dropped"]["fault_occlusion"] == 10


def test_turbidity_hides_tags_beyond_the_visibility(clean):
    faulted = run([fl.Turbidity(visibility_m=3.0, start_s=1.0, end_s=2.0)], seconds=6.0)
    for f, c in pairs(faulted, clean, CameraSample):
        assert len(c.tags) == 2
        assert len(f.tags) == (0 if 1.0 <= f.t_valid < 2.0 else 2)


def test_gyro_bias_step_on_its_axis_in_its_window(clean):
    faulted = run(
        [fl.GyroBiasStep(deg_per_h=3600.0, axis="z", start_s=1.0, end_s=2.0)], seconds=6.0
    )
    for f, c in pairs(faulted, clean, ImuSample):
        step = np.deg2rad(1.0) if 1.0 <= f.t_valid < 2.0 else 0.0
        np.testing.assert_allclose(f.gyro - c.gyro, [0.0, 0.0, step], atol=1e-15)
        np.testing.assert_array_equal(f.accel, c.accel)
    assert 3600.0 * DEG_PER_H == pytest.approx(np.deg2rad(1.0))


# --------------------------------------------------------------------- what the vehicle is told
def test_tag_calibration_error_moves_the_priors_not_the_world():
    schedule = fl.FaultSchedule(
        [fl.TagCalibrationError(position_m=0.05, angle_deg=2.0, ids=[4])], seed=3
    )
    told = fl.faulted_tag_priors(TAGS, schedule)
    assert told[0] is TAGS[0]
    assert np.linalg.norm(told[1].position - TAGS[1].position) == pytest.approx(0.05)
    turn = TAGS[1].c_m_n.T @ told[1].c_m_n
    assert np.rad2deg(np.arccos((np.trace(turn) - 1) / 2)) == pytest.approx(2.0)
    again = fl.faulted_tag_priors(TAGS, fl.FaultSchedule(schedule.faults, seed=3))
    np.testing.assert_array_equal(again[1].position, told[1].position)  # seeded


def test_dock_calibration_error_in_the_dock_frame():
    c_d_n = np.array(
        [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]
    )  # cone axis pointing south
    schedule = fl.FaultSchedule(
        [fl.DockCalibrationError(lateral_m=0.1, vertical_m=-0.05, yaw_deg=90.0)]
    )
    p, c = fl.faulted_dock_pose(np.array([9.0, 0.0, 3.0]), c_d_n, schedule)
    np.testing.assert_allclose(p, [9.0, -0.1, 2.95])  # dock y is west here
    np.testing.assert_allclose(
        c @ [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], atol=1e-12
    )  # yawed by +90° about down


# --------------------------------------------------------------------------- world-side faults
def test_current_carries_the_vehicle_and_ends():
    faulted = run([fl.Current(velocity_mps=(0.3, 0.0, 0.0), start_s=0.5, end_s=8.0)], seconds=8.5)
    clean = run(seconds=8.5)
    late = [s for s in faulted[DvlSample] if 7.0 <= s.t_valid < 8.0]
    assert np.mean([s.velocity[0] for s in late]) > 0.08  # over ground, towards north
    assert abs(np.mean([s.velocity[0] for s in clean[DvlSample] if 7.0 <= s.t_valid < 8.0])) < 0.01
    np.testing.assert_array_equal(faulted["sim"].hydro.current_ned, 0.0)


@pytest.mark.parametrize(
    "mode,command", [("dead", [0.5, 0.5, 0, 0, 0, 0]), ("stuck_at", [0.0] * 6)]
)
def test_thruster_failure_yaws_the_vehicle(mode, command):
    """One surge thruster out of two (dead) or stuck at 0.5 (while told 0): a yaw the gyro sees."""
    value = 0.5 if mode == "stuck_at" else None
    failure = fl.ThrusterFailure(thruster="surge_port", mode=mode, value=value)
    faulted, clean = run([failure], seconds=2.0, command=command), run(seconds=2.0, command=command)

    def yaw_rate(r):
        return np.mean([s.gyro[2] for s in r[ImuSample] if s.t_valid > 1.5])

    port_thrust = faulted["sim"].truth().thrust[0]
    assert port_thrust == pytest.approx(0.0 if mode == "dead" else 20.0, abs=0.1)
    assert abs(yaw_rate(faulted)) > 0.01 and abs(yaw_rate(clean)) < 1e-3
    # the starboard thruster alone turns the bow to port (r < 0); the stuck port one, to starboard
    assert np.sign(yaw_rate(faulted)) == (-1.0 if mode == "dead" else 1.0)


def test_unknown_thruster_is_refused():
    with pytest.raises(ValueError, match="did you mean 'surge_port'"):
        fl.WorldFaults(
            tank(), fl.FaultSchedule([fl.ThrusterFailure(thruster="surge_prt", mode="dead")])
        )


def test_snag_raises_the_arms_friction_in_its_window():
    arms = box("dock_arm_0", (3.0, 0.0, 2.0), (0.05, 0.5, 0.05)) + box(
        "dock_tube_0", (3.5, 0.0, 2.0), (0.1, 0.1, 0.1)
    )
    sim = tank(extra_geoms=arms)
    schedule = fl.FaultSchedule([fl.Snag(friction=2.0, start_s=0.01, end_s=0.02)])
    world = fl.WorldFaults(sim, schedule)
    arm, tube = sim.model.geom("dock_arm_0").id, sim.model.geom("dock_tube_0").id
    base = sim.model.geom_friction[arm, 0]
    seen = []
    for _ in range(15):
        sim.step()
        world.update(sim)
        seen.append(sim.model.geom_friction[arm, 0])
    assert 2.0 in seen and seen[-1] == base and base != 2.0
    assert sim.model.geom_friction[tube, 0] == base
