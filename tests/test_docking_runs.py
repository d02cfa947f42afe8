"""Docking in the loop: the paper's algorithm flies the simulated vehicle into the real MuJoCo
dock on its own estimate, and the simulator judges the result (``docked.truth``).

Default: a short docking from in front of the dock, and one occluded sequence (every marker
withheld).  ``-m slow``: the acceptance runs of docs/docking.md — basin_docking.yaml for seeds
1-20 (and rendered, seed 1), the 10-sequence series for seeds 1-3, the occluded mission for
20 seeds, a 0.35 m dock calibration error and a snag.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from icedock.app.judge import AXIAL_TOLERANCE
from icedock.app.recording import read_chunks
from icedock.app.runtime import Run, RunOptions
from icedock.sim.scenario import Dock

HERE = Path(__file__).parent
REPO = HERE.parent
MISSIONS = REPO / "missions"
FAULTS = REPO / "sim" / "fault_specs"


def fly(
    mission: Path,
    seed: int,
    faults: Path | None = None,
    camera: str = "geometric",
    max_sim_time: float = 900.0,
    listeners=(),
    record: Path | None = None,
):
    run = Run(
        RunOptions(
            mission=mission,
            seed=seed,
            faults=faults,
            camera=camera,
            max_sim_time=max_sim_time,
            record=record,
        )
    )
    run.evaluation.listeners.extend(listener(run) for listener in listeners)
    return run.execute()


def assert_docked(s: dict) -> None:
    assert s["outcome"] == "success", (s["last_error"], s["attempts"])
    assert s["docked"] == {"claimed": True, "truth": True}, s["attempts"]
    last = s["attempts"][-1]
    assert last["final_stage"] == "COMPLETED" and last["truth"] is True
    # the nose tip reached the goal: at the end stop (contact penetration is millimetres), and
    # inside the tube's radial clearance of its axis, a hull not tilted (the judge allows a
    # tilted hull's tip further out; these missions fly the nose to the axis)
    reach = np.hypot(AXIAL_TOLERANCE, Dock().radial_clearance + AXIAL_TOLERANCE)
    assert last["min_distance_m"] < reach


def assert_no_false_claim(s: dict) -> None:
    assert not any(e.get("false_claim") for e in s["events"])
    for a in s["attempts"]:
        assert a["claimed"] <= bool(a["truth"]), a  # claimed ⇒ true


def test_docks_from_in_front_of_the_dock(tmp_path):
    s = fly(
        HERE / "missions" / "dock_from_front.yaml",
        seed=1,
        max_sim_time=200.0,
        record=tmp_path / "r.rrd",
    )
    assert_docked(s)
    stages = [e["docking_state"] for e in s["events"] if "docking_state" in e]
    assert stages == ["STARTING", "IN_PROGRESS", "FINISHING", "COMPLETED"]
    # first time; the arms may guide the nose (the estimate's lateral error at the tube, a few
    # cm from the dock's and the camera's calibration, is beyond the tube's 3 cm clearance)
    assert len(s["attempts"]) == 1
    assert s["sensors"]["dock_contact"]["samples"] > 0
    # the recording, read back by Rerun's reader, shows the stages, the scores and the switch
    chunks = read_chunks(tmp_path / "r.rrd")
    texts = [str(v) for b in chunks["/docking/state"] for v in b.column("TextLog:text").to_pylist()]
    assert [t.strip("[]'\"") for t in texts] == stages
    assert "/docking/score_MarkerVisibility" in chunks and "/docking/score_Glideslope" in chunks
    forces = [
        v
        for b in chunks["/metrics/switch_force_n"]
        for v in b.column("Scalars:scalars").to_pylist()
    ]
    assert max(f[0] for f in forces) > 2.0  # closed at the end


def test_occluded_sequence_docks_blind():
    s = fly(
        MISSIONS / "occluded_docking.yaml",
        seed=1,
        faults=FAULTS / "occlude_all_tags.yaml",
        max_sim_time=400.0,
    )
    assert_docked(s)
    assert (
        s["sensors"]["camera"]["dropped"]["fault_occlusion"] > 0
    )  # markers were in view, and withheld
    assert s["localization"]["reanchorings"] == []


def test_a_false_claim_fails_the_run(tmp_path):
    """The tree ends SUCCESS with docking_state COMPLETED 3 m from the goal: the run's outcome
    is failure (exit 1), with a false_claim event, whatever the tree says."""
    from click.testing import CliRunner
    from icedock.app.cli import main

    summary = tmp_path / "s.json"
    result = CliRunner().invoke(
        main,
        ["run", str(HERE / "missions" / "false_claim.yaml"), "--seed", "1"]
        + ["--max-sim-time", "60", "--summary", str(summary)],
    )
    assert result.exit_code == 1, result.output
    assert "the tree claimed docked, the simulator saw no dock" in result.output
    s = json.loads(summary.read_text())
    assert (s["outcome"], s["tree_status"]) == ("failure", "SUCCESS")
    assert s["docked"] == {"claimed": True, "truth": False}
    assert [e["attempt"] for e in s["events"] if e.get("false_claim")] == [1]
    assert s["attempts"][0]["min_distance_m"] > 1.0  # nowhere near the end stop


# --------------------------------------------------------------------------- acceptance (slow)
@pytest.mark.slow
@pytest.mark.parametrize("seed", range(1, 21))
def test_basin_docking_mission_docks(seed):
    s = fly(MISSIONS / "basin_docking.yaml", seed)
    assert_docked(s)
    assert_no_false_claim(s)


@pytest.mark.slow
def test_basin_docking_mission_docks_with_the_rendered_camera():
    os.environ.setdefault("MUJOCO_GL", "egl")
    s = fly(MISSIONS / "basin_docking.yaml", 1, camera="render")
    assert_docked(s)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_series_docks_all_ten_sequences(seed):
    s = fly(MISSIONS / "basin_docking_series.yaml", seed, max_sim_time=3600.0)
    assert_docked(s)
    assert_no_false_claim(s)
    completed = [a for a in s["attempts"] if a["final_stage"] == "COMPLETED"]
    assert len(completed) == 10 and all(a["truth"] for a in completed)


@pytest.mark.slow
def test_occluded_docks_on_at_least_18_of_20_seeds_and_every_failure_is_detected():
    docked = 0
    for seed in range(1, 21):
        s = fly(MISSIONS / "occluded_docking.yaml", seed, faults=FAULTS / "occlude_all_tags.yaml")
        assert_no_false_claim(s)
        if s["docked"]["truth"]:
            docked += 1
            continue
        # not docked: the tree says why (a detected error), and ends in the safe branch
        assert s["outcome"] == "failure" and all(
            a["final_stage"] == "ERROR" and a["error"] for a in s["attempts"]
        ), s["attempts"]
    assert docked >= 18


def fly_tracked(mission: Path, seed: int, faults: Path, record: Path | None = None):
    """A run's summary and its true nose track, (t, nose x in the true dock frame) at 50 Hz."""
    track: list[tuple[float, float]] = []

    def nose_track(run):
        return lambda t, truth, est: track.append((t, run.world.judge.nose_in_dock()[0]))

    return fly(mission, seed, faults=faults, listeners=[nose_track], record=record), track


