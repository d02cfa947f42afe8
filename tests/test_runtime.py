"""`icedock run`: a mission drives the simulated vehicle on its own estimate; summary, exit codes,
determinism, bad input and a recording Rerun reads back."""

import json
from collections import Counter
from pathlib import Path

import pytest
from cli_runner import icedock
from icedock.app.recording import read_chunks
from icedock.app.runtime import Run, RunOptions
from icedock.behaviors.clock import ManualClock
from icedock.missions.executive import Executive

HERE = Path(__file__).parent
MISSIONS = HERE / "missions"
REPO = HERE.parent


def without_wall_time(summary: dict) -> dict:
    return {
        k: v
        for k, v in summary.items()
        if k not in ("wall_time_s", "real_time_factor", "wall_time_breakdown_s")
    }


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    res = icedock(
        "run",
        MISSIONS / "two_waypoints.yaml",
        "--seed",
        1,
        "--summary",
        out / "s.json",
        "--record",
        out / "r.rrd",
        "--max-sim-time",
        300,
        cwd=out,
    )
    return res, json.loads((out / "s.json").read_text()), out / "r.rrd"


def node_events(s: dict) -> list[dict]:
    """The summary's node status changes (its events also hold rejections and errors)."""
    return [e for e in s["events"] if "node" in e]


def test_short_mission_flies_on_the_estimate_and_succeeds(short_run):
    res, s, _ = short_run
    assert res.returncode == 0, res.stderr
    assert s["outcome"] == "success" and s["tree_status"] == "SUCCESS"
    # both legs ended SUCCESS on the estimate, in order
    done = [
        e["node"]
        for e in node_events(s)
        if e["status"] == "SUCCESS" and "GoToWaypoint" in e["node"]
    ]
    assert [d.rsplit("(", 1)[-1] for d in done] == ["visit)", "return_to_dock)"]
    loc = s["localization"]["position_error_m"]
    assert loc["max"] < 0.5  # truth − estimate stays below 0.5 m throughout
    late = loc["after_convergence"]
    assert loc["p50"] <= loc["p95"] <= loc["max"] and late["p95"] <= late["max"] <= loc["max"]
    assert s["sensors"]["camera"]["samples"] > 0 and s["sensors"]["imu"]["samples"] > 0
    # every sensor has every count docs/run.md lists, none left out for being zero or empty
    for name in ("imu", "dvl", "pressure", "usbl", "camera", "dock_contact"):
        counts = s["sensors"][name]
        assert {"samples", "fused_by_estimator", "rejected", "dropped", "outliers"} <= set(counts)
    assert "outcome      success" in res.stdout  # the human summary


def test_same_seed_gives_the_same_summary(short_run, tmp_path):
    _, first, _ = short_run
    icedock(
        "run",
        MISSIONS / "two_waypoints.yaml",
        "--seed",
        1,
        "--summary",
        tmp_path / "s.json",
        "--max-sim-time",
        300,
    )
    assert without_wall_time(json.loads((tmp_path / "s.json").read_text())) == without_wall_time(
        first
    )


def test_recording_reads_back_with_rerun(short_run):
    _, s, rrd = short_run
    chunks = read_chunks(rrd)
    rows = {k: sum(b.num_rows for b in v) for k, v in chunks.items()}
    for entity in (
        "/world/vehicle/truth",
        "/world/vehicle/estimate",
        "/world/guidance/waypoint",
        "/tree",
        "/log",
        "/metrics/position_error_m",
    ):
        assert rows.get(entity, 0) > 0, entity
    # one pose per tree tick (10 Hz) of the run
    assert rows["/world/vehicle/truth"] == pytest.approx(s["sim_time_s"] * 10, abs=2)


def test_held_out_tree_of_built_in_nodes_agrees_with_the_executive(tmp_path):
    mission = MISSIONS / "holdout_counter.yaml"
    res = icedock("run", mission, "--summary", tmp_path / "s.json")
    s = json.loads((tmp_path / "s.json").read_text())
    with Executive.from_file(mission, clock=ManualClock()) as ex:
        status = ex.run(step=0.1, max_ticks=100)
        board = ex.blackboard()
    assert res.returncode == 0
    assert s["tree_status"] == status.value == "SUCCESS"
    assert s["blackboard"] == board == {"stage": 2, "result": "done"}


