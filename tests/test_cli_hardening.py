"""The command line on bad input and interruption: no traceback, exit codes that mean what the
README says (0 ok, 1 failed, 2 bad input, 3 internal, 130 interrupted, 141 closed pipe)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import click
import pytest
from cli_runner import icedock
from icedock.app.recording import read_chunks

HERE = Path(__file__).parent
MISSION = HERE / "missions" / "dock_from_front.yaml"


@pytest.fixture
def binary(tmp_path):
    path = tmp_path / "bin.yaml"
    path.write_bytes(bytes(range(128, 256)) * 4)
    return path


@pytest.mark.parametrize(
    "command",
    [
        ["run", "{f}"],
        ["validate", "{f}"],
        ["tick", "{f}"],
        ["tree", "{f}"],
        ["fmt", "{f}"],
        ["export-xml", "{f}"],
        ["run", str(MISSION), "--faults", "{f}"],
        ["run", str(MISSION), "--scenario", "{f}"],
    ],
)
def test_a_binary_yaml_file_is_bad_input(binary, command):
    res = icedock(*[c.format(f=binary) for c in command])
    assert res.returncode == 2, res.stderr
    assert (
        f"{binary}:1:1: cannot read file: not UTF-8 text" in res.stderr
        and "Traceback" not in res.stderr
    )


@pytest.mark.parametrize(
    "option, value",
    [
        ("--max-sim-time", "nan"),
        ("--max-sim-time", "inf"),
        ("--max-sim-time", "-3"),
        ("--max-sim-time", "0"),
        ("--max-sim-time", "5e-324"),  # an audit: ran and said '0 s reached'
        ("--image-rate", "0.005"),  # below the recording's 0.01 Hz: a traceback once checked
        ("--seed", "-1"),
    ],
)
def test_out_of_range_options_are_refused_by_the_parser(option, value, tmp_path):
    res = icedock("run", MISSION, option, value, "--summary", tmp_path / "s.json")
    assert res.returncode == 2 and f"Invalid value for '{option}'" in res.stderr
    assert not (tmp_path / "s.json").exists()  # nothing written


def test_an_unwritable_summary_is_refused_before_the_run(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    res = icedock("run", MISSION, "--summary", blocker / "s.json")  # a folder where a file is
    assert res.returncode == 2 and "--summary" in res.stderr and "Traceback" not in res.stderr


def test_output_through_a_link_writes_its_target_and_keeps_the_link(tmp_path):
    target, link = tmp_path / "target.json", tmp_path / "link.json"
    target.write_text("old")
    link.symlink_to(target.name)
    res = icedock("schema", "-o", link)
    assert res.returncode == 0, res.stderr
    assert link.is_symlink() and json.loads(target.read_text())


def test_output_that_cannot_be_written_is_bad_input_named_by_its_path(tmp_path):
    (tmp_path / "file").write_text("")
    for out in (tmp_path / "file" / "schema.json", Path("/proc/icedock/schema.json")):
        res = icedock("schema", "-o", out)
        assert res.returncode == 2 and f"error: {out}: cannot write: " in res.stderr
        assert "Traceback" not in res.stderr and ".schema.json." not in res.stderr


def test_output_into_a_new_folder_honours_the_umask(tmp_path):
    out = tmp_path / "new" / "deeper" / "schema.json"
    res = icedock("schema", "-o", out)
    assert res.returncode == 0, res.stderr
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask
    json.loads(out.read_text())


@pytest.mark.parametrize(
    "interrupt, gaps",
    [(signal.SIGINT, ()), (signal.SIGTERM, ()), (signal.SIGINT, (0.005, 0.2))],
    ids=["ctrl-c", "SIGTERM", "ctrl-c thrice"],
)
def test_an_interrupt_exits_130_with_a_summary_and_a_readable_recording(tmp_path, interrupt, gaps):
    """Ctrl-C, or SIGTERM as ``timeout`` and batch systems send it, mid-run; pressed again
    5 ms and 200 ms later (an audit: the second was raised in the shutdown, and the summary
    was lost, or the exit was -2)."""
    rrd, summary, mission = tmp_path / "r.rrd", tmp_path / "s.json", tmp_path / "hold.yaml"
    mission.write_text(
        "main: M\ntrees:\n  M:\n    HoldPosition: {duration_s: 3000}\n"
    )  # minutes of wall time
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "icedock",
            "run",
            mission,
            "--max-sim-time",
            "3000",
            "--record",
            rrd,
            "--summary",
            summary,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # Ctrl-C as a terminal's foreground job gets it: a suite started in the background
        # (``&`` without job control) passes SIGINT on ignored, and icedock keeps that choice
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 120
    while (
        not rrd.exists() or rrd.stat().st_size < 50_000
    ) and time.monotonic() < deadline:  # the recording is open: the run is built
        time.sleep(0.2)
    time.sleep(3.0)  # and the loop has flown a few simulated seconds (the poses come at 10 Hz)
    proc.send_signal(interrupt)
    for gap in gaps:
        time.sleep(gap)
        proc.send_signal(interrupt)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    s = json.loads(summary.read_text())
    assert s["outcome"] == "interrupted" and 0 < s["sim_time_s"] < 3000
    assert "Traceback" not in err and "interrupted" in out
    assert sum(b.num_rows for b in read_chunks(rrd)["/world/vehicle/truth"]) > 0
    verify = subprocess.run(
        [str(Path(sys.executable).parent / "rerun"), "rrd", "verify", str(rrd)],
        capture_output=True,
        text=True,
    )
    assert verify.returncode == 0, verify.stderr


def test_fault_files_are_not_scenarios_and_an_unknown_scenario_lists_the_packaged_ones():
    res = icedock("run", MISSION, "--scenario", "faults_example")
    assert (
        res.returncode == 2
        and "--scenario: faults_example: no such scenario" in res.stderr
        and "packaged: basin" in res.stderr
    )
    assert len(res.stderr) < 300  # no repr dump


@pytest.mark.parametrize(
    "name, why",
    [
        ("nosuch", "no such scenario"),
        ("basin:dockd", "scenario 'basin' has no start 'dockd' (did you mean 'docked'?)"),
        ("basin:", "scenario 'basin' has no start ''; its starts: docked, front"),
    ],
)
def test_an_unknown_scenario_or_start_is_reported_where_it_is_named(tmp_path, name, why):
    """At the mission's ``scenario:`` value, or at ``--scenario``: not at the packaged file."""
    mission = tmp_path / "m.yaml"
    mission.write_text(f"main: M\nscenario: '{name}'\ntrees:\n  M:\n    Sleep: {{msec: 1}}\n")
    res = icedock("run", mission, "--dry-run")
    assert res.returncode == 2
    assert (
        res.stderr.startswith(f"error: {mission}:2:11: scenario '{name}': ") and why in res.stderr
    )
    res = icedock("run", MISSION, "--scenario", name, "--dry-run")
    assert res.returncode == 2 and res.stderr.startswith(f"error: --scenario: {name}: ")
    assert why in res.stderr and "site-packages" not in res.stderr