def reached(s: dict, name: str) -> bool:
    """Whether the node called ``name`` succeeded during the run."""
    return any(
        e.get("node", "").endswith(f"({name})") and e["status"] == "SUCCESS" for e in s["events"]
    )


def last_progress_before(track, t_start, t_end, progress=0.05):
    """When the true nose last advanced ``progress`` along the axis between ``t_start`` and
    ``t_end``."""
    ts = np.array([t for t, _ in track if t_start <= t <= t_end])
    xs = np.array([x for t, x in track if t_start <= t <= t_end])
    best, since = np.inf, ts[0]
    for t, x in zip(ts, xs):
        if x < best - progress:
            best, since = x, t
    return since


@pytest.mark.slow
def test_a_lateral_dock_calibration_error_catches_on_the_arms_and_is_detected():
    # the occluded condition set (glideslope only) lets it go in: the paper's marker check would
    # refuse at once, the centre tag being hidden behind the tube from 0.35 m off the axis
    s, track = fly_tracked(
        MISSIONS / "occluded_docking.yaml", 1, FAULTS / "dock_lateral_error.yaml"
    )
    assert s["outcome"] == "failure" and s["docked"] == {"claimed": False, "truth": False}
    assert len(s["attempts"]) == 3  # the first try and two retries
    for a in s["attempts"]:
        assert a["arm_contact"] and a["error"] == "stuck" and a["final_stage"] == "ERROR"
        stopped = last_progress_before(track, a["start_s"], a["end_s"])
        assert a["end_s"] - stopped <= 10.0 + 2.0  # stuck_time_s + 2 s
    assert s["tree_status"] == "FAILURE"
    assert reached(s, "safe_waypoint")  # before ending FAILURE

    # the paper's conditions: the centre tag is not in view off the axis, the marker score aborts
    s = fly(MISSIONS / "basin_docking.yaml", 1, faults=FAULTS / "dock_lateral_error.yaml")
    assert s["outcome"] == "failure" and s["docked"]["claimed"] is False and len(s["attempts"]) == 3
    assert all(a["error"].startswith("score:MarkerVisibility=") for a in s["attempts"])


@pytest.mark.slow
def test_a_snag_while_finishing_is_detected(tmp_path):
    s, track = fly_tracked(
        MISSIONS / "basin_docking.yaml",
        1,
        FAULTS / "snag_in_funnel.yaml",
        record=tmp_path / "r.rrd",
    )
    assert s["outcome"] == "failure" and s["docked"]["claimed"] is False
    stages = [e["docking_state"] for e in s["events"] if "docking_state" in e]
    assert (
        stages == ["STARTING", "IN_PROGRESS", "FINISHING", "ERROR"] * 3
    )  # caught after entering the funnel, each time
    for a in s["attempts"]:
        assert a["arm_contact"] and a["error"] == "stuck"
        assert a["end_s"] - last_progress_before(track, a["start_s"], a["end_s"]) <= 10.0 + 2.0
    # out of the funnel, then the safe waypoint, then FAILURE: the safe state (an audit
    # found the snagged vehicle pulling at the waypoint from the funnel for 120 s, and failing)
    assert reached(s, "clear_dock") and reached(s, "safe_waypoint")
    # the recording's log says why: the faults as they start, each stuck detection, each recovery
    log = [
        v[0]
        for b in read_chunks(tmp_path / "r.rrd")["/log"]
        for v in b.column("TextLog:text").to_pylist()
    ]
    assert sum(t.startswith("fault ") for t in log) == 2
    assert sum(t == "docking: stuck detected (stuck)" for t in log) == 3
    assert sum(t.startswith("docking: recovery") for t in log) == 2


def test_the_xml_docking_mission_is_the_yaml_one():
    from icedock.missions import load
    from icedock.missions.canonical import dump

    xml, yaml = load(MISSIONS / "basin_docking.xml"), load(MISSIONS / "basin_docking.yaml")
    assert (
        yaml.scenario == xml.scenario == "basin:docked"
    )  # XML: the root's icedock_scenario attribute
    assert dump(xml) == dump(yaml)
