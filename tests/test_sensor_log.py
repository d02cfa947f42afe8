"""Sensor logs in MCAP and their replay (issue 16): the log is a real MCAP file that the mcap
library reads, every channel's messages match its JSON Schema, a replay with the run's own
configuration gives the run's estimate to the bit, and bad logs are refused with exit 2."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import jsonschema
import numpy as np
import pytest
from cli_runner import icedock
from icedock.app import sensor_log
from icedock.app.replay import replay
from mcap.reader import make_reader
from mcap.writer import Writer

ROOT = Path(__file__).parent.parent
SECONDS = 30.0  # in the dock, backing out and on the way: every sensor reports


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    out = tmp_path_factory.mktemp("log")
    res = icedock(
        "run", "basin_docking", "--seed", 1, "--max-sim-time", SECONDS,
        "--log", out / "run.mcap", "--summary", out / "s.json",
    )  # fmt: skip
    assert res.returncode == 1, res.stderr  # timed out on purpose
    return out, json.loads((out / "s.json").read_text())


def test_the_log_is_mcap_with_a_json_schema_per_channel(logged):
    out, summary = logged
    counts: dict[str, int] = {}
    with (out / "run.mcap").open("rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "icedock"
        checked = set()
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            if channel.topic not in checked:  # the first message of each channel
                jsonschema.validate(json.loads(message.data), json.loads(schema.data))
                checked.add(channel.topic)
    # the control rate, from the end of the rest in the dock on (no estimate before it)
    rest = sensor_log.read_log(out / "run.mcap").setup.rest_s
    assert rest > 0.0
    steps = round((summary["sim_time_s"] - rest) * 50) + 1
    assert counts[sensor_log.ESTIMATE] == counts[sensor_log.TRUTH] == steps
    assert counts[sensor_log.SETUP] == counts[sensor_log.FAULTS] == 1
    # every sample the vehicle received: at the sensors' rates, and as the summary counts them
    seconds = summary["sim_time_s"]
    for topic, rate in (("imu", 100.0), ("pressure", 50.0), ("dvl", 5.0)):
        assert abs(counts[f"/sensors/{topic}"] - rate * seconds) <= 2, topic
    assert counts["/sensors/camera"] == summary["sensors"]["camera"]["frames_received"]
    assert counts["/sensors/usbl"] == summary["sensors"]["usbl"]["fixes_received"]


def test_replay_with_the_runs_configuration_is_the_run(logged):
    out, summary = logged
    log = sensor_log.read_log(out / "run.mcap")
    result = replay(log)
    assert result.max_difference_m == 0.0
    metrics = result.metrics()
    run_error = summary["localization"]["position_error_m"]
    assert metrics["truth"]["mean"] == pytest.approx(run_error["mean"], abs=1e-4)
    assert metrics["truth"]["max"] == pytest.approx(run_error["max"], abs=1e-4)
    # dead reckoning over the same samples is another estimate: no fix, no tag moves it
    dr = replay(log, "dr")
    assert dr.max_difference_m > 0.01
    assert len(result.fixes) == len(dr.fixes) > 20  # the fixes are in the log either way
    # the jitter at USBL updates: one step per fused fix, none without USBL
    steps = metrics["position_step_mm"]
    fused = sum(e.accepted for e in svc_events(log) if e.sensor == "usbl")
    assert steps["at_usbl"]["n"] == fused and dr.metrics()["position_step_mm"]["at_usbl"]["n"] == 0
    assert steps["between"]["n"] + fused == metrics["steps"] - 1


def svc_events(log):
    """Every innovation event of the log's own service over the log (fused or not)."""
    from icedock.contracts import ImuSample
    from icedock.estimation.service import AIDING

    service, events = log.setup.build(), []
    service.listeners.append(events.append)
    for e in log.events:
        if isinstance(e, sensor_log.Step):
            service.advance(e.t)
        elif isinstance(e, ImuSample) or type(e) in AIDING:
            service.push(e)
    return events


