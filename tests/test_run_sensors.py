"""A run's sensors are its scenario's ``sensors:`` section, and its estimator's configuration
is ``--localization FILE``: what each changes in a run, and bad values as bad input."""

import json

import numpy as np
import pytest
from cli_runner import icedock
from icedock.app import sensor_log
from icedock.contracts import ImuSample
from icedock.sim.imu import IMU_PRESETS
from icedock.sim.scenario import scenario_path

HOVER_S = 10.0
HOVER = """main: Hover
trees:
  Hover:
    Sleep: {msec: 10000}
"""
SENSORS = """sensors:
  imu: {preset: mti}
  dvl: {rate_hz: 8, position_b: [0.1, 0.0, 0.14]}
  pressure: {rate_hz: 20}
"""


def basin_with(tmp_path, extra: str):
    """The packaged basin with ``extra`` YAML appended (a section the basin leaves out)."""
    path = tmp_path / "scenario.yaml"
    path.write_text(scenario_path("basin").read_text() + extra)
    return path


@pytest.fixture(scope="module")
def hovered(tmp_path_factory):
    """10 s hovering at the start, the basin carrying an MTi, an 8 Hz DVL moved 10 cm forward
    and a 20 Hz pressure sensor; logged."""
    out = tmp_path_factory.mktemp("sensors")
    (out / "hover.yaml").write_text(HOVER)
    res = icedock(
        "run",
        out / "hover.yaml",
        "--scenario",
        basin_with(out, SENSORS),
        "--seed",
        2,
        "--log",
        out / "run.mcap",
        "--summary",
        out / "s.json",
    )
    assert res.returncode == 0, res.stderr
    return json.loads((out / "s.json").read_text()), sensor_log.read_log(out / "run.mcap")


def test_the_scenarios_rates_are_the_sensors_rates(hovered):
    summary, _ = hovered
    t = summary["sim_time_s"]
    assert t == pytest.approx(HOVER_S, abs=0.1)
    for name, rate in (("dvl", 8.0), ("pressure", 20.0), ("imu", 100.0)):
        # a sensor fires at k / rate, k = 1, 2, ...: the whole periods up to the end
        assert summary["sensors"][name]["samples"] == int(rate * t + 1e-9), name


def test_the_scenarios_imu_preset_is_the_units_noise(hovered):
    """The gyros' white noise at 100 Hz is σ = N √f_s: the MTi's is 36 times the KVH 1750's.
    Second differences of consecutive samples cancel the bias and the true motion (the
    hovering vehicle's roll of ~0.07 rad/s at ~0.5 Hz leaves A ω² Δt² ≈ 7e-5 rad/s, 6 % of σ,
    1 % in quadrature) and leave √6 σ; over ~1000 samples (about 500 independent ones, the
    differences being correlated) σ is estimated to ±3.1 % (1σ), and 12 % is four of those."""
    _, log = hovered
    gyro = np.array([e.gyro for e in log.events if isinstance(e, ImuSample)])
    sigma = np.std(np.diff(gyro, n=2, axis=0), axis=0) / np.sqrt(6.0)
    expected = IMU_PRESETS["mti"].gyro.noise_density * np.sqrt(100.0)
    assert sigma == pytest.approx(np.full(3, expected), rel=0.12)


def test_the_vehicle_is_told_the_scenarios_dvl_mounting(hovered):
    _, log = hovered
    assert log.setup.config.dvl.position_b == (0.1, 0.0, 0.14)
    assert log.setup.config.imu.rate == 100.0


def test_a_bad_sensor_value_in_the_scenario_is_bad_input_at_its_line(tmp_path):
    path = basin_with(tmp_path, "sensors:\n  pressure: {rate_hz: 500}\n")
    line = path.read_text().splitlines().index("  pressure: {rate_hz: 500}") + 1
    res = icedock("run", "basin_docking", "--scenario", path, "--dry-run")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{path}:{line}:" in res.stderr
    assert "sensors.pressure.rate_hz: value 500.0 Hz out of range [10.0, 100.0]" in res.stderr


