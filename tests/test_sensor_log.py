"""Sensor logs in MCAP and their replay (issue 16): the log is a real MCAP file that the mcap
library reads, every channel's messages match its JSON Schema, a replay with the run's own
configuration gives the run's estimate to the bit, and bad logs are refused with exit 2."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any, Callable

import jsonschema
import numpy as np
import pytest
from cli_runner import icedock
from icedock.app import sensor_log
from icedock.app.replay import replay
from icedock.config import InputError
from icedock.contracts import ImuSample, UsblSample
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


Record = list  # [topic, log_time, publish_time, sequence, data] of one message
Channels = dict[str, tuple[str, str, bytes, str]]  # topic → schema name, encoding, data; encoding


def _records(src: Path) -> tuple[list[Record], Channels]:
    """The messages of the MCAP log ``src`` in file order, and its channels."""
    records, channels = [], {}
    with src.open("rb") as f:
        for schema, channel, m in make_reader(f).iter_messages(log_time_order=False):
            channels[channel.topic] = (
                schema.name, schema.encoding, schema.data, channel.message_encoding
            )  # fmt: skip
            records.append([channel.topic, m.log_time, m.publish_time, m.sequence, m.data])
    return records, channels


def _write(dst: Path, records: list[Record], channels: Channels, quiet: str | None = None) -> None:
    """An MCAP log of ``records`` (profile icedock), a channel's schema as ``channels`` say,
    and a channel ``quiet`` without a message."""
    with dst.open("wb") as f:
        w = Writer(f)
        w.start(profile="icedock", library="test")
        if quiet is not None:
            w.register_channel(quiet, "json", w.register_schema("Sonar", "jsonschema", b"{}"))
        ids: dict[str, int] = {}
        for topic, log_time, publish_time, sequence, data in records:
            if topic not in ids:
                name, encoding, schema, message_encoding = channels.get(
                    topic, ("Sonar", "jsonschema", b"{}", "json")
                )
                sid = w.register_schema(name=name, encoding=encoding, data=schema)
                ids[topic] = w.register_channel(topic, message_encoding, sid)
            w.add_message(ids[topic], log_time, data, publish_time, sequence)
        w.finish()


Variant = Callable[[list[Record], Channels], "Record | None"]


def replaced(topic: str, k: int, new: Callable[[Any], Any]) -> Variant:
    """The k-th message (from 0) of ``topic`` replaced by ``new`` of its JSON.  The variant
    gives the record it replaced."""

    def variant(records: list[Record], channels: Channels) -> Record:
        record = [r for r in records if r[0] == topic][k]
        text = json.dumps(new(json.loads(record[4])))
        record[4] = text.replace('"@DEEP@"', "[" * 100_000 + "]" * 100_000).encode()
        return record

    return variant


def edit(topic: str, k: int, change: Callable[[Any], Any]) -> Variant:
    """The k-th message (from 0) of ``topic`` changed in place by ``change``."""

    def changed(message: Any) -> Any:
        change(message)
        return message

    return replaced(topic, k, changed)


def _variant(logged, dst: Path, *variants: Variant) -> list[Record | None]:
    """The fixture's log with ``variants`` applied, at ``dst``; what each gave."""
    records, channels = _records(logged[0] / "run.mcap")
    edited = [variant(records, channels) for variant in variants]
    _write(dst, records, channels)
    return edited


def test_samples_with_no_place_in_time_in_a_log_are_counted_rejections(logged, tmp_path):
    """Found by an audit: one pressure message with a null (NaN) t_arrival made the replay
    exit 3 with a traceback; one valid after it arrived was never fused, never counted."""
    out, _ = logged
    pressure = "/sensors/pressure"

    def valid_after_arrival(m: dict) -> None:
        m["t_valid"] = m["t_arrival"] + 100.0

    edits = [
        edit(pressure, 599, lambda m: m.update(t_arrival=None)),
        edit(pressure, 699, lambda m: m.update(t_valid=None)),
        edit(pressure, 799, valid_after_arrival),
    ]
    _variant(logged, tmp_path / "bad.mcap", *edits)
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
        name = sensor_log.SCHEMAS.get(topic, {"title": "X"})["title"]
        sid = w.register_schema(name=name, encoding="jsonschema", data=b"{}")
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


def drop(topic: str) -> Variant:
    return lambda records, channels: records.__setitem__(
        slice(None), [r for r in records if r[0] != topic]
    )