COUNT_TICKS = """\
scenario: basin:front
main: Count
trees:
  Count:
    Sequence:
      - Script: {code: "n := 0"}
      - KeepRunningUntilFailure:
          - Sequence:
              - Script: {code: "n += 1"}
              - ScriptCondition: {code: "n < 20"}
"""


@pytest.mark.parametrize("hz", [5.0, 25.0])
def test_the_tree_ticks_at_the_rate_tick_hz_sets(tmp_path, hz):
    """The tree fails on its 20th tick: at 20 tick periods (the first tick is one period in)."""
    mission = tmp_path / "count.yaml"
    mission.write_text(COUNT_TICKS)
    res = icedock("run", mission, "--tick-hz", hz, "--summary", tmp_path / "s.json")
    s = json.loads((tmp_path / "s.json").read_text())
    assert res.returncode == 1 and s["blackboard"] == {"n": 20} and s["tick_hz"] == hz
    assert s["sim_time_s"] == pytest.approx(20 / hz, abs=1e-6)


PARTS = [
    "physics",
    "rendering",
    "detection",
    "sensors",
    "estimator",
    "control",
    "tree",
    "evaluation_and_recording",
]


@pytest.mark.parametrize("camera", ["geometric", "render"])
def test_the_wall_time_breakdown_has_rendering_and_detection_apart(tmp_path, camera):
    """Issue 8's breakdown names rendering and detection; they were inside 'sensors'."""
    res = icedock(
        "run",
        "basin_docking",
        "--camera",
        camera,
        "--max-sim-time",
        "8",
        "--summary",
        tmp_path / "s.json",
    )
    s = json.loads((tmp_path / "s.json").read_text())
    parts = s["wall_time_breakdown_s"]
    assert res.returncode == 1 and list(parts) == PARTS and min(parts.values()) >= 0.0
    assert sum(parts.values()) <= s["wall_time_s"]  # parts of the loop, measured inside it
    rendered = s["sensors"]["camera"]["samples"] - s["sensors"]["camera"]["culled"]
    assert rendered > 0 if camera == "render" else rendered == s["sensors"]["camera"]["samples"]
    assert (parts["rendering"] > 0) == (camera == "render") and parts["detection"] > 0


def test_a_run_whose_physics_diverges_ends_in_error_saying_why():
    """An audit: a current of 1000 m/s made MuJoCo reset the state, time included, at every
    step, and the run never reached its time limit.  (Such a current is now out of range; a
    NaN velocity stands in for whatever else could make the integration diverge.)"""
    import numpy as np

    run = Run(RunOptions(mission=MISSIONS / "dock_from_front.yaml", max_sim_time=30.0))
    run.world.sim.data.qvel[0] = np.nan
    s = run.execute()
    assert s["outcome"] == "error" and s["sim_time_s"] <= 0.02  # the first control step
    assert s["last_error"].startswith("after 0.00 s simulated: the physics diverged (MuJoCo:")


def test_a_run_whose_thruster_commands_stop_being_numbers_ends_in_error(tmp_path):
    """An audit: a gyro bias of 1e300 °/h made the estimate, then the commands, NaN; MuJoCo
    zeroes such a command and the run drifted on to its time limit, a 'timeout'.  Such a
    fault is refused now, and such a sample too; a controller that computes NaN all the same
    (here made to) must still end the run."""
    import numpy as np

    run = Run(RunOptions(mission=MISSIONS / "dock_from_front.yaml", max_sim_time=30.0))
    control = run.vehicle.control
    run.vehicle.control = lambda est: np.full_like(control(est), np.nan)
    s = run.execute()
    assert s["outcome"] == "error" and s["sim_time_s"] < 30.0
    assert "the thruster commands are NaN, Inf or huge" in s["last_error"]


