"""The mission commands of the CLI: output, exit status, nothing half-written."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest
from click.testing import CliRunner
from icedock.app import mission_commands
from icedock.app.cli import main

EXAMPLES = Path(__file__).parent.parent / "missions" / "examples"
RETRY = str(EXAMPLES / "retry_demo.yaml")


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_validate(tmp_path):
    ok = run("validate", *sorted(EXAMPLES.glob("*.yaml")))
    assert ok.exit_code == 0 and ok.output.count(": ok") == 2
    bad = tmp_path / "bad.yaml"
    bad.write_text("trees:\n  Main: {Sleep: {msec: -1}}\n")
    result = run("validate", RETRY, bad)
    assert result.exit_code == 2
    assert (
        result.stderr == f"error: {bad}:2:24: trees.Main/Sleep: parameter 'msec': "
        "value -1 out of range [0, inf)\n"
    )
    assert result.stdout == f"{RETRY}: ok\n"  # the good file is still listed (issue 17)


def test_nodes_reference_lists_every_node_and_port():
    out = run("nodes").output
    assert "RetryUntilSuccessful (Decorator, exactly 1 child)" in out
    assert "    msec (input, int in [0, inf), ms, required): time allowed to the child" in out
    assert (
        "    hz (input, float in [0.001, inf), Hz, default 10.0): ticking rate of the child" in out
    )
    # the checkers are Actions to BT.CPP; which ones DockingConditions takes is said
    assert "Glideslope (Action, a score checker, no children)" in out
    listed = {m["id"]: m for m in json.loads(run("nodes", "--json").output)}
    assert listed["DockContact"]["checker"] and not listed["Sleep"]["checker"]


def test_tree_text_and_dot():
    assert run("tree", RETRY).output.startswith("RetryDemo\n└── Sequence\n")
    assert run("tree", "--dot", RETRY).output.startswith('digraph "RetryDemo" {')


def test_schema_to_stdout_and_file(tmp_path):
    assert json.loads(run("schema").output)["title"] == "icedock mission"
    target = tmp_path / "mission.schema.json"
    assert run("schema", "-o", target).exit_code == 0
    assert json.loads(target.read_text())["required"] == ["trees"]
    assert [p.name for p in tmp_path.iterdir()] == ["mission.schema.json"]  # no temporary left


def test_fmt_prints_the_canonical_form_with_the_comments():
    out = run("fmt", RETRY).output
    code = [line for line in out.splitlines() if not line.lstrip().startswith("#")]
    assert code[:4] == ["main: RetryDemo", "trees:", "  RetryDemo:", "    Sequence:"]
    source = Path(RETRY).read_text()
    comments = [line.strip() for line in source.splitlines() if line.lstrip().startswith("#")]
    assert comments and all(c in out for c in comments)


COMMENTED = """# header
scenario: basin:front   # the start
main: M
trees:
  # the main tree
  M:
    Sequence:
      # first, wait
      - Sleep: {msec: 10}   # ten ms
      - Sleep:
          msec: 20  # twenty
      # a hash in a string is no comment
      - Script: {code: "x := '#not'"}
      - Inverter:
          # the child
          child: AlwaysFailure
  # a second tree
  Other: AlwaysSuccess  # trailing
# end of file
"""
FORMATTED = """# header
scenario: basin:front  # the start
main: M
trees:
  # the main tree
  M:
    Sequence:
      # first, wait
      - Sleep: {msec: 10}  # ten ms
      - Sleep: {msec: 20}  # twenty
      # a hash in a string is no comment
      - Script: {code: x := '#not'}
      - Inverter:
          # the child
          child: AlwaysFailure
  # a second tree
  Other: AlwaysSuccess  # trailing