def test_a_folder_named_like_a_scenario_does_not_shadow_it(tmp_path, monkeypatch):
    """Standing in a folder that holds a folder called ``basin`` (a user's run outputs, say),
    ``basin`` is still the packaged scenario, with or without a named start."""
    from icedock.sim.scenario import load_scenario

    (tmp_path / "basin").mkdir()
    monkeypatch.chdir(tmp_path)
    assert load_scenario("basin").tags and load_scenario("basin:docked").tags


def test_a_child_written_without_its_dash_is_explained(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("main: M\ntrees:\n  M:\n    Sequence:\n      Sleep: {msec: 1}\n")
    res = icedock("validate", path)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"error: {path}:5:7: trees.M/Sequence: 'Sleep' is a node, written here as a parameter "
        "of Sequence: children go in a list, "
        "one '- ' per child (\"- Sleep: ...\" under Sequence:)"
    ]


def test_validate_lists_the_good_files_when_another_fails(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("main: M\ntrees:\n  M:\n    Sequense: []\n")
    res = icedock("validate", bad, MISSION)
    assert res.returncode == 2 and f"{MISSION}: ok" in res.stdout and f"{bad}:4:5:" in res.stderr


def test_validate_checks_the_missions_scenario_where_it_is_named(tmp_path):
    """An audit: validate said ok to 'scenario: nosuch', which run then refused."""
    mission = tmp_path / "m.yaml"
    mission.write_text("scenario: nosuch\nmain: M\ntrees:\n  M: AlwaysSuccess\n")
    res = icedock("validate", mission)
    assert (
        res.returncode == 2 and f"{mission}:1:11: scenario 'nosuch': no such scenario" in res.stderr
    )
    mission.write_text(mission.read_text().replace("nosuch", "basin:front"))
    assert icedock("validate", mission).returncode == 0


def test_a_timeout_names_the_option():
    """As given: an audit found --max-sim-time 0.001 read '0 s' (rounded)."""
    res = icedock("run", MISSION, "--max-sim-time", "1.5")
    assert (
        res.returncode == 1 and "timeout (tree RUNNING): --max-sim-time 1.5 s reached" in res.stdout
    )


def test_assignment_to_an_entry_nothing_creates_is_a_validation_error(tmp_path):
    """Issue 17 item 8: '=' needs the entry to exist; ':=' or a port naming it creates it."""
    body = 'main: T\ntrees:\n  T:\n    Sequence:\n{}      - Script: {{code: "count = count + 1"}}\n'
    bad, created, named = tmp_path / "bad.yaml", tmp_path / "created.yaml", tmp_path / "named.yaml"
    bad.write_text(body.format(""))
    created.write_text(body.format('      - Script: {code: "count := 0"}\n'))
    named.write_text(body.format('      - SetBlackboard: {output_key: count, value: "0"}\n'))
    res = icedock("validate", str(bad))
    assert res.returncode == 2
    assert f"{bad}:5:" in res.stderr and "'count = ...' sets an entry nothing creates" in res.stderr
    for good in (created, named):
        assert icedock("validate", str(good)).returncode == 0, good
    assert icedock("tick", str(created)).returncode == 0


def test_a_scenario_with_only_a_comment_names_its_file_and_first_line(tmp_path):
    """Found by the command fuzz (tests/test_cli_fuzz.py): an empty document made the
    position of its diagnostic a TypeError."""
    empty = tmp_path / "empty.yaml"
    empty.write_text("# The built-in test basin (in the spirit")
    res = icedock("run", "--dry-run", MISSION, "--scenario", empty)
    assert res.returncode == 2 and f"{empty}:1:1:" in res.stderr and "Traceback" not in res.stderr


def test_a_scenario_nested_beyond_pythons_stack_is_bad_input(tmp_path):
    """ruamel composes a nesting with a call per level: 600 levels exhausted the stack, and
    the message was Python's 'maximum recursion depth exceeded'.  Nested [ took time in the
    square of their depth to refuse (3000 in a 6 KB file: 21 s): beyond 64 they are refused
    before ruamel reads them, where the 201st opens."""
    deep = tmp_path / "deep.yaml"
    deep.write_text("name: deep\nbasin:\n" + "".join(f"{'  ' * i}k{i}:\n" for i in range(1, 700)))
    res = icedock("run", "--dry-run", MISSION, "--scenario", deep)
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert (
        res.stderr
        == f"error: {deep}:1:1: YAML error: nested too deeply to read (hundreds of levels)\n"
    )
    deep.write_text("name: deep\nbasin: " + "[" * 3000 + "]" * 3000 + "\n")
    res = icedock("run", "--dry-run", MISSION, "--scenario", deep)
    assert res.returncode == 2 and res.stderr.startswith(
        f"error: {deep}:2:{len('basin: ') + 201}: YAML error: nested deeper than 200 [ or {{ here"
    ), res.stderr
    # brackets in quoted text and comments are no nesting
    quoted = "'" + "[" * 300 + "'"
    deep.write_text(f"# {'[' * 300}\nname: {quoted}\n")
    res = icedock("run", "--dry-run", MISSION, "--scenario", deep)
    assert res.returncode == 0, res.stderr


def test_a_scenario_without_tags_builds_and_flies(tmp_path):
    """Found by the command fuzz: the geometric camera refused an empty tag list as if no tags
    had been given, and then could not shape its occlusion grid for zero tags."""
    text = (HERE.parent / "sim" / "scenarios" / "basin.yaml").read_text()
    start, end = text.index("tags:\n"), text.index("calibration:")
    bare = tmp_path / "bare.yaml"
    bare.write_text(text[:start] + text[end:])
    waypoints = HERE.parent / "missions" / "basin_waypoints.yaml"
    res = icedock("run", "--json", waypoints, "--scenario", bare, "--max-sim-time", "3")
    summary = json.loads(res.stdout)
    assert res.returncode == 1 and summary["outcome"] == "timeout", res.stderr
    assert summary["sensors"]["camera"]["frames_received"] > 0
    assert not summary["sensors"]["camera"].get("detections_by_tag")


@pytest.fixture
def unknown_names(tmp_path):
    path = tmp_path / "faults.yaml"
    path.write_text(
        "faults:\n"
        "  - {type: thruster_failure, thruster: surge_prot, mode: dead}\n"
        "  - {type: marker_occlusion, ids: [0, 99]}\n"
    )
    return path


@pytest.mark.parametrize(
    "command",
    [
        ["run", str(MISSION), "--faults", "{f}", "--summary", "{out}/s.json"],
        ["run", str(MISSION), "--faults", "{f}", "--dry-run"],
        ["campaign", "--faults", "{f}", "--series", "1", "--workers", "1", "--out", "{out}"],
    ],
)
def test_a_fault_naming_a_thruster_or_tag_the_run_lacks_is_bad_input(
    unknown_names, command, tmp_path
):
    """Well-formed, but the vehicle has no such thruster and the scenario no tag 99: before,
    the run's build raised (exit 3, a campaign classed every sequence internal_error)."""
    out = tmp_path / "out"
    res = icedock(*[c.format(f=unknown_names, out=out) for c in command])
    assert res.returncode == 2, res.stderr
    assert f"{unknown_names}:2:30: faults[0].thruster: no thruster 'surge_prot'" in res.stderr
    assert "did you mean 'surge_port'?" in res.stderr
    assert f"{unknown_names}:3:30: faults[1].ids: no tag 99 in the scenario" in res.stderr
    assert "Traceback" not in res.stderr and not out.exists()


def test_a_scenario_with_two_tags_of_one_id_is_bad_input(tmp_path):
    from icedock.sim.scenario import scenario_path

    text = scenario_path("basin").read_text()
    path = tmp_path / "scenario.yaml"
    path.write_text(text.replace("{id: 1,", "{id: 0,", 1))
    res = icedock("run", MISSION, "--scenario", path, "--dry-run")
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    rows = path.read_text().splitlines()
    line = 1 + [i for i, r in enumerate(rows) if r.startswith("  - {id: 0,")][1]  # the second
    assert f"{path}:{line}:" in res.stderr and "tags[1]: id 0 is tags[0]'s already" in res.stderr


@pytest.mark.parametrize(
    "command", [["nodes"], ["fmt", "basin_docking"], ["run", "--help"], ["--help"], ["--version"]]
)
def test_a_reader_that_closes_the_pipe_ends_the_command_quietly_with_141(command):
    """An audit: ``icedock nodes | head`` exited 3, 'internal error: BrokenPipeError'."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "icedock", *command], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    proc.stdout.close()  # before the command, still importing, has written anything
    assert (proc.wait(timeout=60), proc.stderr.read()) == (141, b"")


@pytest.mark.parametrize("command", [["validate", "{dir}"], ["run", "--max-sim-time", "nan", "x"]])
def test_an_option_error_said_into_a_closed_pipe_is_141_too(command, tmp_path):
    """An audit: ``icedock validate DIR 2>&1 | true`` exited 1, the code of a failed mission."""
    args = [c.format(dir=tmp_path) for c in command]
    proc = subprocess.Popen(
        [sys.executable, "-m", "icedock", *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT
    )
    proc.stdout.close()
    assert proc.wait(timeout=60) == 141


@pytest.mark.parametrize("interrupt", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "SIGTERM"])
# from 0.6 s: in the interpreter's own start (some 50 ms here, unloaded) Python reports it itself
@pytest.mark.parametrize("after_s", [0.6, 1.2, 2.0])
def test_an_interrupt_while_the_command_starts_exits_130_without_a_traceback(interrupt, after_s):
    """An audit: Ctrl-C while Python imported gave a KeyboardInterrupt traceback, or
    MuJoCo's 'ImportError: initialization failed' and exit 1; SIGTERM killed it silently.
    The installed command, as users start it: under ``python -m`` CPython 3.11 itself turns a
    KeyboardInterrupt handled inside an import into its own exit by SIGINT at times."""
    command = Path(sys.executable).parent / "icedock"
    proc = subprocess.Popen(
        [command, "run", "basin_docking", "--max-sim-time", "30"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    time.sleep(after_s)
    proc.send_signal(interrupt)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err, err


@pytest.mark.parametrize(
    "args, message",
    [
        (["run", "basin_docking", "--faults", "", "--dry-run"], "'--faults': an empty path"),
        (["run", "basin_docking", "--summary", "", "--dry-run"], "'--summary': an empty path"),
        (["replay", ""], "'LOG': an empty path"),
        (["campaign", "--out", ""], "'--out': an empty path"),
        (
            ["export-xml", "basin_docking", "-o", "{tmp}/new/"],
            "ends with '/', so it names a folder",
        ),
    ],
)
def test_an_empty_path_or_a_file_named_as_a_folder_is_refused_naming_the_option(
    tmp_path, args, message
):
    """An audit: '--faults ""' was reported as '.:1:1: Is a directory', and '-o new/' wrote a
    file called 'new'."""
    res = icedock(*(a.replace("{tmp}", str(tmp_path)) for a in args))
    assert res.returncode == 2 and message in res.stderr, res.stderr
    assert not (tmp_path / "new").exists()


def test_the_readmes_mission_path_works_from_any_folder(tmp_path):
    """``missions/basin_docking.yaml``, as a clone names it, is the packaged mission elsewhere."""
    res = icedock("run", "missions/basin_docking.yaml", "--dry-run", cwd=tmp_path)
    assert res.returncode == 0 and "basin_docking.yaml" in res.stdout, res.stderr
    res = icedock("tick", "missions/examples/guarded_transit.yaml", cwd=tmp_path)
    assert res.stdout.startswith("status: FAILURE\n"), res.stderr  # the guard's, by design


def test_an_interrupt_in_any_command_exits_130_not_clicks_aborted():
    """Click's own handling prints "Aborted!" and exits 1, which means a failed mission."""
    from click.testing import CliRunner
    from icedock.app.cli import Commands

    @click.group(cls=Commands)
    def group():
        pass

    @group.command()
    def loading():
        raise KeyboardInterrupt  # as Ctrl-C during a command's imports, before a run starts

    res = CliRunner().invoke(group, ["loading"])
    assert res.exit_code == 130 and "interrupted" in res.output and "Aborted" not in res.output


@pytest.mark.parametrize(
    "out", ["{file}/sub", "/proc/icedock_campaign"], ids=["under a file", "in /proc"]
)
def test_a_campaign_that_cannot_write_its_folder_is_bad_input(tmp_path, out):
    (tmp_path / "file").write_text("")
    res = icedock("campaign", "--out", out.format(file=tmp_path / "file"))
    assert res.returncode == 2 and "--out" in res.stderr and "cannot write" in res.stderr
    assert "Traceback" not in res.stderr


@pytest.mark.parametrize("damage", ["noise", "overwritten page", "a damaged row"])
def test_an_unreadable_campaign_database_is_named_and_left_alone(tmp_path, damage):
    from icedock.app import campaign

    out = tmp_path / "c"
    out.mkdir()
    db = out / "campaign.sqlite"
    if damage == "noise":
        db.write_bytes(bytes(range(256)) * 20)
    elif damage == "overwritten page":  # a campaign database whose schema page lost its header
        campaign.Store(db).close()
        with db.open("r+b") as f:
            f.seek(100)
            f.write(b"\xff" * 200)
    else:  # a data page deep in the file, which opening the database never reads
        store = campaign.Store(db)
        rows = [(f"c{i}", i, i, "success", 1.0, 1.0, "[]", "x" * 500) for i in range(400)]
        store.db.executemany("INSERT INTO series (campaign, series, seed, outcome, sim_s, wall_s,"
                             " errors, track) VALUES (?, ?, ?, ?, ?, ?, ?, ?)", rows)  # fmt: skip
        store.db.commit()
        store.close()
        with db.open("r+b") as f:  # the b-tree header of a page half way through
            f.seek(db.stat().st_size // 4096 // 2 * 4096)
            f.write(b"\xff" * 12)
    before = db.read_bytes()
    (tmp_path / "one.yaml").write_text("waypoints: [{name: a, x: 7.0, y: 0.0}]\ndepths_m: [1.5]\n")
    res = icedock("campaign", "--waypoints", tmp_path / "one.yaml", "--series", "1", "--out", out)
    assert res.returncode == 2 and str(db) in res.stderr and "Traceback" not in res.stderr
    assert db.read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == ["campaign.sqlite"]  # nothing else written


def test_a_recording_that_cannot_be_created_is_refused_before_the_run(tmp_path):
    (tmp_path / "file").write_text("")
    res = icedock("run", MISSION, "--record", tmp_path / "file" / "r.rrd")
    assert res.returncode == 2 and "--record" in res.stderr and "Traceback" not in res.stderr


def test_two_outputs_of_one_run_naming_one_file_are_refused(tmp_path):
    """Two writers of one file would leave neither a log nor a recording."""
    res = icedock("run", MISSION, "--log", tmp_path / "out", "--record", tmp_path / "." / "out")
    assert res.returncode == 2 and "--log and --record name one file" in res.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("output", ["--summary", "--log", "--record"])
def test_an_output_naming_a_file_the_run_reads_is_refused(tmp_path, output):
    """An audit: --summary m.yaml replaced the mission with its own summary, --log f.yaml the
    faults file with binary; a later one, --summary lib.yaml the file the mission includes,
    --record s.yaml the scenario file it names."""
    mission, faults = tmp_path / "m.yaml", tmp_path / "f.yaml"
    lib, scenario = tmp_path / "lib" / "lib.yaml", tmp_path / "s.yaml"
    lib.parent.mkdir()
    lib.write_text("trees:\n  Wait: {Sleep: {msec: 100}}\n")
    scenario.write_text((HERE.parent / "sim" / "scenarios" / "basin.yaml").read_text())
    mission.write_text(
        "scenario: s.yaml:docked\ninclude: lib/lib.yaml\n"
        "main: M\ntrees:\n  M: {SubTree: {id: Wait}}\n"
    )
    faults.write_text("[]\n")
    targets = (
        (mission, "MISSION"),
        (faults, "--faults"),
        (lib, "the mission's include"),
        (scenario, "scenario"),
    )
    for target, name in targets:
        before = target.read_text()
        res = icedock("run", mission, "--faults", faults, output, target, "--max-sim-time", 1)
        assert res.returncode == 2 and f"{output} names the {name} file it reads" in res.stderr
        assert target.read_text() == before


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs Linux's /dev/full")
@pytest.mark.parametrize("output", ["--log", "--record"])
def test_a_full_disk_under_an_output_keeps_the_summary(tmp_path, output):
    """An audit: a full disk under --record or --log ended in a traceback, exit 3, and the
    summary was lost.  The log fills mid-run (its writes are buffered): the run goes on, its
    summary says so; Rerun writes at once, so a recording that cannot start is refused."""
    summary = tmp_path / "s.json"
    res = icedock("run", MISSION, "--max-sim-time", 3, output, "/dev/full", "--summary", summary)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"error: {output} /dev/full: cannot write:" in res.stderr
    if output == "--log":
        s = json.loads(summary.read_text())
        assert s["sim_time_s"] >= 2.9 and s["output_errors"] == [
            "--log /dev/full: cannot write: No space left on device"
        ]


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs Linux's /dev/full")
@pytest.mark.parametrize("command", [["nodes"], ["schema"], ["validate", str(MISSION)]])
def test_a_full_standard_output_is_said_not_an_internal_error(command):
    """An audit: ``icedock nodes > /dev/full`` said 'internal error', exit 3."""
    with open("/dev/full", "w") as full:
        res = subprocess.run(
            [sys.executable, "-m", "icedock", *command], stdout=full, stderr=subprocess.PIPE
        )
    assert res.returncode == 2
    assert res.stderr.decode().strip() == "error: cannot write the output: No space left on device"


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs Linux's /dev/full")
def test_a_summary_file_that_cannot_be_written_at_the_end_still_prints_the_result():
    """An audit: the exit came before the printout, so stdout had nothing either, and a disk
    that filled left half a JSON file."""
    res = icedock("run", MISSION, "--max-sim-time", 2, "--summary", "/dev/full", "--json")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert json.loads(res.stdout)["sim_time_s"] >= 1.9
    assert "error: --summary /dev/full: cannot write: No space left on device" in res.stderr


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs Linux's /dev/full")
def test_a_run_whose_standard_output_fails_still_writes_its_summary(tmp_path):
    """An audit: the summary was written after the printout, so a full or closed stdout lost
    the run's result."""
    summary = tmp_path / "s.json"
    with open("/dev/full", "w") as full:
        res = subprocess.run(
            [sys.executable, "-m", "icedock", "run", str(MISSION), "--max-sim-time", "2"]
            + ["--summary", str(summary)],
            stdout=full,
            stderr=subprocess.PIPE,
        )
    assert res.returncode == 2 and b"Traceback" not in res.stderr
    assert json.loads(summary.read_text())["sim_time_s"] >= 1.9


def test_rewriting_a_file_in_place_keeps_its_mode(tmp_path):
    """An audit: ``fmt -i`` of a 0600 file left it 0644."""
    path = tmp_path / "m.yaml"
    path.write_text("main: M\ntrees:\n  M:   {Sleep: {msec: 1}}\n")
    path.chmod(0o600)
    assert icedock("fmt", "-i", path).returncode == 0
    assert path.read_text() != "main: M\ntrees:\n  M:   {Sleep: {msec: 1}}\n"  # rewritten
    assert path.stat().st_mode & 0o777 == 0o600


def test_a_dry_run_with_json_prints_its_report_as_json(tmp_path):
    """An audit: --dry-run --json printed the text line."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("main: M\ntrees:\n  M: {Sleep: {msec: -1}}\n")
    for mission, ok in ((MISSION, True), (bad, False)):
        res = icedock("run", mission, "--dry-run", "--json")
        report = json.loads(res.stdout)
        assert res.returncode == (0 if ok else 2) and report["ok"] is ok
        assert report["file"] == str(mission) and bool(report["problems"]) is not ok
        assert all(p["line"] == 3 for p in report["problems"])


@pytest.mark.parametrize("command", [["schema", "-o"], ["run", MISSION, "--dry-run", "--summary"]])
def test_an_output_under_a_file_says_the_file_is_in_the_way(tmp_path, command):
    """An audit: mkdir's 'File exists' named no culprit."""
    (tmp_path / "ok.yaml").write_text("")
    res = icedock(*command, tmp_path / "ok.yaml" / "x.json")
    assert res.returncode == 2 and f"{tmp_path / 'ok.yaml'} is a file, not a folder" in res.stderr


def test_the_time_limit_ends_the_run_at_it_not_a_control_step_past():
    """An audit: --max-sim-time 2.9 ran to 2.92 s, MuJoCo's summed steps being 2.8999… s."""
    res = icedock("run", MISSION, "--max-sim-time", 2.9, "--json")
    assert res.returncode == 1, res.stderr
    s = json.loads(res.stdout)
    assert s["outcome"] == "timeout" and s["sim_time_s"] == pytest.approx(2.9, abs=1e-9)


@pytest.mark.parametrize(
    "backend, why",
    [
        ("glx", "MUJOCO_GL=glx: the rendered camera cannot make an OpenGL context"),
        ("bogus", "invalid value for environment variable MUJOCO_GL: bogus"),
    ],
)
def test_an_opengl_backend_this_machine_lacks_is_named_not_a_traceback(tmp_path, backend, why):
    # glx needs a display (none here: the variable removed); an unknown name stops MuJoCo's import
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    res = icedock(
        "run", "basin_docking", "--camera", "render", "--max-sim-time", "1",
        "--summary", tmp_path / "s.json", env={**env, "MUJOCO_GL": backend},
    )  # fmt: skip
    assert res.returncode == 2 and why in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "s.json").exists()


def test_a_scenario_file_with_a_start_is_found_beside_the_mission(tmp_path):
    """An audit: ``scenario: mine.yaml:START`` was looked up in the working folder, so a run
    from elsewhere said "no such scenario", or flew a ./mine.yaml that happened to be there."""
    import shutil

    from icedock.sim.scenario import scenario_path

    (tmp_path / "sub").mkdir()
    shutil.copy(scenario_path("basin"), tmp_path / "sub" / "mine.yaml")
    (tmp_path / "mine.yaml").write_text("not: a scenario\n")  # in the working folder: not read
    mission = tmp_path / "sub" / "m.yaml"
    mission.write_text("scenario: mine.yaml:front\ntrees:\n  M:\n    Sleep: {msec: 1}\n")
    res = icedock("run", "sub/m.yaml", "--dry-run", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    res = icedock("export-xml", "sub/m.yaml", "-o", "out/m.xml", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert 'icedock_scenario="../sub/mine.yaml:front"' in (tmp_path / "out" / "m.xml").read_text()
    res = icedock("run", "out/m.xml", "--dry-run", cwd=tmp_path)
    assert res.returncode == 0, res.stderr


def test_image_options_without_a_recording_are_refused(tmp_path):
    # they did nothing, silently: the images are a recording's
    res = icedock("run", "basin_docking", "--image-rate", "2", "--dry-run")
    assert res.returncode == 2
    assert res.stderr.startswith("error: --image-rate: images are for a recording; give --record")
    res = icedock(
        "run", "basin_docking", "--no-images", "--record", tmp_path / "r.rrd", "--dry-run"
    )
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize(
    "args",
    [
        ["validate", "NAME"],
        ["tree", "NAME"],
        ["run", "basin_docking", "--faults", "NAME", "--dry-run"],
        ["run", "basin_docking", "--summary", "NAME", "--dry-run"],
        ["schema", "-o", "NAME"],
    ],
    ids=["validate", "tree", "run_faults", "run_summary", "schema_output"],
)
@pytest.mark.parametrize("name", ["long", "loop"])
def test_a_path_too_long_or_a_link_to_itself_is_bad_input(tmp_path, args, name):
    """An audit: a 300-byte name (Path.exists raises ENAMETOOLONG) and a symbolic link to
    itself (Path.resolve raises RuntimeError) ended in tracebacks (exit 3)."""
    path = tmp_path / ("a" * 300 if name == "long" else "loop.yaml")
    if name == "loop":
        path.symlink_to(path.name)
    res = icedock(*[str(path) if a == "NAME" else a for a in args], cwd=tmp_path)
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    why = "File name too long" if name == "long" else "a loop of symbolic links"
    assert why in res.stderr


def test_a_summary_to_a_pipe_is_written_into_it(tmp_path):
    """An audit: --summary /dev/stdout with stdout a pipe passed the check, flew, and then
    failed to write (it was resolved to /proc/PID/fd/pipe:[N], which cannot be opened)."""
    res = icedock(
        "run", "examples/retry_demo", "--summary", "/dev/stdout", "--max-sim-time", 5, cwd=tmp_path
    )
    assert res.returncode == 0 and '"outcome": "success"' in res.stdout, res.stderr
    res = icedock("schema", "-o", "/dev/stdout")
    assert res.returncode == 0 and json.loads(res.stdout)["$schema"]


def test_help_into_a_full_output_is_said_not_a_traceback():
    """An audit: ``icedock --help > /dev/full`` raised OSError out of click (exit 1)."""
    with open("/dev/full", "w") as full:
        res = subprocess.run(
            [sys.executable, "-m", "icedock", "--help"], stdout=full, stderr=subprocess.PIPE,
            text=True,
        )  # fmt: skip
    assert res.returncode == 2 and "No space left on device" in res.stderr, res.stderr


def test_a_tick_step_beyond_its_range_is_refused_by_the_parser(tmp_path):
    """An audit: a 400-digit --step-ms overflowed to internal error: OverflowError (exit 3)."""
    res = icedock("tick", "examples/retry_demo", "--step-ms", "9" * 400)
    assert res.returncode == 2 and "is not in the range 1<=x<=1000000000" in res.stderr


def test_two_formats_asked_of_nodes_are_refused():
    """An audit: ``nodes --format markdown --json`` printed JSON without a word."""
    res = icedock("nodes", "--format", "markdown", "--json")
    assert res.returncode == 2 and "ask for two formats" in res.stderr
    assert icedock("nodes", "--format", "json", "--json").returncode == 0