def declare(topic: str, schema: str, encoding: str, message_encoding: str) -> Variant:
    """``topic``'s channel declared with another schema name and encodings."""
    return lambda records, channels: channels.__setitem__(
        topic, (schema, encoding, channels[topic][2], message_encoding)
    )


def sonar_after(k: int) -> Variant:
    """A message of a channel no icedock log has, after the k-th, numbered out of order."""
    return lambda records, channels: records.insert(
        k + 1, ["/sensors/sonar", records[k][1], records[k][2], 0, b'{"range": 1.0}']
    )


def again(topic: str, k: int) -> Variant:
    """The k-th IMU message replaced, in its place and number, by a copy of ``topic``'s first."""

    def variant(records: list[Record], channels: Channels) -> Record:
        first = next(r for r in records if r[0] == topic)
        record = [r for r in records if r[0] == IMU][k]
        record[0], record[4] = topic, first[4]
        return record

    return variant


def _no_noise(records: list[Record], channels: Channels) -> Record:
    """The first camera frame with a detection, its detector claiming no pixel noise."""
    record = next(r for r in records if r[0] == "/sensors/camera" and b'"tag_id"' in r[4])
    message = json.loads(record[4])
    for tag in message["tags"]:
        tag["sigma_px"] = 0.0
    record[4] = json.dumps(message).encode()
    return record


IMU, DVL, USBL, PRESSURE = (f"/sensors/{n}" for n in ("imu", "dvl", "usbl", "pressure"))
SETUP, FAULTS, ESTIMATE, TRUTH = sensor_log.SETUP, sensor_log.FAULTS, "/estimate", "/truth"


def _setup_late(records: list[Record], channels: Channels) -> Record:
    """The setup moved to the 500th IMU message's place."""
    record = again(SETUP, 500)(records, channels)
    records.remove(next(r for r in records if r[0] == SETUP))
    return record


