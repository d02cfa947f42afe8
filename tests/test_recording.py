"""Recordings read back with Rerun itself: every documented entity path, plausible values,
images at the configured rate, files Rerun verifies after an error, and ``icedock view --web``."""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import cv2
import numpy as np
import pytest
from icedock.app.recording import free_port, read_chunks, rerun_command
from icedock.estimation.config import UsblConfig

HERE = Path(__file__).parent
ROOT = HERE.parent
DOCK = HERE / "missions" / "dock_from_front.yaml"
RERUN = rerun_command()


def icedock(*args, timeout=600):
    return subprocess.run(
        [sys.executable, "-m", "icedock", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def series(chunks, entity: str, component: str = "Scalars:scalars"):
    """(times in s, rows) of one component, in time order."""
    times, rows = [], []
    for batch in chunks[entity]:
        if component not in batch.schema.names or "sim_time" not in batch.schema.names:
            continue
        times += [t.value / 1e9 for t in batch.column("sim_time")]
        rows += batch.column(component).to_pylist()
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], [rows[i] for i in order]


def verify(rrd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*RERUN, "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120
    )


@contextlib.contextmanager
def served(rrd: Path, env: dict[str, str] | None = None):
    """``icedock view RRD --web`` on a free port, up once its page answers; (port, HTTP status,
    the page's start) while it runs, then SIGTERM."""
    port = free_port()
    viewer = subprocess.Popen(
        [sys.executable, "-m", "icedock", "view", str(rrd), "--web", "--port", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline, status, body = time.monotonic() + 60, None, ""
        while time.monotonic() < deadline and status is None:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2) as page:
                    status, body = page.status, page.read(2000).decode("utf-8", "replace")
            except OSError:
                assert viewer.poll() is None, viewer.communicate()[1]
                time.sleep(0.3)
        yield port, status, body
    finally:
        viewer.terminate()
        viewer.wait(timeout=30)


def rendered(tmp_path: Path, *options) -> tuple[dict, dict]:
    """A short rendered stretch of the docking from the front (it times out on purpose):
    its summary and its recording's chunks."""
    rrd, summary = tmp_path / "r.rrd", tmp_path / "s.json"
    res = icedock(
        "run",
        DOCK,
        "--seed",
        2,
        "--camera",
        "render",
        "--record",
        rrd,
        "--summary",
        summary,
        *options,
    )
    assert res.returncode == 1, res.stderr
    return json.loads(summary.read_text()), read_chunks(rrd)


@pytest.fixture(scope="module")
def docking(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec")
    res = icedock(
        "run",
        DOCK,
        "--seed",
        1,
        "--record",
        out / "r.rrd",
        "--summary",
        out / "s.json",
        "--max-sim-time",
        200,
    )
    assert res.returncode == 0, res.stderr
    return json.loads((out / "s.json").read_text()), read_chunks(out / "r.rrd"), out / "r.rrd"


def documented_paths() -> list[str]:
    """The entity paths in docs/recording.md's table (`<name>` stands for one path element)."""
    table = (
        (ROOT / "docs" / "recording.md")
        .read_text()
        .split("## Entity paths", 1)[1]
        .split("\n## ", 1)[0]
    )
    paths = []
    for line in table.splitlines():
        if line.startswith("| `"):
            first = line.split("|")[1]
            paths += re.findall(r"`([^`]+)`", first)
    expanded = []
    for p in paths:  # `…/east_m` continues the previous path's parent
        expanded.append(expanded[-1].rsplit("/", 1)[0] + p[1:] if p.startswith("…") else p)
    return expanded


def test_every_documented_entity_path_is_in_a_docking_recording(docking):
    _, chunks, _ = docking
    paths = documented_paths()
    assert len(paths) > 30
    recorded = set(chunks)
    image_only = {
        "world/vehicle/truth/camera/image"
    }  # present here as the Pinhole; the JPEGs in rendered mode
    # a lake's bottom is in lake recordings (test_lake_world.py reads one back), not the basin's
    lake_only = {"world/lake_bottom", "world/ice/boxes"}
    for p in paths:
        if p in lake_only:
            continue
        pattern = re.compile(
            "^/"
            + re.sub(r"<[^>]+>", "[^/]+", re.escape(p).replace(r"\<", "<").replace(r"\>", ">"))
            + "$"
        )
        assert any(pattern.match(e) for e in recorded), p
        assert p in image_only or any(
            sum(b.num_rows for b in chunks[e]) > 0 for e in recorded if pattern.match(e)
        ), p


def test_everything_is_on_the_sim_time_timeline_alone(docking):
    """docs/recording.md says so; an audit found Rerun's wall-clock log_time on the log, the
    DVL, the camera and the USBL too (and two recordings of one run differing by it)."""
    _, chunks, _ = docking
    timelines = {n for batches in chunks.values() for b in batches for n in b.schema.names}
    assert {"log_time", "log_tick"}.isdisjoint(timelines) and "sim_time" in timelines


def test_repeated_rejections_are_logged_at_most_once_a_second(tmp_path):
    """docs/recording.md; an audit found every χ² rejection logged (156 camera lines in 15 s
    with the tags' positions told 0.3 m wrong), only the refusals before an innovation held
    back.  The summary counts every one."""
    faults = tmp_path / "f.yaml"
    faults.write_text(
        "- {type: tag_calibration_error, position_m: 0.3, angle_deg: 5.0, ids: all}\n"
    )
    rrd, out = tmp_path / "r.rrd", tmp_path / "s.json"
    icedock(
        "run", DOCK, "--faults", faults, "--max-sim-time", 25, "--record", rrd, "--summary", out
    )
    summary, chunks = json.loads(out.read_text()), read_chunks(rrd)
    times, log = series(chunks, "/log", "TextLog:text")
    logged: dict[tuple[str, str], list[float]] = {}
    for t, (line,) in zip(times, log):
        found = re.match(r"(\w+) sample of t=[-\d.]+ s rejected: (\w+)", line)
        if found:
            logged.setdefault(found.groups(), []).append(t)
    camera = summary["sensors"]["camera"]["rejected"]
    assert camera.get("chi2", 0) > len(logged.get(("camera", "chi2"), [])) > 0
    for key, at in logged.items():
        assert np.all(np.diff(at) >= 1.0 - 1e-9), (key, at)


def test_the_blueprint_travels_with_the_recording(docking):
    _, _, rrd = docking
    from rerun.chunk import RrdReader

    reader = RrdReader(rrd)
    (store,) = reader.blueprints()
    names, origins = [], []
    for chunk in reader.store(store=store).stream().to_chunks():
        batch = chunk.to_record_batch()
        for column in batch.schema.names:
            if column.endswith("ViewBlueprint:display_name"):
                names += [v[0] for v in batch.column(column).to_pylist()]
            if column.endswith("ViewBlueprint:space_origin"):
                origins += [v[0] for v in batch.column(column).to_pylist()]
    for view in (
        "World (NED)",
        "Camera",
        "Docking-condition scores",
        "Position error ± 3σ (truth − estimate)",
        "Tree",
        "Log",
    ):
        assert view in names, view
    assert {"world", "world/vehicle/truth/camera/image", "docking", "tree", "log"} <= set(origins)


def test_the_estimate_trajectory_ends_within_the_final_error_of_the_truth(docking):
    s, chunks, _ = docking
    _, truth = series(chunks, "/world/vehicle/truth", "Transform3D:translation")
    _, est = series(chunks, "/world/vehicle/estimate", "Transform3D:translation")
    final = np.linalg.norm(np.subtract(truth[-1], est[-1]))
    # the summary's final error is taken at the last 50 Hz step, the recording's at the last tick
    # (≤ 0.1 s before): the error cannot change faster than the vehicle moves, ≤ 0.02 m/s docked
    assert final == pytest.approx(
        s["localization"]["position_error_m"]["final"], abs=0.1 * 0.02 + 1e-3
    )
    # the trajectory chunks join up into the path the poses trace
    _, path = series(chunks, "/world/vehicle/truth_path/0", "LineStrips3D:strips")
    assert np.allclose(path[-1][0][0], truth[0], atol=1e-9)
    # and the per-axis error series is the difference of the two, inside its own 3σ mostly
    _, north = series(chunks, "/errors/position/north_m")
    north = np.array([r for r in north])
    assert (
        north.shape[1] == 3 and np.all(north[:, 1] > 0) and np.allclose(north[:, 2], -north[:, 1])
    )
    assert np.mean(np.abs(north[:, 0]) <= north[:, 1]) > 0.9


def test_scores_stay_in_the_unit_interval_and_the_stages_are_logged(docking):
    s, chunks, _ = docking
    scores = [e for e in chunks if e.startswith("/docking/score_")]
    assert {"/docking/score_MarkerVisibility", "/docking/score_Glideslope"} <= set(scores)
    for e in scores:
        _, rows = series(chunks, e)
        values = np.array(rows).ravel()
        assert len(values) > 100 and np.all((values >= 0.0) & (values <= 1.0)), e
    when, conditions = series(chunks, "/docking/conditions")
    total, needed = np.array(conditions).T
    assert np.all(total >= needed)  # the run docked without a score abort
    # a score is plotted when its checker scores: the glideslope only under DockingConditions
    # (the finishing stage checks the markers alone), never the entry's old value meanwhile
    glideslope_times, _ = series(chunks, "/docking/score_Glideslope")
    markers_times, _ = series(chunks, "/docking/score_MarkerVisibility")
    assert set(glideslope_times) < set(markers_times) == set(when)
    stages = [e["docking_state"] for e in s["events"] if "docking_state" in e]
    _, logged = series(chunks, "/docking/state", "TextLog:text")
    assert [t[0] for t in logged] == stages
    _, log = series(chunks, "/log", "TextLog:text")
    assert any("docking: FINISHING" in t[0] for t in log)
    _, forces = series(chunks, "/metrics/switch_force_n")
    assert max(f[0] for f in forces) > 2.0  # the switch closed at the end
    _, trees = series(chunks, "/tree", "TextDocument:text")
    assert "FinishDocking [✓]" in trees[-1][0]  # the last tree shows what the final tick returned
    # each node drawn as what it is (py_trees drew icedock's controls as leaves: an audit)
    lines = [line.strip() for line in trees[-1][0].splitlines()]
    assert any(line.startswith("[-] ReactiveSequence") for line in lines)
    assert any(line.startswith("[-] DockingConditions") for line in lines)
    assert any(line.startswith("--> FinishDocking") for line in lines)


def test_the_pressure_offset_state_is_drawn_within_its_own_band(docking):
    """A state's ±3σ is about the state (an error's about zero)."""
    _, chunks, _ = docking
    _, rows = series(chunks, "/depth/pressure_offset_pa")
    value, upper, lower = np.array(rows).T
    assert np.all(upper > value) and np.allclose(upper - value, value - lower)


def test_the_held_usbl_correction_decays_with_the_blend_time_constant(docking):
    s, chunks, _ = docking
    times, rows = series(chunks, "/metrics/held_correction_m")
    held = np.array(rows).ravel()
    assert np.all(held >= 0.0) and held.max() > 0.0
    # between fixes the held offset only decays, by exp(−Δt/τ) per tick; each accepted fix adds
    # its correction, so it breaks the decay of at most one tick (fixes are ~1 s apart, ticks
    # 0.1 s), and of exactly one unless nothing was held before it.  A consensus fix, which
    # corrects a filter gone wrong, is not blended; it follows rejections, and none are here.
    tau = UsblConfig().blend_time_constant
    before, after = held[:-1], held[1:]
    decayed = np.isclose(after, before * np.exp(-np.diff(times) / tau), rtol=1e-6, atol=0.0)
    breaks = int(np.sum((before > 0.0) & ~decayed))
    usbl = s["sensors"]["usbl"]
    fixes = usbl["fused_by_estimator"]
    assert fixes > 10 and usbl["rejected"] == {}
    assert fixes - int(np.sum(before == 0.0)) <= breaks <= fixes


def test_nis_series_carry_their_chi2_bound(docking):
    _, chunks, _ = docking
    for sensor, dof in (("pressure", 1), ("dvl", 3), ("water_track", 3), ("usbl", 2)):
        _, rows = series(chunks, f"/nis/{sensor}")
        rows = np.array(rows)
        from scipy.stats import chi2

        assert np.allclose(rows[:, 1], chi2.ppf(0.99, dof)), sensor
        # a consistent filter: about 1 % above the 99 % quantile; allow a generous 10 %
        assert np.mean(rows[:, 0] > rows[:, 1]) < 0.10, sensor


def test_rendered_images_match_the_camera_frames_at_the_configured_rate(tmp_path):
    s, chunks = rendered(tmp_path, "--image-rate", 2.5, "--image-quality", 60, "--max-sim-time", 12)
    frames = s["sensors"]["camera"]["samples"]
    _, blobs = series(chunks, "/world/vehicle/truth/camera/image", "EncodedImage:blob")
    _, kinds = series(chunks, "/world/vehicle/truth/camera/image", "EncodedImage:media_type")
    assert len(blobs) == math.ceil(frames / 4)  # every 4th frame: 10 Hz / 2.5 Hz
    assert {k[0] for k in kinds} == {"image/jpeg"}
    image = cv2.imdecode(np.array(blobs[len(blobs) // 2][0], np.uint8), cv2.IMREAD_COLOR)
    assert image.shape == (480, 640, 3) and image.std() > 5.0  # a real frame, not a blank
    _, detections = series(
        chunks, "/world/vehicle/truth/camera/image/detections", "LineStrips2D:strips"
    )
    assert len(detections) == len(blobs) and any(len(d) for d in detections)


def test_a_run_ended_by_an_exception_leaves_a_recording_rerun_verifies(tmp_path):
    res = icedock(
        "run",
        HERE / "missions" / "bad_value_at_run_time.yaml",
        "--summary",
        tmp_path / "s.json",
        "--record",
        tmp_path / "r.rrd",
    )
    assert res.returncode == 3
    assert json.loads((tmp_path / "s.json").read_text())["outcome"] == "error"
    check = verify(tmp_path / "r.rrd")
    assert check.returncode == 0, check.stderr
    _, log = series(read_chunks(tmp_path / "r.rrd"), "/log", "TextLog:text")
    assert log[-1][0].endswith(": a node raised (the summary's errors)")


def test_a_recording_says_how_the_run_ended(tmp_path):
    """A run stopped by its time limit says so last in its log, at the time it stopped."""
    mission = tmp_path / "hold.yaml"
    mission.write_text("main: M\ntrees:\n  M:\n    HoldPosition: {duration_s: 600}\n")
    res = icedock("run", mission, "--max-sim-time", "3", "--record", tmp_path / "r.rrd")
    assert res.returncode == 1
    times, log = series(read_chunks(tmp_path / "r.rrd"), "/log", "TextLog:text")
    assert log[-1][0].startswith("run ended at 3.0 s: the time limit") and times[-1] >= 3.0


def test_another_run_is_another_recording_for_rerun(tmp_path):
    """An audit: a nominal and a faulted run of one mission and seed had one recording id, and
    a viewer given both merged them into one run.  The same run again keeps its id."""
    from icedock.app.runtime import Run, RunOptions
    from rerun.chunk import RrdReader

    mission, faults = tmp_path / "hold.yaml", tmp_path / "f.yaml"
    mission.write_text("main: M\ntrees:\n  M:\n    HoldPosition: {duration_s: 600}\n")
    faults.write_text("- {type: usbl_dropout, start_s: 0.0}\n")
    ids = []
    for i, given in enumerate((None, faults, None)):
        rrd = tmp_path / f"{i}.rrd"
        Run(RunOptions(mission=mission, faults=given, max_sim_time=0.5, record=rrd)).execute()
        (entry,) = RrdReader(rrd).recordings()
        ids.append(entry.recording_id)
    assert ids[0] != ids[1] and ids[0] == ids[2] and ids[0].startswith("hold-seed0-")


def test_a_checker_named_with_a_slash_or_spaces_has_one_entity(tmp_path):
    """An audit: a Glideslope named "cone 1/left [x]" drew its cone at a nested path, Rerun
    warning on stderr; its entity takes the name as the score entry does."""
    mission, rrd = tmp_path / "m.yaml", tmp_path / "r.rrd"
    mission.write_text(
        "scenario: basin:front\nmain: M\ntrees:\n  M:\n    DockingConditions:\n"
        "      - Glideslope: {name: 'cone 1/left [x]'}\n"
    )
    res = icedock("run", mission, "--max-sim-time", 0.5, "--record", rrd)
    cones = [e for e in read_chunks(rrd) if e.startswith("/world/docking/glideslope/")]
    assert cones == ["/world/docking/glideslope/cone_1_left__x_"], res.stderr


def test_a_recording_of_a_false_claim_ends_saying_so(tmp_path):
    """The tree succeeds on a claim the simulator refutes: the run fails, and the recording's
    last line must not say the tree succeeded and leave it there."""
    rrd = tmp_path / "r.rrd"
    res = icedock(
        "run", HERE / "missions" / "false_claim.yaml", "--max-sim-time", "60", "--record", rrd
    )
    assert res.returncode == 1, res.stderr
    _, log = series(read_chunks(rrd), "/log", "TextLog:text")
    assert log[-1][0].endswith(
        ": the tree claimed docked, the simulator saw no dock (a false claim: the run fails)"
    )


def test_icedock_view_web_serves_the_viewer_and_stops(docking):
    _, _, rrd = docking
    with served(rrd) as (_, status, body):
        assert status == 200 and "<html" in body.lower()


def test_view_web_on_a_port_in_use_is_bad_input(docking):
    """The viewer would print a panic and exit 1, a failed mission's code."""
    _, _, rrd = docking
    with contextlib.closing(socket.socket()) as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        res = icedock("view", rrd, "--web", "--port", port)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"error: --port {port}: cannot serve on it: Address already in use" in res.stderr


@pytest.mark.parametrize("web", [False, True])
def test_the_viewer_listens_on_this_machine_only(docking, monkeypatch, web):
    """Rerun's servers bind every interface by default; a recording is nobody else's."""
    from click.testing import CliRunner
    from icedock.app.cli import main

    _, _, rrd = docking

    started = []

    def execve(path, argv, env):  # the viewer the command would become
        started.append(argv)
        raise SystemExit(0)

    monkeypatch.setattr(os, "execve", execve)
    monkeypatch.setenv("DISPLAY", ":0")  # the native viewer's, which it would open
    res = CliRunner().invoke(main, ["view", str(rrd), *(["--web"] if web else [])])
    [argv] = started
    assert res.exit_code == 0 and argv.count("--bind") == 1
    assert argv[argv.index("--bind") + 1] == "127.0.0.1"


def test_view_refuses_a_file_that_is_not_a_recording(tmp_path):
    bogus = tmp_path / "x.rrd"
    bogus.write_text("not a recording")
    res = icedock("view", bogus)
    assert (
        res.returncode == 2
        and "not a Rerun recording" in res.stderr
        and "Traceback" not in res.stderr
    )


@pytest.mark.parametrize(
    "cut, env, args, message",
    [
        # an audit: Rerun's magic bytes, then junk: the viewer served an empty page, exit 0
        ("junk", {"DISPLAY": ":0"}, [], "not a readable Rerun recording: Invalid encoding"),
        # ... and exit 1 (a failed mission's) after winit's panic, for want of a display
        (None, {"DISPLAY": "", "WAYLAND_DISPLAY": ""}, [], "no display"),
        (None, {"DISPLAY": ":0"}, ["--port", "9091"], "--port: the web viewer's port"),
    ],
)
def test_view_refuses_what_the_viewer_cannot_show(docking, tmp_path, cut, env, args, message):
    _, _, rrd = docking
    target = rrd
    if cut == "junk":
        target = tmp_path / "junk.rrd"
        target.write_bytes(rrd.read_bytes()[:4] + np.random.default_rng(0).bytes(5000))
    res = subprocess.run(
        [sys.executable, "-m", "icedock", "view", str(target), *args],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, **env},
    )
    assert res.returncode == 2 and message in res.stderr and "Traceback" not in res.stderr


def test_view_takes_the_recording_of_a_killed_run(tmp_path, monkeypatch):
    """SIGKILL leaves no footer; Rerun reads such a file whole, and the viewer shows it."""
    from click.testing import CliRunner
    from icedock.app.cli import main

    rrd, mission = tmp_path / "killed.rrd", tmp_path / "hold.yaml"
    mission.write_text("main: M\ntrees:\n  M:\n    HoldPosition: {duration_s: 3000}\n")
    run = subprocess.Popen(
        [sys.executable, "-m", "icedock", "run", str(mission), "--record", str(rrd)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while (not rrd.exists() or rrd.stat().st_size < 100_000) and time.monotonic() < deadline:
        time.sleep(0.5)
    run.kill()
    run.wait()
    assert b"RRF2FOOT" not in rrd.read_bytes()[-64:]  # no footer: cut off as the run died

    def execve(path, argv, env):  # the viewer the command would become
        raise SystemExit(0)

    monkeypatch.setattr(os, "execve", execve)
    monkeypatch.setenv("DISPLAY", ":0")
    res = CliRunner().invoke(main, ["view", str(rrd)])
    assert res.exit_code == 0 and res.stderr == ""


def test_connect_streams_the_same_run_to_a_listening_server(tmp_path):
    port = free_port()
    saved = tmp_path / "live.rrd"
    server = subprocess.Popen(
        [*RERUN, "--serve-grpc", "--port", str(port), "--bind", "127.0.0.1", "--save", str(saved)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            res = icedock(
                "run",
                DOCK,
                "--seed",
                1,
                "--max-sim-time",
                5,
                "--connect",
                url,
                "--record",
                tmp_path / "r.rrd",
            )
            if "nothing listens" not in res.stderr:
                break
            time.sleep(0.5)
        assert res.returncode == 1, res.stderr  # timeout at 5 s
        time.sleep(2.0)
    finally:
        server.terminate()
        server.wait(timeout=30)
    live, file = read_chunks(saved), read_chunks(tmp_path / "r.rrd")
    for entity in ("/world/vehicle/truth", "/errors/position/north_m", "/tree"):
        assert sum(b.num_rows for b in live[entity]) == sum(b.num_rows for b in file[entity]) > 0, (
            entity
        )


def test_connect_to_nothing_is_refused_before_the_run(tmp_path):
    res = icedock(
        "run",
        DOCK,
        "--connect",
        f"rerun+http://127.0.0.1:{free_port()}/proxy",
        "--summary",
        tmp_path / "s.json",
    )
    assert (
        res.returncode == 2
        and "nothing listens" in res.stderr
        and not (tmp_path / "s.json").exists()
    )
    # urllib raises on the last three (an audit: a traceback, exit 3)
    for url in (
        "localhost:9876",
        "rerun+http://127.0.0.1:99999/proxy",
        "rerun+http://127.0.0.1:abc/proxy",
        "rerun+http://[::1:bad/proxy",
    ):
        res = icedock("run", DOCK, "--connect", url)
        assert res.returncode == 2 and "not a Rerun gRPC URL" in res.stderr, (url, res.stderr)


def test_rerun_processes_icedock_starts_run_with_analytics_off_and_leave_the_user_config_alone(
    tmp_path, docking
):
    from icedock.app.recording import rerun_environment

    env = rerun_environment({"FORCE_RERUN_ANALYTICS": "1", "PATH": "/bin"})
    assert (
        env["CI"] == "1"
        and env["TELEMETRY_ENABLED"] == "false"
        and "FORCE_RERUN_ANALYTICS" not in env
    )
    assert env["PATH"] == "/bin"
    # a viewer started by icedock view under a fresh HOME writes nothing to the user's Rerun
    # configuration (without these variables it writes analytics.json there at start)
    _, _, rrd = docking
    home = tmp_path / "home"
    home.mkdir()
    with served(rrd, env={"HOME": str(home), "PATH": "/usr/bin:/bin"}) as (port, status, _):
        assert status == 200
    assert not (home / ".config" / "rerun" / "analytics.json").exists()
    time.sleep(0.5)
    stray = subprocess.run(
        ["pgrep", "-f", f"web-viewer-port {port}"], capture_output=True, text=True
    )
    assert stray.stdout.strip() == "", "icedock view left its viewer running after SIGTERM"


def test_no_images_keeps_the_detections_and_drops_the_frames(tmp_path):
    s, chunks = rendered(tmp_path, "--no-images", "--max-sim-time", 3)
    frames = s["sensors"]["camera"]["samples"]
    _, blobs = series(chunks, "/world/vehicle/truth/camera/image", "EncodedImage:blob")
    _, detections = series(
        chunks, "/world/vehicle/truth/camera/image/detections", "LineStrips2D:strips"
    )
    assert blobs == [] and len(detections) == math.ceil(frames / 2)


def test_the_world_is_recorded_from_the_start_and_every_fix_is_drawn(tmp_path):
    """An audit: in a run from the dock, truth, the thrusters and the switch force began 4.1 s
    in, when the estimator had aligned (the camera's detections and the DVL beams from 0.1 s
    had no true pose under them), and the fixes that arrived during the rest were not drawn."""
    mission = tmp_path / "hold.yaml"
    mission.write_text("main: M\ntrees:\n  M:\n    HoldPosition: {duration_s: 600}\n")
    rrd, summary = tmp_path / "r.rrd", tmp_path / "s.json"
    res = icedock(
        "run",
        mission,
        "--scenario",
        "basin:docked",
        "--max-sim-time",
        8,
        "--record",
        rrd,
        "--summary",
        summary,
    )
    assert res.returncode == 1, res.stderr  # the time limit, on purpose
    chunks = read_chunks(rrd)
    truth_t, _ = series(chunks, "/world/vehicle/truth", "Transform3D:translation")
    estimate_t, _ = series(chunks, "/world/vehicle/estimate", "Transform3D:translation")
    assert truth_t[0] == pytest.approx(0.1)  # the first tick's
    assert estimate_t[0] > 3.0  # the estimate only once the rest's alignment is done
    for entity in ("/metrics/switch_force_n", "/control/thrusters"):
        assert series(chunks, entity)[0][0] == pytest.approx(0.1), entity
    fixes, _ = series(chunks, "/world/vehicle/usbl/measured", "Points3D:positions")
    received = json.loads(summary.read_text())["sensors"]["usbl"]["fixes_received"]
    assert len(fixes) == received and fixes[0] < estimate_t[0]


def test_a_recording_rerun_cannot_finish_is_an_output_error(tmp_path):
    """An audit: a disk that filled under --record was said on stderr by Rerun's own thread
    only; the run exited 1 with output_errors [] and a file `rrd verify` refuses.  A file
    size limit (Python ignores SIGXFSZ: the writes fail) stands in for the full disk."""
    import resource

    rrd, summary = tmp_path / "r.rrd", tmp_path / "s.json"
    limit = 300 << 10  # a 20 s run records ~1 MB; the summary is a few kB

    def limited() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    res = subprocess.run(
        [sys.executable, "-m", "icedock", "run", "basin_docking", "--max-sim-time", "20"]
        + ["--record", str(rrd), "--summary", str(summary)],
        capture_output=True,
        text=True,
        timeout=600,
        preexec_fn=limited,
    )
    message = f"--record {rrd}: cannot write: Rerun could not finish the file"
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert f"error: {message}" in res.stderr
    assert json.loads(summary.read_text())["output_errors"][0].startswith(message)
    assert verify(rrd).returncode != 0  # what the error says: the file is not whole


def test_a_recording_changes_nothing_of_the_run(tmp_path):
    """An audit: the frames a recording shows with no tag in view were rendered and detected
    for it, so the summary's culled frames were 36 with --record and 73 without.  They are
    rendered for the recording only.  (The start, 15 s: the dock out of view at first.)"""
    summaries = []
    for record in ([], ["--record", tmp_path / "r.rrd"]):
        path = tmp_path / f"s{len(summaries)}.json"
        res = icedock(
            "run", "basin_docking", "--seed", 1, "--camera", "render", "--max-sim-time", 15,
            "--summary", path, *record,
        )  # fmt: skip
        assert res.returncode == 1, res.stderr
        summaries.append(json.loads(path.read_text()))
    plain, recorded = summaries
    assert plain["sensors"]["camera"]["culled"] > 0
    assert plain["sensors"] == recorded["sensors"]
    assert plain["localization"] == recorded["localization"]