@pytest.mark.parametrize("wrapped", [False, True])
def test_localization_sets_the_estimator(tmp_path, wrapped):
    """Dead reckoning fuses no tag, whether the file is bare or under ``localization:``."""
    config = tmp_path / "dr.yaml"
    config.write_text(
        "localization:\n  aiding: dead_reckoning\n" if wrapped else "aiding: dead_reckoning\n"
    )
    (tmp_path / "hover.yaml").write_text(HOVER)
    res = icedock(
        "run",
        tmp_path / "hover.yaml",
        "--localization",
        config,
        "--seed",
        2,
        "--summary",
        tmp_path / "s.json",
    )
    assert res.returncode == 0, res.stderr
    s = json.loads((tmp_path / "s.json").read_text())
    camera = s["sensors"]["camera"]
    assert s["localization_file"] == str(config)
    assert camera["fused_by_estimator"] == 0 and camera["rejected"]["disabled"] > 0


def test_a_bad_localization_file_is_bad_input_and_the_dry_run_names_it(tmp_path):
    config = tmp_path / "bad.yaml"
    config.write_text("aiding: full\nimu: {gyro_noise_densty: 1.0e-4}\n")
    res = icedock(
        "run", "basin_docking", "--localization", config, "--summary", tmp_path / "s.json"
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{config}:2:" in res.stderr and "gyro_noise_densty" in res.stderr
    assert not (tmp_path / "s.json").exists()
    dry = icedock("run", "basin_docking", "--localization", config, "--dry-run", "--json")
    report = json.loads(dry.stdout)
    assert dry.returncode == 2 and not report["ok"]
    assert [p["file"] for p in report["problems"]] == [str(config)]


def test_the_rig_s_keys_in_a_localization_file_are_noted_as_not_read(tmp_path):
    """An audit: the file's DVL lever arm and IMU rate passed the dry run without a word, and
    the run flew the scenario's."""
    config = tmp_path / "rig.yaml"
    config.write_text("localization:\n  dvl: {position_b: [0, 0, 0.5]}\n  imu: {rate: 50}\n")
    res = icedock("run", "basin_docking", "--localization", config, "--dry-run")
    assert res.returncode == 0, res.stderr
    assert res.stderr.splitlines() == [
        f"note: {config}:2:9: dvl.position_b is not read from it: the vehicle's DVL mounting"
        " (a run: its scenario's sensors:)",
        f"note: {config}:3:9: imu.rate is not read from it: the vehicle's IMU rate"
        " (a run: its scenario's sensors:)",
    ]


def test_a_replay_with_another_configuration_keeps_the_logs_rig(hovered, tmp_path):
    """--config tunes the estimator, not the hardware: the DVL moved in the scenario stays
    where the run was told it is, and the run's own tuning given as a file is the run."""
    _, log = hovered
    from icedock.app.replay import replay
    from icedock.estimation.config import LocalizationConfig

    result = replay(log, config=LocalizationConfig())
    assert result.max_difference_m == 0.0  # the run's tuning is the default, its rig the log's


@pytest.mark.parametrize(
    "text, message",
    [
        # filterpy's weights divide by α² (n + κ): a ZeroDivisionError mid-run (an audit)
        ("ukf: {alpha: 0}", "ukf.alpha: value 0.0 out of range [0.0001, 1.0]"),
        # buffers sized by these: 931 GiB asked for at the start (an audit)
        ("fusion_lag: 1.0e+9", "fusion_lag: value 1000000000.0 s out of range [0.0, 2.0]"),
        ("usbl: {max_delay: 1.0e+9}", "usbl.max_delay: value 1000000000.0 s out of range"),
    ],
)
def test_an_estimator_setting_it_cannot_run_with_is_bad_input(tmp_path, text, message):
    config = tmp_path / "loc.yaml"
    config.write_text(text + "\n")
    res = icedock("run", "basin_docking", "--localization", config, "--dry-run")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{config}:1:" in res.stderr and message in res.stderr, res.stderr


def test_a_camera_the_vehicle_does_not_have_is_bad_input(tmp_path):
    """Refused for both cameras at the scenario's line (rendered, it raised; an audit)."""
    path = basin_with(tmp_path, "sensors:\n  camera: {name: nosuchcam}\n")
    for camera in ("render", "geometric"):
        res = icedock("run", "basin_docking", "--scenario", path, "--camera", camera, "--dry-run")
        assert res.returncode == 2 and "Traceback" not in res.stderr
        assert f"{path}:" in res.stderr and "nosuchcam" in res.stderr