SCHEMA_OF = "expected schema 'ImuSample' (jsonschema), messages in json"
# found by an audit: each a traceback (exit 1 or 3), or accepted (exit 0) with a wrong result
BAD_LOGS = {
    "setup a list": (replaced(SETUP, 0, lambda m: [1, 2]), "expected a LocalizationSetup object"),
    "setup a number": (
        replaced(SETUP, 0, lambda m: 5),
        "expected a LocalizationSetup object, got 5",
    ),
    "start covariance 1×1": (
        edit(SETUP, 0, lambda m: m.update(start_covariance=[[1.0]])),
        "field 'start_covariance': expected a 9×9 array of numbers, got [[1.0]]",
    ),
    "negative rest": (
        edit(SETUP, 0, lambda m: m.update(rest_s=-5)),
        "field 'rest_s': expected a finite number ≥ 0, got -5",
    ),
    "unknown fault type": (
        edit(FAULTS, 0, lambda m: m.update(faults=[{"type": "nope"}])),
        "faults[0]: unknown fault type 'nope'",  # the fault loader's own message
    ),
    "truth position of 2": (
        edit(TRUTH, 10, lambda m: m.update(position=[1.0, 2.0])),
        "field 'position': expected 3 numbers, got [1.0, 2.0]",
    ),
    "truth without position": (edit(TRUTH, 10, lambda m: m.pop("position")), "missing field"),
    # an audit: a null in truth or the run's estimate made every figure NaN, with exit 0
    "truth position null": (
        edit(TRUTH, 10, lambda m: m["position"].__setitem__(0, None)),
        "truth's position holds a null or non-finite number",
    ),
    "estimate position null": (
        edit(ESTIMATE, 10, lambda m: m["position"].__setitem__(0, None)),
        "the run's estimate's position holds a null or non-finite number",
    ),
    "truth back in time": (
        edit(TRUTH, 10, lambda m: m.update(t=m["t"] - 5.0)),
        "out of time order: t ",
    ),
    "USBL covariance 1×2": (
        edit(USBL, 5, lambda m: m.update(covariance=[[1, 0]])),
        "field 'covariance': expected a 2×2 array of numbers, got [[1, 0]]",
    ),
    "USBL position of 3": (
        edit(USBL, 5, lambda m: m.update(position=[1.0, 2.0, 3.0])),
        "field 'position': expected 2 numbers",
    ),
    "DVL velocity of 2": (
        edit(DVL, 20, lambda m: m.update(velocity=[0.1, 0.2])),
        "field 'velocity': expected 3 numbers",
    ),
    "gyro of 2 in the rest": (
        edit(IMU, 100, lambda m: m.update(gyro=m["gyro"][:2])),
        "field 'gyro': expected 3 numbers",
    ),
    "gyro of 4": (
        edit(IMU, 1000, lambda m: m.update(gyro=m["gyro"] + [0.0])),
        "field 'gyro': expected 3 numbers",
    ),
    "gyro nested": (
        edit(IMU, 1000, lambda m: m.update(gyro=[m["gyro"]])),
        "field 'gyro': expected 3 numbers, got [[",
    ),
    "gyro of strings": (
        edit(IMU, 1000, lambda m: m.update(gyro=["1", "2", "3"])),
        "field 'gyro[0]': expected a number or null, got \"1\"",
    ),
    "t_valid true": (
        edit(IMU, 1000, lambda m: m.update(t_valid=True)),
        "field 't_valid': expected a number or null, got true",
    ),
    "IMU field unknown": (edit(IMU, 1000, lambda m: m.update(temperature=20.0)), "unknown field"),
    "pressure a string": (
        edit(PRESSURE, 100, lambda m: m.update(pressure="1e5")),
        "field 'pressure': expected a number or null, got \"1e5\"",
    ),
    "estimate position a string": (
        edit(ESTIMATE, 10, lambda m: m.update(position="x")),
        "field 'position': expected 3 numbers, got \"x\"",
    ),
    "estimate without attitude": (
        edit(ESTIMATE, 10, lambda m: m.pop("c_b_n")),
        "missing field 'c_b_n'",
    ),
    "estimate covariance 1×1": (
        edit(ESTIMATE, 10, lambda m: m.update(covariance=[[1]])),
        "field 'covariance': expected a 9×9 array of numbers, got [[1]]",
    ),
    **{
        f"IMU declared {schema} ({encoding}), messages in {messages}": (
            declare(IMU, schema, encoding, messages),
            f"channel {IMU}: schema '{schema}' ({encoding}), messages in {messages}; {SCHEMA_OF}",
        )
        for schema, encoding, messages in (
            ("Bogus", "jsonschema", "json"),
            ("DvlSample", "jsonschema", "json"),  # another channel's schema
            ("ImuSample", "protobuf", "json"),
            ("ImuSample", "jsonschema", "cbor"),
        )
    },
    "a second setup": (again(SETUP, 500), f"a second {SETUP} message (the first is message"),
    "a second fault list": (again(FAULTS, 500), f"a second {FAULTS} message"),
    "no IMU": (drop(IMU), f"no {IMU} message: the estimate runs on the IMU"),
    "unknown channel out of order": (sonar_after(50), "unknown channel '/sensors/sonar'"),
    # a negative variance: the replay exited 0 with NaN everywhere (an audit)
    "a start covariance not definite": (
        edit(SETUP, 0, lambda m: m["start_covariance"][0].__setitem__(0, -0.0025)),
        "start covariance: not positive definite (its smallest eigenvalue is -0.0025)",
    ),
    # an audit: a NaN start, tag or transceiver replayed to NaN figures or wrong ones with exit
    # 0, a NaN rest raised; the setup is a configuration, and takes no NaN
    "setup start NaN": (
        edit(SETUP, 0, lambda m: m["start_position"].__setitem__(0, math.nan)),
        "field 'start_position[0]': expected a finite number, got NaN",
    ),
    "setup start yaw NaN": (
        edit(SETUP, 0, lambda m: m.update(start_yaw=math.nan)),
        "field 'start_yaw': expected a finite number, got NaN",
    ),
    "setup rest NaN": (
        edit(SETUP, 0, lambda m: m.update(rest_s=math.nan)),
        "field 'rest_s': expected a finite number ≥ 0, got NaN",
    ),
    "setup tag at infinity": (
        edit(SETUP, 0, lambda m: m["tags"][0]["position"].__setitem__(0, math.inf)),
        "field 'tags[0].position[0]': expected a finite number, got Infinity",
    ),
    # and OverflowError, RecursionError: tracebacks
    "a 400-digit time": (
        edit(IMU, 1000, lambda m: m.update(t_valid=10**400)),
        "field 't_valid': expected a number float64 holds",
    ),
    "nested too deep": (
        replaced(IMU, 1000, lambda m: "@DEEP@"),
        "not JSON icedock reads: nested too deep",
    ),
    # an audit: a focal length of 0 raised ZeroDivisionError; a tag attitude that is no
    # rotation or a tag listed twice replayed (exit 0) to other figures; an estimate step out
    # of time order in a log without truth bent the evaluation's interpolation
    "camera focal length 0": (
        edit(SETUP, 0, lambda m: m["camera"].update(fx=0.0)),
        "setup.camera.fx: value 0.0 px out of range [1.0, 1000000.0]",
    ),
    "tag attitude no rotation": (
        edit(SETUP, 0, lambda m: m["tags"][0].update(c_m_n=[[2, 0, 0], [0, 2, 0], [0, 0, 2]])),
        "tags[0] (id 0): c_m_n is not a rotation matrix (orthonormal to 1e-3, determinant +1)",
    ),
    "a tag listed twice": (
        edit(SETUP, 0, lambda m: m["tags"].append(dict(m["tags"][0]))),
        "tags: tag ids listed twice: [0]",
    ),
    "estimate back in time": (
        edit(ESTIMATE, 10, lambda m: m.update(t=m["t"] - 5.0)),
        "out of time order: t ",
    ),
    "setup not first": (_setup_late, f"{SETUP} must be the log's first message"),
    # a singular R: the replay raised LinAlgError (an audit)
    "a detection with no pixel noise": (
        _no_noise,
        "field 'tags[0].sigma_px': expected a number > 0 or null, got 0.0",
    ),
}