# end of file
"""


def test_fmt_keeps_each_comment_with_its_node_and_checks_diffs_and_rewrites(tmp_path):
    messy, tidy = tmp_path / "messy.yaml", tmp_path / "tidy.yaml"
    messy.write_text(COMMENTED)
    tidy.write_text(FORMATTED)
    assert run("fmt", messy).output == FORMATTED
    check = run("fmt", "--check", messy, tidy)
    assert check.exit_code == 1 and check.stdout == f"would reformat {messy}\n"
    assert "1 would change, 1 already formatted" in check.stderr
    assert messy.read_text() == COMMENTED  # --check writes nothing
    diff = run("fmt", "--diff", messy)
    assert diff.exit_code == 1 and "-      - Sleep:\n-          msec: 20  # twenty\n" in diff.stdout
    assert "+      - Sleep: {msec: 20}  # twenty\n" in diff.stdout
    assert run("fmt", "-i", messy, tidy).stdout == f"reformatted {messy}\n"
    assert messy.read_text() == FORMATTED and run("fmt", "--check", messy).exit_code == 0
    assert run("fmt", messy).output == FORMATTED  # idempotent


def test_fmt_in_place_writes_nothing_when_one_file_is_bad(tmp_path):
    messy, bad = tmp_path / "messy.yaml", tmp_path / "bad.yaml"
    messy.write_text(COMMENTED)
    bad.write_text("trees:\n  Main: {Sleep: {msec: -1}}\n")
    result = run("fmt", "-i", messy, bad)
    assert result.exit_code == 2 and f"{bad}:2:" in result.stderr
    assert messy.read_text() == COMMENTED
    xml = run("fmt", "--check", EXAMPLES / "groot_dock_check.xml")
    assert xml.exit_code == 2 and "import-xml" in xml.stderr
    both = run("fmt", "--check", "-i", messy)
    assert both.exit_code == 2 and "exclude each other" in both.stderr


def test_fmt_keeps_every_comment_of_every_packaged_mission_and_its_meaning(tmp_path):
    import shutil

    from icedock.missions import load
    from icedock.missions.canonical import dump, formatted

    root = tmp_path / "missions"  # a copy: includes resolve as in the original
    shutil.copytree(Path(__file__).parent.parent / "missions", root)
    for path in sorted(root.rglob("*.yaml")):
        source = path.read_text()
        mission = load(path)
        text = formatted(mission, source)
        comments = [line.strip() for line in source.splitlines() if line.lstrip().startswith("#")]
        assert all(c in text for c in comments), path
        path.write_text(text)
        again = load(path)
        assert dump(again) == dump(mission), path
        assert formatted(again, text) == text, path  # idempotent


def test_the_packaged_missions_are_in_canonical_form():
    packaged = sorted((Path(__file__).parent.parent / "missions").rglob("*.yaml"))
    check = run("fmt", "--check", *packaged)
    assert check.exit_code == 0, check.stdout


def test_fmt_writes_a_long_leaf_a_parameter_a_line_its_comments_with_them(tmp_path):
    """A path's rows each on a line, as one writes them, and a comment above a parameter stays
    above it (flow style would wrap them mid-row at the width)."""
    path = tmp_path / "path.yaml"
    path.write_text(
        "main: M\ntrees:\n  M:\n    FollowPath:\n      frame: nav\n"
        "      # north, east, depth, heading\n      waypoints: [[1.0, 2.0, 3.0, 0.0], [4.0, 5.0,"
        " 3.0, 90.0]]\n      speed: 1.0\n"
    )
    assert run("fmt", path).output.splitlines()[3:] == [
        "    FollowPath:",
        "      # north, east, depth, heading",
        "      waypoints:",
        "        - [1.0, 2.0, 3.0, 0.0]",
        "        - [4.0, 5.0, 3.0, 90.0]",
        "      frame: nav",
        "      speed: 1.0",
    ]


@pytest.mark.parametrize("last", [False, True], ids=["then_a_sibling", "last_in_the_file"])
def test_a_comment_between_a_short_leafs_parameters_goes_above_it(tmp_path, last):
    """Written on one line, the leaf's parameters stand for it: the comment went to the next
    node, or to the end of the file after the last one (an audit); export-xml places it so too."""
    leaf = (
        "  - GoToWaypoint:\n      x: 1.0\n      # the approach depth\n      y: 2.0\n      z: 3.0\n"
    )
    sibling = "  - Sleep: {msec: 5}\n"
    body = sibling + leaf if last else leaf + sibling
    path = tmp_path / "m.yaml"
    path.write_text("main: M\ntrees:\n  M:\n    Sequence:\n" + textwrap.indent(body, "    "))
    out = run("fmt", path).output.splitlines()
    at = out.index("      - GoToWaypoint: {x: 1.0, y: 2.0, z: 3.0}")
    assert out[at - 1] == "      # the approach depth" and out[-1].strip() != "# the approach depth"
    xml = run("export-xml", path).output.splitlines()
    at = xml.index('      <GoToWaypoint x="1.0" y="2.0" z="3.0"/>')
    assert xml[at - 1] == "      <!-- the approach depth -->"


def test_fmt_keeps_the_comments_inside_a_flow_mapping(tmp_path):
    """An audit: ruamel attaches no comment inside ``{...}`` to the data, and fmt -i dropped
    them; each now stays with its node, an end-of-line one on its line, one on its own line
    above it."""
    path = tmp_path / "m.yaml"
    path.write_text(
        "main: M\ntrees:\n  M:\n    Sequence:\n      - Sleep: {msec: 10, # why\n"
        "          name: nap}\n      - Sleep: {msec: 20,\n          # how long\n"
        "          name: long}\n"
    )
    assert run("fmt", path).output.splitlines()[4:] == [
        "      - Sleep: {name: nap, msec: 10}  # why",
        "      # how long",
        "      - Sleep: {name: long, msec: 20}",
    ]


def test_fmt_in_place_leaves_a_packaged_mission_named_by_its_name_alone():
    result = run("fmt", "-i", "basin_docking")
    assert result.exit_code == 2 and "a packaged mission" in result.stderr
    assert "icedock fmt basin_docking > basin_docking.yaml" in result.stderr


def test_tick_prints_status_and_blackboard():
    result = run("tick", RETRY)
    assert result.exit_code == 0
    assert result.output == (
        'status: SUCCESS\nticks: 7\ntime: 0.6 s\nblackboard:\n  docked: true\n  stage: "final"\n'
    )
    failing = run("tick", EXAMPLES / "guarded_transit.yaml", "--step-ms", 250)
    assert (
        failing.exit_code == 1
        and "status: FAILURE" in failing.output
        and "time: 1.5 s" in failing.output
    )


def test_tick_initial_entries_and_timeouts(tmp_path):
    mission = tmp_path / "m.yaml"
    mission.write_text("trees:\n  Main: {Sleep: {msec: '{ms}'}}\n")
    done = run("tick", mission, "--set", "ms=300")
    assert done.exit_code == 0 and "ticks: 4" in done.output and "  ms: 300" in done.output
    running = run("tick", mission, "--set", "ms=300", "--max-ticks", 2)
    assert running.exit_code == 1 and "status: RUNNING" in running.output
    unresolved = run("tick", mission)
    assert (
        unresolved.exit_code == 2 and "blackboard entry 'ms' is never written" in unresolved.stderr
    )
    for bad in ("nonsense", "a b=1", "=1", "1x=2"):  # not key=value with a blackboard key
        refused = run("tick", mission, "--set", bad)
        assert refused.exit_code == 2 and "expected key=value" in refused.stderr, bad


@pytest.mark.parametrize(
    "value, entry",
    [
        ("3", "3"),
        ("[1, 2]", "[1, 2]"),
        ("@home", '"@home"'),  # not YAML: the text
        ("[1,2", '"[1,2"'),
        ("{a: 1}", '"{a: 1}"'),  # YAML, but no value a port takes: the text
        ("!!python/object:os.system", '"!!python/object:os.system"'),
        ("&a [*a]", '"&a [*a]"'),  # a list holding itself
    ],
)
def test_tick_set_takes_yaml_values_or_else_the_text(tmp_path, value, entry):
    mission = tmp_path / "m.yaml"
    mission.write_text("trees:\n  Main: {Script: {code: 'b := 1'}}\n")
    result = run("tick", mission, "--set", f"a={value}")
    assert result.exit_code == 0 and f"  a: {entry}\n" in result.output, result.output


def test_internal_errors_exit_3(monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(mission_commands, "text_tree", broken)
    result = run("tree", RETRY)
    assert result.exit_code == 3 and result.stderr == "internal error: RuntimeError: boom\n"


def test_the_schema_takes_what_the_loader_takes(tmp_path):
    """An unquoted {t} is a YAML mapping the loader reads as the reference, for an input or an
    output port: an editor using the schema must not flag it (audits), nor take a mapping that
    holds a value."""
    import jsonschema
    from ruamel.yaml import YAML

    schema = json.loads(run("schema").output)
    mission = tmp_path / "m.yaml"
    mission.write_text(
        "main: M\ntrees:\n  M:\n    Sequence:\n      - Script: {code: 't := 5'}\n"
        "      - Sleep: {msec: {t}}\n      - SetBlackboard: {value: 3, output_key: {u}}\n"
    )
    assert run("validate", mission).exit_code == 0
    data = YAML(typ="safe").load(mission.read_text())
    jsonschema.Draft202012Validator(schema).validate(data)
    data["trees"]["M"]["Sequence"][2]["SetBlackboard"]["output_key"] = {"u": 1}
    assert not jsonschema.Draft202012Validator(schema).is_valid(data)
    data["trees"]["M"]["Sequence"][2]["SetBlackboard"]["output_key"] = {"u": None}
    data["trees"]["M"]["Sequence"][1]["Sleep"]["msec"] = {"t": 1}
    assert not jsonschema.Draft202012Validator(schema).is_valid(data)


def test_conversions_refuse_an_output_no_command_would_read_back(tmp_path):
    """YAML written into a .xml file, or XML into another, is read back as the other format."""
    mission = tmp_path / "m.yaml"
    mission.write_text("main: M\ntrees:\n  M: {Sleep: {msec: 1}}\n")
    xml_file = tmp_path / "m.xml"
    assert run("export-xml", mission, "-o", xml_file).exit_code == 0
    for command, source, target in (
        ("export-xml", mission, tmp_path / "out.yaml"),
        ("import-xml", xml_file, tmp_path / "out.xml"),
    ):
        res = run(command, source, "-o", target)
        assert res.exit_code == 2 and "no command would read back" in res.stderr
        assert not target.exists()
    assert run("import-xml", xml_file, "-o", tmp_path / "back.yaml").exit_code == 0


def test_tick_exits_3_after_a_fault_as_run_does(tmp_path):
    """An audit: the fault (an entry read before it is written) failed the node, the Fallback
    went on to SUCCESS, and tick exited 0 where icedock run ends the run in error."""
    path = tmp_path / "m.yaml"
    path.write_text(
        "main: M\ntrees:\n  M:\n    Fallback:\n      - Sleep: {msec: '{ms}'}\n"
        "      - SetBlackboard: {value: '100', output_key: '{ms}'}\n"
    )
    result = run("tick", path)
    assert result.exit_code == 3 and "status: SUCCESS" in result.output
    assert f"fault: {path}:5:9: " in result.stderr and "'ms' has not been written" in result.stderr


def test_tick_reports_the_time_of_its_last_tick_finished_or_not(tmp_path):
    """An audit: a tree still RUNNING after one tick (at t = 0) reported 0.1 s, a step late."""
    path = tmp_path / "sleep.xml"
    path.write_text(
        '<root BTCPP_format="4"><BehaviorTree ID="M"><Sleep msec="1000"/></BehaviorTree></root>\n'
    )
    for max_ticks, status, ticks, time_s in ((1, "RUNNING", 1, 0.0), (3, "RUNNING", 3, 0.2)):
        result = CliRunner().invoke(main, ["tick", str(path), "--json", "--max-ticks", max_ticks])
        got = json.loads(result.stdout)
        assert (got["status"], got["ticks"]) == (status, ticks)
        assert got["time_s"] == pytest.approx(time_s)
    result = CliRunner().invoke(main, ["tick", str(path), "--json"])
    got = json.loads(result.stdout)  # the tick at 1.0 s finds the sleep over
    assert (got["status"], got["ticks"]) == ("SUCCESS", 11) and got["time_s"] == pytest.approx(1.0)


def test_text_an_entry_cannot_take_says_why(tmp_path):
    """An audit: "'1.7' is not one" for an entry typed double, when 1.7 is one, out of the
    port's range [0, 1]."""
    path = tmp_path / "p.yaml"
    path.write_text(
        "trees:\n  P:\n    Sequence:\n"
        "      - SetBlackboard: {output_key: a, value: '1.7'}\n"
        "      - DockingConditions:\n          - ProbabilityScore: {score: '{a}'}\n"
    )
    result = CliRunner().invoke(main, ["tick", str(path)])
    assert result.exit_code == 3  # a fault
    assert "entry 'a' is typed double by a port that reads it: '1.7': value 1.7 out of range" in (
        result.stderr
    )


