"""What comes packaged, listed (scenarios, faults, missions); ``run --dry-run``; the summary's
metadata and the sensor figures of what reached the vehicle."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from icedock.sim.faults import FAULT_TYPES, load_faults
from icedock.sim.scenario import load_scenario
from icedock.sim.sensor_suite import SENSORS

HERE = Path(__file__).parent
REPO = HERE.parent


def icedock(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "icedock", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
    )


def test_faults_lists_every_type_with_fields_units_and_an_example_that_loads(tmp_path):
    res = icedock("faults", "--json")
    assert res.returncode == 0, res.stderr
    rows = json.loads(res.stdout)
    assert [r["type"] for r in rows] == list(FAULT_TYPES)
    examples = tmp_path / "examples.yaml"
    examples.write_text("\n".join(r["example"] for r in rows) + "\n")
    assert [f.type for f in load_faults(examples)] == list(FAULT_TYPES)  # each example is valid
    drift = next(r for r in rows if r["type"] == "pressure_drift")
    assert {
        "name": "rate_hpa_per_h",
        "type": "float",
        "unit": "hPa/h",
        "range": [-1000.0, 1000.0],
        "required": True,
        "default": None,
    } in drift["fields"]
    text = icedock("faults").stdout
    assert (
        "rate_hpa_per_h: float [hPa/h], -1000 to 1000, required" in text
        and "example: - {type: snag" in text
    )
    # a vector's shape, unit and range, and the tag-id choice (an audit: 'tuple', 'Any')
    assert "velocity_mps: [float, float, float] [m/s], -3 to 3, required" in text
    assert "ids: 'all' | list[int], default 'all'" in text
    # what each acts on: the sensor whose spec declares it, the world, or a told calibration
    on = {r["type"]: r["acts_on"] for r in rows}
    assert on["dvl_outlier"] == "dvl" and on["turbidity"] == "camera" and on["snag"] == "world"
    assert on["dock_calibration_error"] == "calibration"
    assert set(on.values()) <= {spec.name for spec in SENSORS} | {"world", "calibration"}


def test_scenarios_and_missions_list_what_run_accepts(tmp_path):
    scenarios = json.loads(icedock("scenarios", "--json").stdout)
    for s in scenarios:
        for start in s["starts"]:
            assert load_scenario(f"{s['name']}:{start}").start is not None
    assert {"name": "basin", "starts": ["docked", "front"], "imu": "kvh1750"}.items() <= next(
        s for s in scenarios if s["name"] == "basin"
    ).items()
    missions = json.loads(icedock("missions", "--json").stdout)
    names = [m["name"] for m in missions]
    assert "basin_docking.yaml" in names and all(m["about"] for m in missions)
    # an XML mission's own leading comment, not one Groot2 writes inside <root>
    assert not any("Node Models" in m["about"] for m in missions)
    # a listed mission validates from any folder
    res = icedock("validate", REPO / "missions" / names[0], cwd=tmp_path)
    assert res.returncode == 0, res.stderr


def test_dry_run_reports_every_file_error_at_once_and_writes_nothing(tmp_path):
    mission, faults = tmp_path / "m.yaml", tmp_path / "f.yaml"
    mission.write_text("main: M\ntrees:\n  M:\n    Sequence:\n      - GoToWaypont: {x: 1}\n")
    # a thruster is the vehicle's: named whatever the scenario (an audit: dropped with it)
    faults.write_text("- {type: nosuch}\n- {type: thruster_failure, thruster: t9, mode: dead}\n")
    res = icedock(
        "run",
        mission,
        "--faults",
        faults,
        "--scenario",
        "nosuch",
        "--dry-run",
        "--summary",
        tmp_path / "s.json",
    )
    assert res.returncode == 2
    errors = [line for line in res.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 4
    assert f"{mission}:5:9" in errors[0] and "GoToWaypoint" in errors[0]
    assert "no such scenario" in errors[1] and f"{faults}:1:4" in errors[2]
    assert f"{faults}:2:28: faults[1].thruster: no thruster 't9'" in errors[3]
    assert not (tmp_path / "s.json").exists()
    # a dry run that builds leaves the outputs of an earlier run as they were
    earlier = {tmp_path / "run.mcap": b"an earlier log", tmp_path / "run.rrd": b"a recording"}
    for path, content in earlier.items():
        path.write_bytes(content)
    ok = icedock(
        "run",
        REPO / "missions" / "basin_docking.yaml",
        "--dry-run",
        "--log",
        tmp_path / "run.mcap",
        "--record",
        tmp_path / "run.rrd",
    )
    assert ok.returncode == 0 and ok.stdout.startswith("ok: ")
    assert {path: path.read_bytes() for path in earlier} == earlier


def test_the_summary_says_what_was_run_and_what_reached_the_vehicle(tmp_path):
    res = icedock(
        "run",
        HERE / "missions" / "dock_from_front.yaml",
        "--seed",
        1,
        "--max-sim-time",
        20,
        "--summary",
        tmp_path / "s.json",
    )
    assert res.returncode == 1  # a timeout, on purpose
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["schema_version"] == 3 and s["icedock_version"]
    assert s["mission"].endswith("dock_from_front.yaml") and s["scenario"] == "basin:front"
    assert s["camera"] == "geometric" and s["faults_file"] is None and s["max_sim_time_s"] == 20.0
    usbl, camera = s["sensors"]["usbl"], s["sensors"]["camera"]
    # the delayed USBL: each fix arrives after its message chain, about a second (docs/sensors.md)
    assert usbl["fixes_received"] > 10 and 0.3 < usbl["mean_delay_s"] < 2.0
    # 10 Hz frames, the last one or two still in flight (50 ms latency) at the end
    assert 198 <= camera["frames_received"] <= camera["samples"] == 200
    assert set(camera["detections_by_tag"]) <= {str(i) for i in range(16)}
    assert sum(camera["detections_by_tag"].values()) > 0


def test_nodes_name_and_formats_match_the_registry():
    from icedock.behaviors.registry import REGISTRY

    one = json.loads(icedock("nodes", "StartDocking", "--format", "json").stdout)
    model = REGISTRY.get("StartDocking")
    assert [n["id"] for n in one] == ["StartDocking"]
    assert [p["name"] for p in one[0]["ports"]] == list(model.ports)
    step = next(p for p in one[0]["ports"] if p["name"] == "step_size")
    assert (
        step["unit"] == "m"
        and step["default"] == model.ports["step_size"].default
        and not step["required"]
    )
    every = json.loads(icedock("nodes", "--format", "json").stdout)
    assert [n["id"] for n in every] == REGISTRY.ids()
    md = icedock("nodes", "Glideslope", "--format", "markdown").stdout
    assert md.startswith("### Glideslope") and "| `half_angle_deg` | input |" in md
    bad = icedock("nodes", "StartDockin")
    assert bad.returncode == 2 and "did you mean 'StartDocking'" in bad.stderr


def test_validate_json_reports_every_file_and_keeps_the_exit_status(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("main: M\ntrees:\n  M:\n    Sequence:\n      - GoToWaypont: {x: 1}\n")
    good = REPO / "missions" / "basin_docking.yaml"
    res = icedock("validate", good, bad, "--json")
    assert res.returncode == 2
    report = json.loads(res.stdout)
    assert [r["ok"] for r in report] == [True, False]
    (problem,) = report[1]["problems"]
    assert problem["line"] == 5 and problem["column"] == 9 and "GoToWaypoint" in problem["message"]
    assert icedock("validate", good, "--json").returncode == 0


def test_every_mission_command_takes_a_packaged_mission_by_name_from_any_folder(tmp_path):
    for args in (
        ("validate", "basin_docking", "basin_docking.xml"),
        ("tree", "examples/retry_demo"),
        ("tick", "examples/retry_demo"),
        ("fmt", "basin_waypoints"),
        ("export-xml", "survey_and_return"),
        ("run", "basin_docking", "--dry-run"),
    ):
        res = icedock(*args, cwd=tmp_path)
        assert res.returncode == 0, (args, res.stderr)
    # named by its packaged name, which runs it on any installation, not by this one's path
    assert res.stdout.startswith("ok: basin_docking.yaml, its scenario")
    icedock("run", "basin_docking", "--max-sim-time", 1, "--summary", "s.json", cwd=tmp_path)
    assert json.loads((tmp_path / "s.json").read_text())["mission"] == "basin_docking.yaml"
    # a file in the folder wins over a packaged mission of the same name
    (tmp_path / "basin_docking.yaml").write_text("main: M\ntrees:\n  M:\n    AlwaysSuccess: {}\n")
    res = icedock("tree", "basin_docking.yaml", cwd=tmp_path)
    assert res.returncode == 0 and "AlwaysSuccess" in res.stdout
    missing = icedock("validate", "nosuch", cwd=tmp_path)
    assert missing.returncode == 2 and "nosuch:1:1: cannot read file" in missing.stderr


def test_tick_json_gives_the_same_result_as_the_text_output():
    text = icedock("tick", "examples/retry_demo")
    as_json = icedock("tick", "examples/retry_demo", "--json")
    assert text.returncode == as_json.returncode == 0
    result = json.loads(as_json.stdout)
    assert (
        f"status: {result['status']}" in text.stdout and f"ticks: {result['ticks']}" in text.stdout
    )
    assert result["blackboard"] == {"docked": True, "stage": "final"} and result["faults"] == []
    assert f"time: {result['time_s']:g} s" in text.stdout


def test_every_command_has_examples_and_every_option_a_description():
    """Issue 17: help with examples on every command, each option described, defaults shown."""
    import click
    from icedock.app.cli import main

    for name, command in main.commands.items():
        assert "Example" in (command.help or ""), name
        for p in command.params:
            if isinstance(p, click.Option) and p.name != "help":
                assert p.help, (name, p.opts)
                unset = type(click.Option(["--x"]).default)  # click's "no default"
                has_default = not (
                    p.default is None or p.default is False or p.default == ()
                ) and not isinstance(p.default, unset)
                assert p.show_default or p.is_flag or not has_default, (name, p.opts)


def test_shell_completion_offers_commands_options_and_choices():
    """The README's completion lines: click's protocol, as bash calls it."""
    import os
    import subprocess
    import sys

    def complete(words: str, cword: int) -> list[str]:
        env = dict(os.environ, COMP_WORDS=words, COMP_CWORD=str(cword))
        env["_ICEDOCK_COMPLETE"] = "bash_complete"
        res = subprocess.run(
            [sys.executable, "-m", "icedock"], env=env, capture_output=True, text=True
        )
        return [line.split(",", 1)[1] for line in res.stdout.splitlines()]

    assert complete("icedock cam", 1) == ["campaign"]
    assert complete("icedock campaign --prot", 2) == ["--protocol"]
    assert sorted(complete("icedock campaign --protocol ", 3)) == ["faults", "occluded", "paper"]
    env = dict(os.environ, _ICEDOCK_COMPLETE="bash_source")
    script = subprocess.run([sys.executable, "-m", "icedock"], env=env, capture_output=True)
    assert b"complete -o nosort -F _icedock_completion icedock" in script.stdout


def test_validate_names_a_packaged_mission_as_run_does(tmp_path):
    """An audit: validate printed the site-packages path of a mission named by its name."""
    res = icedock("validate", "basin_docking", cwd=tmp_path)
    assert res.returncode == 0 and res.stdout == "basin_docking.yaml: ok\n"
    res = icedock("validate", "basin_docking", "--json", cwd=tmp_path)
    assert json.loads(res.stdout)[0]["file"] == "basin_docking.yaml"