@pytest.mark.parametrize("name", BAD_LOGS)
def test_a_log_not_of_its_channels_schemas_is_refused_at_its_first_bad_message(
    logged, tmp_path, name
):
    variant, message = BAD_LOGS[name]
    bad = tmp_path / "bad.mcap"
    (edited,) = _variant(logged, bad, variant)
    with pytest.raises(InputError) as refused:
        sensor_log.read_log(bad)
    (problem,) = refused.value.diagnostics
    if edited is not None:  # a message: named by its channel, number and log time
        topic, log_time, _, sequence, _ = edited
        message = f"channel {topic}, message {sequence} (log time {log_time / 1e9:g} s): {message}"
    assert str(problem).startswith(f"{bad}:1:1: ") and message in str(problem), str(problem)


def test_an_absurd_imu_sample_is_a_rejection_not_a_poisoned_estimate(logged, tmp_path):
    """1e20 rad/s is finite, and beyond any IMU's range: fused, it made the estimate NaN and
    the replay still exited 0 (an audit).  Refused as out_of_range, the estimate is the run's
    to a millimetre."""
    clean = replay(sensor_log.read_log(logged[0] / "run.mcap")).metrics()
    bad = tmp_path / "bad.mcap"
    _variant(logged, bad, edit(IMU, 1000, lambda m: m.update(gyro=[1e20, 0.0, 0.0])))
    result = replay(sensor_log.read_log(bad))
    assert result.sensors["imu"]["rejected"] == {"out_of_range": 1}
    assert result.metrics()["truth"]["mean"] == pytest.approx(clean["truth"]["mean"], abs=1e-3)


def test_a_log_whose_rest_outlasts_its_estimate_is_refused(logged, tmp_path):
    """rest_s 1e9 s: the service never had an estimate, and the replay raised (an audit)."""
    bad = tmp_path / "bad.mcap"
    _variant(logged, bad, edit(SETUP, 0, lambda m: m.update(rest_s=1e9)))
    with pytest.raises(InputError, match=r"rest_s 1e\+09 s outlasts the first /estimate step"):
        sensor_log.read_log(bad)


def test_a_channel_without_messages_is_checked_too(logged, tmp_path):
    records, channels = _records(logged[0] / "run.mcap")
    _write(tmp_path / "quiet.mcap", records, channels, quiet="/sensors/sonar")
    with pytest.raises(InputError, match=r"unknown channel '/sensors/sonar' \(no message\)"):
        sensor_log.read_log(tmp_path / "quiet.mcap")


def test_nan_in_a_sample_is_a_rejection_not_a_bad_log(logged, tmp_path):
    """The writer writes a non-finite value as null: the estimator rejects the sample."""
    good = tmp_path / "good.mcap"
    _variant(logged, good, edit(IMU, 1000, lambda m: m.update(gyro=[None, None, None])))
    imu = replay(sensor_log.read_log(good)).sensors["imu"]
    assert imu["rejected"] == {"invalid": 1}


def test_the_fixes_figure_counts_each_fix_once_and_leaves_out_one_without_a_position(
    logged, tmp_path
):
    """An audit: a null fix position made every pseudo-truth figure NaN (bare NaN in the JSON),
    and a repeated fix counted twice."""
    log = sensor_log.read_log(logged[0] / "run.mcap")
    clean = replay(log).metrics()["usbl_fixes"]
    bad = tmp_path / "bad.mcap"
    _variant(
        logged,
        bad,
        edit(USBL, 10, lambda m: m["position"].__setitem__(0, None)),
        edit(USBL, 11, lambda m: m.update(position=[-1.0, -1.0])),  # an outlier: it counts
    )
    fixes = replay(sensor_log.read_log(bad)).metrics()["usbl_fixes"]
    assert fixes["n"] == clean["n"] - 1 and all(np.isfinite(v) for v in fixes.values())
    assert fixes["max"] > clean["max"]
    replayed = replay(log)
    twice = dataclasses.replace(replayed, fixes=replayed.fixes + replayed.fixes[5:6])
    assert twice.metrics()["usbl_fixes"] == clean