@pytest.mark.parametrize(
    "kind, text, message",
    [
        (
            "faults",
            "- {type: current, velocity_mps: [1000, 0, 0]}\n",
            "velocity_mps[0]: value 1000",
        ),
        ("faults", "- {type: sound_speed_error, mps: -1500}\n", "mps: value -1500.0 m/s out of"),
        (
            "faults",
            "- {type: gyro_bias_step, deg_per_h: 1.0e300}\n",
            "deg_per_h: value 1e+300 deg/h out of range [-36000.0, 36000.0]",
        ),
    ],
)
def test_a_current_or_sound_speed_error_beyond_physics_is_bad_input(tmp_path, kind, text, message):
    path = tmp_path / "f.yaml"
    path.write_text(text)
    res = icedock("run", MISSIONS / "dock_from_front.yaml", f"--{kind}", path, "--dry-run")
    assert res.returncode == 2 and f"{path}:1:" in res.stderr and message in res.stderr


def test_a_scenario_current_beyond_physics_is_bad_input(tmp_path):
    from icedock.sim.scenario import scenario_path

    text = scenario_path("basin").read_text()
    text = text.replace("  velocity_mps: [0.0, 0.0, 0.0]", "  velocity_mps: [0.0, 1000.0, 0.0]")
    path = tmp_path / "s.yaml"
    path.write_text(text)
    res = icedock("run", MISSIONS / "dock_from_front.yaml", "--scenario", path, "--dry-run")
    assert res.returncode == 2, res.stderr
    assert "current.velocity_mps[1]: value 1000.0 m/s out of range [-3.0, 3.0]" in res.stderr


def test_a_tick_rate_that_does_not_divide_the_control_rate_is_bad_input(tmp_path):
    res = icedock("run", "basin_docking", "--tick-hz", "7", "--dry-run")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.startswith(
        "error: --tick-hz: 7 Hz: the tree ticks every n-th step of the 50 Hz"
    )


def test_leaf_that_raises_fails_to_the_safe_branch_and_the_run_ends_in_error(tmp_path):
    res = icedock(
        "run",
        MISSIONS / "bad_value_at_run_time.yaml",
        "--summary",
        tmp_path / "s.json",
        "--record",
        tmp_path / "r.rrd",
    )
    s = json.loads((tmp_path / "s.json").read_text())
    assert res.returncode == 3
    assert s["outcome"] == "error" and s["tree_status"] == "SUCCESS"  # the safe branch ran
    assert "target_x" in s["last_error"] and "bad_value_at_run_time.yaml:" in s["last_error"]
    assert any("safe_branch" in e["node"] and e["status"] == "SUCCESS" for e in node_events(s))
    # the fault is an event too, before the safe branch's
    (error,) = [e for e in s["events"] if "error" in e]
    assert error["error"] == s["last_error"]
    safe = [e["t"] for e in node_events(s) if "safe_branch" in e["node"]]
    assert error["t"] <= min(safe)
    assert sum(b.num_rows for b in read_chunks(tmp_path / "r.rrd")["/world/vehicle/truth"]) > 0


FAULT_THEN_HOLD = [
    "Script: {code: \"x := 'abc'\"}",
    "Fallback: [{Script: {code: 'y := x * 2'}}, {HoldPosition: {duration_s: 100}}]",
]
FALSE_CLAIM_THEN_HOLD = [
    "StartDocking: {completion_distance: 10.0, finish_distance: 12.0}",
    "FinishDocking: {still_time_s: 0.0, still_speed: 5.0}",
    "HoldPosition: {duration_s: 100}",
]


@pytest.mark.parametrize(
    "steps,outcome",
    # an audit: a fault (a script's type error) or a false claim, then the time limit, ended
    # "timeout" (exit 1): the fault's error (exit 3), the false claim's failure hid behind it
    [(FAULT_THEN_HOLD, "error"), (FALSE_CLAIM_THEN_HOLD, "failure")],
)
def test_a_run_that_times_out_after_a_fault_or_a_false_claim_says_so(tmp_path, steps, outcome):
    mission = tmp_path / "m.yaml"
    body = "".join(f"      - {step}\n" for step in steps)
    mission.write_text(f"scenario: basin:front\nmain: M\ntrees:\n  M:\n    Sequence:\n{body}")
    s = Run(RunOptions(mission=mission, max_sim_time=2.0)).execute()
    assert (s["outcome"], s["tree_status"], s["sim_time_s"]) == (outcome, "RUNNING", 2.0)