def test_tick_refuses_vehicle_nodes_once_per_node_written():
    # basin_waypoints calls VisitAndReturn ten times: the two GoToWaypoints were 20 lines
    result = CliRunner().invoke(main, ["tick", "basin_waypoints"])
    lines = result.stderr.splitlines()
    assert result.exit_code == 2 and len(lines) == 2, result.stderr
    assert all("which this run does not provide" in line for line in lines)


def test_export_xml_says_which_included_file_must_be_exported_too(tmp_path):
    """An audit: the XML includes lib/l.xml for a YAML include lib/l.yaml; with no such file
    yet, the output failed to validate and nothing said why."""
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "l.yaml").write_text("trees:\n  L: AlwaysSuccess\n")
    path = tmp_path / "m.yaml"
    path.write_text("main: M\ninclude: lib/l.yaml\ntrees:\n  M: {SubTree: {id: L}}\n")
    result = run("export-xml", path, "-o", tmp_path / "out" / "m.xml")
    assert result.exit_code == 0
    assert "note: lib/l.yaml is included as lib/l.xml, which does not exist yet" in result.stderr
    assert (
        run("export-xml", tmp_path / "lib" / "l.yaml", "-o", tmp_path / "lib" / "l.xml").exit_code
        == 0
    )
    again = run("export-xml", path, "-o", tmp_path / "out" / "m.xml")
    assert again.exit_code == 0 and "note:" not in again.stderr
    assert run("validate", tmp_path / "out" / "m.xml").exit_code == 0