def _damaged(logged, dst: Path) -> None:
    """The log with bytes of a zstd chunk's data overwritten."""
    whole = bytearray((logged[0] / "run.mcap").read_bytes())
    with (logged[0] / "run.mcap").open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    middle = chunks[len(chunks) // 2]
    at = middle.chunk_start_offset + middle.chunk_length // 2
    whole[at : at + 8] = b"\x00\xff" * 4
    dst.write_bytes(bytes(whole))


@pytest.mark.parametrize(
    "command, name",
    [("replay", "setup a list"), ("replay", "damaged"), ("eval-localization", "damaged")],
)
def test_a_bad_log_is_exit_2_with_nothing_written(logged, tmp_path, command, name):
    bad = tmp_path / "bad.mcap"
    if name == "damaged":
        _damaged(logged, bad)
        message = "not a complete MCAP file: damaged, reading stopped at byte "
    else:
        _variant(logged, bad, BAD_LOGS[name][0])
        message = BAD_LOGS[name][1]
    res = icedock(command, bad, "--out", tmp_path / "out" / "r")
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert res.stderr.startswith(f"error: {bad}:1:1: ") and message in res.stderr, res.stderr
    assert not (tmp_path / "out").exists()


def test_a_log_without_truth_says_so_and_is_measured_against_the_fixes(logged, tmp_path):
    blind = tmp_path / "blind.mcap"
    _variant(logged, blind, drop(TRUTH))
    res = icedock("replay", blind, "--out", tmp_path / "r")
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("full: no truth in the log; error against the USBL fixes mean ")
    assert "None" not in res.stdout


def test_truth_on_part_of_a_log_is_said_and_counted(logged, tmp_path):
    # its figures are over the steps with truth: a reader of "mean 0.04 m" must know which
    records, channels = _records(logged[0] / "run.mcap")
    times = sorted(r[1] for r in records if r[0] == TRUTH)
    records[:] = [r for r in records if not (r[0] == TRUTH and r[1] > times[len(times) // 2])]
    half = tmp_path / "half.mcap"
    _write(half, records, channels)
    res = icedock("replay", half, "--out", tmp_path / "r")
    assert res.returncode == 0, res.stderr
    metrics = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert metrics["truth_steps"] == pytest.approx(metrics["steps"] / 2, abs=2)
    assert f"(truth at {metrics['truth_steps']} of the {metrics['steps']} control steps)" in (
        res.stdout
    )
    table = icedock("eval-localization", half, "--workers", 1, "--out", tmp_path / "t")
    assert table.returncode == 0, table.stderr
    text = (tmp_path / "t" / "table.md").read_text()
    assert f"Truth covers {metrics['truth_steps']} of the {metrics['steps']} control steps" in text


@pytest.mark.parametrize("command", ["replay", "eval-localization"])
def test_an_out_folder_that_cannot_be_written_is_exit_2_before_the_replay(
    logged, tmp_path, command
):
    """Found by an audit: the replay ran to its end, then exit 3 with a traceback."""
    (tmp_path / "a_file").write_text("kept")
    out = tmp_path / "a_file" / "out"
    res = icedock(command, logged[0] / "run.mcap", "--out", out)
    assert res.returncode == 2 and res.stdout == "", res.stderr
    why = f"{tmp_path / 'a_file'} is a file, not a folder"
    assert res.stderr == f"error: --out {out}: cannot write: {why}\n"
    assert [p.name for p in tmp_path.iterdir()] == ["a_file"]
    assert (tmp_path / "a_file").read_text() == "kept"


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
    # each at its sensor's entry: imu on line 2, dvl on line 4 (column 3, after the indent)
    assert f"{bad}:2:3: topic /imu/data is not in" in res.stderr
    usbl_type = "/icedock/usbl is geometry_msgs/msg/PoseWithCovarianceStamped, expected"
    assert f"{bad}:4:3: {usbl_type}" in res.stderr


def test_a_bag_with_nothing_to_replay_is_refused_and_nothing_written(logged, tmp_path):
    """An audit: a bag whose IMU topic had no message, or that ended within the rest, replayed
    with exit 0 to empty results (a log is refused alike)."""
    from icedock.app.ros_bag import write_bag

    out, _ = logged
    log = sensor_log.read_log(out / "run.mcap")
    samples = [e for e in log.events if not isinstance(e, sensor_log.Step)]
    cases = {
        "no_imu": ([e for e in samples if not isinstance(e, ImuSample)], "has no message in"),
        "in_the_rest": (
            [e for e in samples if e.t_arrival < log.setup.rest_s - 1.0],
            "before the estimate begins at the end of the setup's 4 s rest",
        ),
    }
    for name, (events, message) in cases.items():
        topics = write_bag(dataclasses.replace(log, events=events), tmp_path / name, "mcap")
        res = icedock(
            "replay", tmp_path / name, "--topics", topics, "--out", tmp_path / f"o_{name}"
        )
        assert res.returncode == 2 and message in res.stderr, (name, res.stderr)
        assert "Traceback" not in res.stderr and not (tmp_path / f"o_{name}").exists()
    # a bag given without its topic map: said so, not "cannot read: Is a directory"
    res = icedock("replay", tmp_path / "no_imu", "--out", tmp_path / "o")
    assert res.returncode == 2 and "a ROS 2 bag is read with --topics TOPIC_MAP" in res.stderr


def _rep103(v, frame: str) -> np.ndarray:
    """``v`` (icedock's NED or FRD axes) in ``frame``: ENU is (east, north, up), FLU is
    (forward, left, up), REP 103's; NED and FRD are icedock's own."""
    x, y, z = v
    return np.array(
        {"ned": (x, y, z), "frd": (x, y, z), "enu": (y, x, -z), "flu": (x, -y, -z)}[frame]
    )


@pytest.mark.parametrize(
    "body, nav", [("frd", "ned"), ("flu", "enu"), ("flu", "ned"), ("frd", "enu")]
)
def test_a_bag_in_any_frames_replays_to_the_logs_heading_error_and_nees(
    logged, tmp_path, body, nav
):
    """The log written as a bag with its body in FRD or FLU and its navigation frame in NED or
    ENU: the bag holds REP 103's axes, and read back through its topic map it replays to the
    log's estimate, truth, heading error and NEES, whatever the frames."""
    from icedock.app.ros_bag import read_bag, typestore, write_bag
    from rosbags.highlevel import AnyReader
    from scipy.spatial.transform import Rotation

    out, _ = logged
    log = sensor_log.read_log(out / "run.mcap")
    topics = write_bag(log, tmp_path / "bag", body_frame=body, nav_frame=nav)
    assert f"body_frame: {body}\nnav_frame: {nav}\n" in topics.read_text()
    # the first of each: a body vector is the same world vector in the bag's frames as in the log's
    truth = next(e.truth for e in log.events if isinstance(e, sensor_log.Step) and e.truth)
    imu = next(e for e in log.events if isinstance(e, ImuSample))
    fix = next(e for e in log.events if isinstance(e, UsblSample))
    with AnyReader([tmp_path / "bag"], default_typestore=typestore()) as reader:
        first = {}
        for conn, _, raw in reader.messages():
            first.setdefault(conn.topic, reader.deserialize(raw, conn.msgtype))
    odom = first["/icedock/truth"]
    q = odom.pose.pose.orientation
    c_bag, c_b_n = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix(), np.array(truth["c_b_n"])
    for u in np.eye(3):
        assert c_bag @ _rep103(u, body) == pytest.approx(_rep103(c_b_n @ u, nav), abs=1e-12)
    p, v = odom.pose.pose.position, odom.twist.twist.linear  # the twist in the body frame
    assert [p.x, p.y, p.z] == pytest.approx(_rep103(truth["position"], nav), abs=1e-12)
    v_b = c_b_n.T @ np.array(truth["velocity_n"])
    assert [v.x, v.y, v.z] == pytest.approx(_rep103(v_b, body), abs=1e-12)
    w = first["/icedock/imu"].angular_velocity
    assert [w.x, w.y, w.z] == pytest.approx(_rep103(imu.gyro, body), abs=1e-12)
    at = first["/icedock/usbl"].pose.pose.position
    assert [at.x, at.y] == pytest.approx(_rep103([*fix.position, 0.0], nav)[:2], abs=1e-12)

    from_bag, from_log = replay(read_bag(tmp_path / "bag", topics)), replay(log)
    assert np.max(np.abs(from_bag.position - from_log.position)) < 1e-6  # m, ROS's ns stamps
    np.testing.assert_allclose(from_bag.truth_position, from_log.truth_position, atol=1e-12)
    np.testing.assert_allclose(from_bag.truth_heading, from_log.truth_heading, atol=1e-12)
    np.testing.assert_allclose(from_bag.nees, from_log.nees, rtol=1e-6)  # the estimate's ns
    bag_m, log_m = from_bag.metrics(), from_log.metrics()
    assert bag_m["heading_deg"] == pytest.approx(log_m["heading_deg"], abs=1e-4)
    assert bag_m["nees_mean"] == pytest.approx(log_m["nees_mean"], abs=1e-3)
    assert bag_m["usbl_fixes"] == pytest.approx(log_m["usbl_fixes"], abs=1e-4)


def test_a_bag_is_checked_for_its_frames_its_truth_and_unknown_covariances(logged, tmp_path):
    """An audit: an FLU bag declared FRD replayed to 8.5 m without a word; a NaN or repeated
    truth message made NaN figures or a step counted twice; a message rosbags could read but
    icedock not gave no topic; a DVL covariance of zeros (ROS: unknown) lost every ping
    silently."""
    from icedock.app.ros_bag import read_bag, write_bag

    log = sensor_log.read_log(logged[0] / "run.mcap")
    steps = [i for i, e in enumerate(log.events) if isinstance(e, sensor_log.Step)]

    def bag(name: str, events=None, **frames) -> Path:
        return write_bag(dataclasses.replace(log, events=events or log.events), tmp_path / name,
                         "mcap", **frames)  # fmt: skip

    flu = bag("flu", body_frame="flu")
    lie = flu.with_name("lie.yaml")
    lie.write_text(flu.read_text().replace("body_frame: flu", "body_frame: frd"))
    with pytest.raises(InputError, match=r"reads \+9\.\d\d m/s² along the body's z.*body_frame"):
        read_bag(tmp_path / "flu", lie)
    nan_truth = list(log.events)
    k = steps[100]
    truth = dict(nan_truth[k].truth, position=[float("nan"), 0.0, 1.0])
    nan_truth[k] = dataclasses.replace(nan_truth[k], truth=truth)
    with pytest.raises(InputError, match=r"/icedock/truth \(truth\), message 101 .*not a finite"):
        read_bag(tmp_path / "nan", bag("nan", nan_truth))
    repeated = list(log.events)
    repeated.insert(steps[200] + 1, repeated[steps[200]])
    with pytest.raises(InputError, match="not after the last truth's"):
        read_bag(tmp_path / "rep", bag("rep", repeated))
    unknown = [
        dataclasses.replace(e, sigma=0.0) if type(e).__name__ == "DvlSample" else e
        for e in log.events
    ]
    topics = bag("zero", unknown)
    res = icedock("replay", tmp_path / "zero", "--topics", topics, "--out", tmp_path / "z")
    assert res.returncode == 0 and "DVL/water-track messages have a covariance ROS reads as" in (
        res.stderr
    )
    # said once by eval-localization, not again by each of its workers' reads
    table = icedock("eval-localization", tmp_path / "zero", "--topics", topics, "--workers", 2,
                    "--out", tmp_path / "t")  # fmt: skip
    assert table.returncode == 0 and table.stderr.count("reads as unknown") == 1, table.stderr
    dvl = json.loads((tmp_path / "z" / "metrics.json").read_text())["sensors"]["dvl"]
    # no ping fused: those with lock after the rest are invalid, the rest as before
    clean = replay(log).sensors["dvl"]
    assert (
        dvl["fused_by_estimator"] == 0 and dvl["rejected"]["invalid"] >= clean["fused_by_estimator"]
    )
    topics.write_text(topics.read_text() + "velocity_sigma_mps: 0.01\n")
    fused = replay(read_bag(tmp_path / "zero", topics)).sensors["dvl"]
    assert fused["fused_by_estimator"] == clean["fused_by_estimator"]  # at 0.01 m/s, as logged


def _shifted(e, dt: float):
    """A log event ``dt`` s later on the recorder's clock."""
    if isinstance(e, sensor_log.Step):
        truth = e.truth and dict(e.truth, t=e.truth["t"] + dt)
        return dataclasses.replace(e, t=e.t + dt, truth=truth)
    return dataclasses.replace(e, t_valid=e.t_valid + dt, t_arrival=e.t_arrival + dt)


def test_a_bag_on_wall_clock_time_replays_from_its_own_start(logged, tmp_path):
    """An audit: stamps of a recorder's clock (1.7e9 s) replayed to "mean inf m" with exit 0,
    the filter started at t = 0 whatever the bag's clock, and a rest that ended before the
    first sample predicted over the gap (2.5 km at 100 s)."""
    from icedock.app.ros_bag import read_bag, write_bag

    log = sensor_log.read_log(logged[0] / "run.mcap")
    wall = 1.7e9
    moved = dataclasses.replace(log, events=[_shifted(e, wall) for e in log.events])
    topics = write_bag(moved, tmp_path / "bag")
    setup = topics.with_name("bag.setup.json")
    res = icedock("replay", tmp_path / "bag", "--topics", topics, "--out", tmp_path / "r")
    assert res.returncode == 2 and f"{setup}:1:1: rest_s 4 s ends before the bag's first IMU" in (
        res.stderr
    )
    data = json.loads(setup.read_text())
    setup.write_text(json.dumps(dict(data, rest_s=wall + data["rest_s"])))  # on the bag's clock
    at_rest = replay(read_bag(tmp_path / "bag", topics))
    # the same estimate as the log's, to what ns stamps at 1.7e9 s keep (float64: 0.24 µs)
    assert np.max(np.abs(at_rest.position - replay(log).position)) < 1e-5
    setup.write_text(json.dumps(dict(data, rest_s=0.0)))  # no rest: from the first IMU sample
    moving = replay(read_bag(tmp_path / "bag", topics))
    assert moving.t[0] >= wall and np.all(np.isfinite(moving.position))
    # no alignment in the dock, yet the start's prior and the aiding hold it to the funnel
    assert moving.metrics()["truth"]["max"] < 0.5  # DIVERGENCE_M: half the funnel's mouth


def test_streams_a_bag_loses_are_said_and_its_frames_checked_past_a_nan(logged, tmp_path):
    """An audit: an IMU 2 ms ahead of the recorder lost every sample as 'future' with exit 0
    and no word; a USBL covariance of zeros (ROS: unknown) lost every fix; one NaN sample
    switched the frame check off; an ENU bag without fix depths was read as NED silently."""
    from icedock.app.ros_bag import read_bag, write_bag

    log = sensor_log.read_log(logged[0] / "run.mcap")

    def bag(name: str, events, **frames) -> Path:
        return write_bag(dataclasses.replace(log, events=events), tmp_path / name, **frames)

    ahead = [dataclasses.replace(e, t_valid=e.t_valid + 0.002) if isinstance(e, ImuSample) else e
             for e in log.events]  # fmt: skip
    topics = bag("ahead", ahead)
    res = icedock("replay", tmp_path / "ahead", "--topics", topics, "--out", tmp_path / "a")
    assert res.returncode == 0, res.stderr
    n = sum(isinstance(e, ImuSample) for e in log.events)
    assert f"{n} of the {n} imu samples were rejected as future, stamped after" in res.stderr
    unknown = [dataclasses.replace(e, covariance=np.zeros((2, 2))) if isinstance(e, UsblSample)
               else e for e in log.events]  # fmt: skip
    topics = bag("unknown", unknown)
    res = icedock("replay", tmp_path / "unknown", "--topics", topics, "--out", tmp_path / "u")
    fixes = sum(isinstance(e, UsblSample) for e in log.events)
    assert f"{fixes} USBL messages have a covariance ROS reads as unknown" in res.stderr
    topics.write_text(topics.read_text() + "position_sigma_m: 0.3\n")
    usbl = replay(read_bag(tmp_path / "unknown", topics)).sensors["usbl"]
    assert usbl["fused_by_estimator"] == replay(log).sensors["usbl"]["fused_by_estimator"]
    # an FLU/ENU bag: one NaN specific force, and the fixes' depths lost (2-D fixes)
    k = next(i for i, e in enumerate(log.events) if isinstance(e, ImuSample))
    nan = list(log.events)
    nan[k] = dataclasses.replace(nan[k], accel=np.array([np.nan, 0.0, 0.0]))
    topics = bag("flu", nan, body_frame="flu", nav_frame="enu")  # its fixes' z are 0
    checks = {
        "imu": ("body_frame: flu", "body_frame: frd", r"the IMU reads \+9\.8"),
        "truth": ("nav_frame: enu", "nav_frame: ned", "the truth's median z"),
    }
    for entry, (right, wrong, why) in checks.items():
        lie = topics.with_name(f"{entry}.yaml")
        lie.write_text(topics.read_text().replace(right, wrong))
        with pytest.raises(InputError, match=why):
            read_bag(tmp_path / "flu", lie)