@pytest.mark.parametrize(
    "kind, text, line",
    [
        (
            "mission",
            "main: M\ntrees:\n  M:\n    Sequence:\n      - GoToWaypont: {x: 1, y: 2, z: 3}\n",
            5,
        ),
        ("scenario", "name: s\nbasin:\n  depth: deep\n", 3),
        ("faults", "- type: dvl_outlier\n  rate_hz: 0.2\n- type: usbl_outlyer\n", 3),
    ],
)
def test_bad_input_files_exit_2_with_file_and_line(tmp_path, kind, text, line):
    bad = tmp_path / f"bad_{kind}.yaml"
    bad.write_text(text)
    args = {
        "mission": [bad],
        "scenario": [MISSIONS / "holdout_counter.yaml", "--scenario", bad],
        "faults": [MISSIONS / "holdout_counter.yaml", "--faults", bad],
    }[kind]
    res = icedock("run", *args, "--summary", tmp_path / "s.json")
    assert res.returncode == 2
    assert f"{bad}:{line}:" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "s.json").exists()  # nothing half-written


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(1, 11))
def test_fig7_mission_reaches_every_waypoint_geometric(tmp_path, seed):
    s = Run(
        RunOptions(
            mission=REPO / "missions" / "basin_waypoints.yaml", seed=seed, camera="geometric"
        )
    ).execute()
    assert s["outcome"] == "success"
    assert (
        sum(e["status"] == "SUCCESS" and "GoToWaypoint" in e["node"] for e in node_events(s)) == 20
    )
    assert s["localization"]["position_error_m"]["max"] < 0.5


@pytest.mark.slow
def test_fig7_mission_reaches_every_waypoint_rendered():
    s = Run(
        RunOptions(mission=REPO / "missions" / "basin_waypoints.yaml", seed=1, camera="render")
    ).execute()
    assert s["outcome"] == "success"
    assert s["localization"]["position_error_m"]["max"] < 0.5


def test_xml_mission_as_groot_saves_it_flies(tmp_path):
    res = icedock(
        "run",
        REPO / "missions" / "survey_and_return.xml",
        "--seed",
        3,
        "--summary",
        tmp_path / "s.json",
        "--max-sim-time",
        300,
    )
    s = json.loads((tmp_path / "s.json").read_text())
    assert res.returncode == 0 and s["outcome"] == "success"
    assert (
        s["blackboard"]["legs"] == 2
    )  # the Script nodes ran in both subtree instances (autoremapped)
    # the _skipIf held the second leg's HoldPosition back
    assert [e["status"] for e in node_events(s) if "HoldPosition" in e["node"]].count(
        "SKIPPED"
    ) == 1


def test_rejections_are_listed_in_the_events_and_all_counted(tmp_path):
    """DVL outliers at 2 Hz of a 5 Hz DVL, 1 m/s each: the estimator's acceleration gate refuses
    each; the events list the first LISTED_EVENTS of each sensor and reason, in time order
    among the rest, and sensors.dvl.rejected counts every one."""
    from icedock.app.runtime import LISTED_EVENTS

    faults = tmp_path / "faults.yaml"
    faults.write_text("- {type: dvl_outlier, rate_hz: 2.0, magnitude_mps: 1.0}\n")
    res = icedock(
        "run",
        MISSIONS / "two_waypoints.yaml",
        "--faults",
        faults,
        "--max-sim-time",
        40,
        "--summary",
        tmp_path / "s.json",
    )
    assert res.returncode in (0, 1), res.stderr
    s = json.loads((tmp_path / "s.json").read_text())
    dvl = s["sensors"]["dvl"]
    # (an outlier that follows another can pass the gate: not every one is refused)
    assert LISTED_EVENTS < dvl["rejected"]["implausible_acceleration"] <= dvl["outliers"]
    listed = Counter((e["sensor"], e["rejected"]) for e in s["events"] if "rejected" in e)
    counted = {(n, r): k for n, c in s["sensors"].items() for r, k in c.get("rejected", {}).items()}
    assert listed == {key: min(k, LISTED_EVENTS) for key, k in counted.items()}
    times = [e["t"] for e in s["events"]]
    assert times == sorted(times)