def test_replay_command_writes_trajectory_and_metrics(logged, tmp_path):
    out, _ = logged
    res = icedock("replay", out / "run.mcap", "--aiding", "full", "--out", tmp_path / "r")
    assert res.returncode == 0, res.stderr
    metrics = json.loads((tmp_path / "r" / "metrics.json").read_text())
    rest = sensor_log.read_log(out / "run.mcap").setup.rest_s
    assert metrics["aiding"] == "full" and metrics["steps"] > (SECONDS - rest) * 50
    assert set(metrics["truth"]) == {"mean", "std", "max", "p50", "p95"}
    table = np.loadtxt(tmp_path / "r" / "trajectory.csv", delimiter=",", skiprows=1)
    assert table.shape == (metrics["steps"], 11)
    # a --config's aiding set is the one replayed and named, as --aiding names it
    (tmp_path / "dr.yaml").write_text("aiding: dead_reckoning\n")
    res = icedock(
        "replay", out / "run.mcap", "--config", tmp_path / "dr.yaml", "--out", tmp_path / "c"
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("dr: ")
    by_config = json.loads((tmp_path / "c" / "metrics.json").read_text())
    res = icedock("replay", out / "run.mcap", "--aiding", "dr", "--out", tmp_path / "d")
    assert res.returncode == 0, res.stderr
    assert by_config == json.loads((tmp_path / "d" / "metrics.json").read_text())
    assert by_config["aiding"] == "dr" and by_config["truth"] != metrics["truth"]


def test_replay_counts_samples_and_rejections_as_the_run_summary_does(logged, tmp_path):
    out, summary = logged
    res = icedock("replay", out / "run.mcap", "--out", tmp_path / "r")
    assert res.returncode == 0, res.stderr
    sensors = json.loads((tmp_path / "r" / "metrics.json").read_text())["sensors"]
    assert set(sensors) == set(summary["sensors"])
    for name, counts in sensors.items():
        run = summary["sensors"][name]
        assert counts["fused_by_estimator"] == run.get("fused_by_estimator", 0), name
        assert counts["rejected"] == run.get("rejected", {}), name
        # the log holds what was received: a run's last samples may still be on their way
        assert 0 < counts["samples"] <= run["samples"], name


def _rewritten(src: Path, dst: Path, edits: dict[tuple[str, int], Callable[[dict], None]]):
    """A copy of the MCAP log ``src`` with the k-th message of a topic edited: (topic, k) →
    a function changing its JSON in place."""
    seen: dict[str, int] = {}
    with src.open("rb") as f_in, dst.open("wb") as f_out:
        reader = make_reader(f_in)
        summary = reader.get_summary()
        w = Writer(f_out)
        w.start(profile=reader.get_header().profile, library="test")
        schemas = {
            k: w.register_schema(s.name, s.encoding, s.data) for k, s in summary.schemas.items()
        }
        channels = {
            k: w.register_channel(c.topic, c.message_encoding, schemas[c.schema_id], c.metadata)
            for k, c in summary.channels.items()
        }
        for _, channel, m in reader.iter_messages(log_time_order=False):
            seen[channel.topic] = k = seen.get(channel.topic, 0) + 1
            data = m.data
            if (channel.topic, k) in edits:
                message = json.loads(data)
                edits[channel.topic, k](message)
                data = json.dumps(message).encode()
            w.add_message(channels[channel.id], m.log_time, data, m.publish_time, m.sequence)
        w.finish()


def test_samples_with_no_place_in_time_in_a_log_are_counted_rejections(logged, tmp_path):
    """Found by an audit: one pressure message with a null (NaN) t_arrival made the replay
    exit 3 with a traceback; one valid after it arrived was never fused, never counted."""
    out, _ = logged
    pressure = "/sensors/pressure"

    def valid_after_arrival(m: dict) -> None:
        m["t_valid"] = m["t_arrival"] + 100.0

    edits = {
        (pressure, 600): lambda m: m.update(t_arrival=None),
        (pressure, 700): lambda m: m.update(t_valid=None),
        (pressure, 800): valid_after_arrival,
    }
    _rewritten(out / "run.mcap", tmp_path / "bad.mcap", edits)
    metrics = {}
    for name in ("run", "bad"):
        log = out / "run.mcap" if name == "run" else tmp_path / "bad.mcap"
        res = icedock("replay", log, "--out", tmp_path / name)
        assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
        metrics[name] = json.loads((tmp_path / name / "metrics.json").read_text())
    good, bad = (metrics[k]["sensors"]["pressure"] for k in ("run", "bad"))
    assert bad["rejected"] == good["rejected"] | {"invalid_time": 2, "future": 1}
    assert bad["samples"] == good["samples"]
    # three of some 1300 depth samples (50 Hz) fewer: the estimate is the same to a millimetre
    truth = (metrics[k]["truth"]["mean"] for k in ("run", "bad"))
    assert next(truth) == pytest.approx(next(truth), abs=1e-3)


def _log_with(path: Path, topic: str, data: dict, profile: str = "icedock") -> None:
    with path.open("wb") as f:
        w = Writer(f)
        w.start(profile=profile, library="test")
        sid = w.register_schema(name="x", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        w.add_message(cid, log_time=0, publish_time=0, data=json.dumps(data).encode())
        w.finish()


def test_bad_logs_are_refused_with_the_file_named_and_nothing_written(logged, tmp_path):
    out, _ = logged
    whole = (out / "run.mcap").read_bytes()
    cases = {
        "truncated.mcap": whole[: len(whole) // 2],
        "text.mcap": b"not an mcap file\n",
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
    _log_with(tmp_path / "unknown.mcap", "/sensors/sonar", {"t_valid": 0.0})
    _log_with(tmp_path / "version.mcap", sensor_log.SETUP, {"log_schema_version": 99})
    _log_with(tmp_path / "profile.mcap", "/x", {}, profile="ros2")
    expected = {
        "truncated.mcap": "not a complete MCAP file",
        "text.mcap": "not a complete MCAP file",
        "unknown.mcap": "unknown channel '/sensors/sonar'",
        "version.mcap": "log schema version 99",
        "profile.mcap": "not an icedock sensor log",
    }
    for name, message in expected.items():
        res = icedock("replay", tmp_path / name, "--out", tmp_path / f"out_{name}")
        assert res.returncode == 2, (name, res.stderr)
        assert f"{tmp_path / name}:1:1:" in res.stderr and message in res.stderr, res.stderr
        assert "Traceback" not in res.stderr and not (tmp_path / f"out_{name}").exists()


def test_eval_localization_writes_table_i_and_the_plots(logged, tmp_path):
    import matplotlib.image

    out, _ = logged
    res = icedock("eval-localization", out / "run.mcap", "--out", tmp_path / "e")
    assert res.returncode == 0, res.stderr
    table = json.loads((tmp_path / "e" / "table.json").read_text())
    assert list(table) == ["dr", "markers", "usbl", "full"]
    for row in table.values():
        for against in ("truth", "usbl_fixes"):
            assert {"mean", "std", "max"} <= set(row[against])
            assert 0 < row[against]["mean"] <= row[against]["max"]
    # the drift figure: the largest error per km of the path truth travelled
    for row in table.values():
        assert row["path_length_m"] > 1.0
        km = row["path_length_m"] / 1000.0
        rel = 0.05 / row["path_length_m"] + 1e-3  # the path is rounded to 0.1 m, the rest finer
        assert row["max_error_per_km"] == pytest.approx(row["truth"]["max"] / km, rel=rel)
    # the replay with the run's own set (full) is the run
    assert table["full"]["max_difference_from_run_m"] == 0.0
    assert table["dr"]["max_difference_from_run_m"] > 0.0
    md = (tmp_path / "e" / "table.md").read_text()
    assert "| Full Localization |" in md and "5.2759" in md  # beside the paper's figures
    for name in ("fig5.png", "errors.png"):
        image = matplotlib.image.imread(tmp_path / "e" / name)
        assert image.shape[0] > 200 and image[..., :3].std() > 0.05
    # the sets replayed one after another (the default above spreads them over the cores)
    res = icedock("eval-localization", out / "run.mcap", "--workers", 1, "--out", tmp_path / "e1")
    assert res.returncode == 0, res.stderr
    assert json.loads((tmp_path / "e1" / "table.json").read_text()) == table


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_ros2_bag_written_from_the_log_replays_to_the_logs_estimate(logged, tmp_path, storage):
    """rosbags writes the log's samples as standard ROS 2 messages (MCAP storage); read back
    through its topic map, the replay is the run's estimate to within what nanosecond stamps
    change (the run's own float times are not kept)."""
    from icedock.app.ros_bag import read_bag, write_bag

    out, _ = logged
    log = sensor_log.read_log(out / "run.mcap")
    topics = write_bag(log, tmp_path / "bag", storage)
    from_bag = replay(read_bag(tmp_path / "bag", topics))
    from_log = replay(log)
    assert len(from_bag.t) == len(from_log.t)
    assert np.max(np.abs(from_bag.position - from_log.position)) < 1e-6  # m
    assert from_log.max_difference_m == 0.0  # and the log's is the run's
    res = icedock(
        "eval-localization", tmp_path / "bag", "--topics", topics, "--out", tmp_path / "ev"
    )
    assert res.returncode == 0, res.stderr
    table = json.loads((tmp_path / "ev" / "table.json").read_text())
    assert table["full"]["max_difference_from_run_m"] is None  # a bag has no run estimate
    # a vehicle's own bag has no truth: control steps on a grid from the rest's end, and the
    # paper's pseudo-truth (the fixes) is still measured, the same as with truth's steps
    no_truth = tmp_path / "no_truth.yaml"
    no_truth.write_text(topics.read_text().replace("  truth: /icedock/truth\n", ""))
    assert "truth" not in no_truth.read_text().split("setup:")[0]
    blind = replay(read_bag(tmp_path / "bag", no_truth))
    assert blind.t[0] >= log.setup.rest_s > 0.0
    assert blind.metrics()["truth"]["mean"] is None and blind.metrics()["nees_mean"] is None
    with_truth = from_bag.metrics()["usbl_fixes"]["mean"]
    assert blind.metrics()["usbl_fixes"]["mean"] == pytest.approx(with_truth, abs=1e-3)
    # a topic the bag does not have, and one of the wrong type, name the topic map
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        topics.read_text()
        .replace("imu: /icedock/imu", "imu: /imu/data")
        .replace("  usbl: /icedock/usbl\n", "")
        .replace("dvl: /icedock/dvl", "dvl: /icedock/usbl")
        .replace("setup: ", f"setup: {topics.parent}/")
    )
    res = icedock("replay", tmp_path / "bag", "--topics", bad, "--out", tmp_path / "r")
    assert res.returncode == 2 and not (tmp_path / "r").exists()
    assert f"{bad}:1:1: topic /imu/data is not in" in res.stderr
    assert "/icedock/usbl is geometry_msgs/msg/PoseWithCovarianceStamped, expected" in res.stderr