def test_each_reanchoring_is_in_the_events_with_the_frame_that_justified_it(tmp_path):
    """A 1 °/s gyro bias step at 10 s (a shock's worth): the heading runs off, tag frames fail
    their χ² test and the filter re-anchors from them; each re-anchoring is an event whose NIS
    is above the threshold that triggers one."""
    from icedock.estimation.config import LocalizationConfig
    from icedock.estimation.updates import chi2_threshold

    faults = tmp_path / "faults.yaml"
    faults.write_text("- {type: gyro_bias_step, deg_per_h: 3600, start_s: 10}\n")
    summary = tmp_path / "s.json"
    mission = MISSIONS / "two_waypoints.yaml"
    icedock("run", mission, "--faults", faults, "--max-sim-time", 60, "--summary", summary)
    s = json.loads(summary.read_text())
    loc = s["localization"]
    events = [e for e in s["events"] if "reanchoring" in e]
    assert len(events) == len(loc["reanchorings"]) == loc["reinitializations"] > 0
    probability = LocalizationConfig().markers.reinit_probability
    for k, (e, r) in enumerate(zip(events, loc["reanchorings"]), start=1):
        assert e["reanchoring"] == k and e["dof"] == r["dof"]
        assert e["t"] == pytest.approx(r["t"], abs=1e-3)  # rounded to 3 digits, the record to 4
        assert e["nis"] > chi2_threshold(probability, e["dof"])


def test_a_leaf_raising_at_every_retry_lists_the_first_faults_and_keeps_all(tmp_path):
    from icedock.app.runtime import LISTED_EVENTS

    summary = tmp_path / "s.json"
    res = icedock("run", MISSIONS / "raises_on_every_retry.yaml", "--summary", summary)
    assert res.returncode == 3, res.stderr
    s = json.loads(summary.read_text())
    listed = [e["error"] for e in s["events"] if "error" in e]
    assert len(s["errors"]) == 50 > LISTED_EVENTS
    assert listed == s["errors"][:LISTED_EVENTS]


PROBABILITY_ABORT = """scenario: basin:front
main: Dock
trees:
  Dock:
    Sequence:
      - Script: {code: "p := 0.4; far := 1/0"}
      - StartDocking
      - ReactiveSequence:
          - DockingConditions:
              mode: probability
              threshold: 0.8
              children: [{ProbabilityScore: {score: "{p}"}}, Glideslope]
          - DockingInProgress
"""


def test_the_summary_is_json_every_reader_parses(tmp_path):
    """An attempt aborted at its first tick had no distance sample (Python wrote Infinity),
    and an infinite blackboard value was written as Infinity too: neither is JSON (an audit;
    JavaScript's JSON.parse and jq refuse or mangle it).  Strict parsing, and the distance is
    where the nose was, ~4 m out in front of the dock."""
    mission = tmp_path / "m.yaml"
    mission.write_text(PROBABILITY_ABORT)
    res = icedock("run", mission, "--seed", 1, "--max-sim-time", 4, "--json")
    assert res.returncode == 1, res.stderr

    def refuse(name):
        raise ValueError(f"{name} in the summary")

    s = json.loads(res.stdout, parse_constant=refuse)
    (attempt,) = s["attempts"]
    assert attempt["error"].startswith("score:") and 3.0 < attempt["min_distance_m"] < 5.0
    assert s["blackboard"]["far"] is None


def test_the_summary_says_which_faults_the_run_ended_before(tmp_path):
    """An audit: a fault timed after --max-sim-time was accepted and silently never acted."""
    faults = tmp_path / "f.yaml"
    faults.write_text(
        "- {type: dvl_dropout, start_s: 1, end_s: 2}\n- {type: usbl_dropout, start_s: 400}\n"
    )
    res = icedock("run", MISSIONS / "two_waypoints.yaml", "--faults", faults, "--max-sim-time", 3)
    assert res.returncode == 1, res.stderr  # the time limit
    assert (
        "faults       2; never active, the run ended at 3.0 s: faults[1] (usbl_dropout) from"
        " 400 s" in res.stdout
    )
