"""BehaviorTree.CPP 4 XML: conformance trees, round trips, the exported format, bad input.

The exported XML is checked structurally against the rules of BT.CPP 4's parser
(src/xml_parsing.cpp VerifyXML and createNodeFromXML), including what BT.CPP itself cannot check
through its Python binding (icedock's own nodes' ports); tests/test_bt_against_btcpp.py has BT.CPP
load and run it.
"""

from __future__ import annotations

import json
import re
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from bt_scripted import TEST_REGISTRY
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from icedock.app.cli import main as cli
from icedock.behaviors.node import CONDITIONS, ActionNode, Status
from icedock.behaviors.ports import Float, List, input_port, output_port
from icedock.config import InputError
from icedock.missions import canonical, load, xml
from icedock.missions.executive import Executive
from icedock.missions.model import Pos
from ruamel.yaml import YAML

ROOT = Path(__file__).parent.parent
CASES = ROOT / "tests" / "conformance" / "xml"
EXPECTED = YAML(typ="safe").load((CASES / "expected.yaml").read_text())
YAML_FILES = sorted((ROOT / "missions").rglob("*.yaml")) + sorted(
    (ROOT / "tests" / "conformance").glob("[!e]*.yaml")
)
XML_FILES = sorted((ROOT / "missions").rglob("*.xml")) + sorted(
    CASES.glob("*.xml")
)  # lib/: included only
# the round trips and format checks see every case's enums
REGISTRY = TEST_REGISTRY.extend()
for _expect in EXPECTED.values():
    REGISTRY.register_enums(_expect.get("enums", {}))
GROOT_EXAMPLE = ROOT / "missions" / "examples" / "groot_dock_check.xml"


def test_every_case_has_a_tree_and_an_expectation():
    assert sorted(p.stem for p in CASES.glob("*.xml")) == sorted(EXPECTED)
    assert len(EXPECTED) >= 40
    assert all(e.get("source") for e in EXPECTED.values())


def typed(board: dict) -> dict:
    return {key: (type(value).__name__, value) for key, value in board.items()}


@pytest.mark.parametrize("case", sorted(EXPECTED))
def test_conformance(case):
    expect = EXPECTED[case]
    registry = TEST_REGISTRY.extend()
    registry.register_enums(expect.get("enums", {}))
    with Executive(load(CASES / f"{case}.xml", registry), registry=registry) as ex:
        assert ex.run(0.1, 50).value == expect["status"]
        assert typed(ex.blackboard()) == typed(expect["blackboard"])  # 1, 1.0 and True differ
        faults = [d.message for d in ex.faults]
    if "fault" in expect:
        assert len(faults) == 1 and expect["fault"] in faults[0]
    else:
        assert faults == []


def test_built_in_nodes_and_conditions_are_all_covered():
    """Every BT.CPP built-in node and every pre/post condition appears in the suite."""
    used = set()
    for path in CASES.rglob("*.xml"):
        for element in ET.parse(path).iter():
            used.add(element.tag)
            used.update(a for a in element.attrib if a in CONDITIONS)
    assert xml.BUILTIN_NODES - used == set()
    assert set(CONDITIONS) - used == set()


# --------------------------------------------------------------------------- round trips
def through(path: Path, text: str, suffix: str):
    """Load ``text`` as if it were ``path`` with another suffix (includes resolve beside it)."""
    return load(path.with_suffix(suffix), REGISTRY, text=text)


@pytest.mark.parametrize("path", YAML_FILES, ids=lambda p: p.name)
def test_yaml_to_xml_to_yaml(path):
    original = load(path, REGISTRY)
    again = through(path, xml.dump(original, REGISTRY), ".xml")
    # the export points a YAML include at its XML sibling (missions/basin_docking.xml for the
    # series)
    expected = canonical.dump(original, REGISTRY)
    for include in original.includes:
        expected = expected.replace(include.path, str(Path(include.path).with_suffix(".xml")))
    assert canonical.dump(again, REGISTRY) == expected


@pytest.mark.parametrize("path", XML_FILES, ids=lambda p: p.name)
def test_xml_to_yaml_to_xml(path):
    original = load(path, REGISTRY)
    again = through(path, canonical.dump(original, REGISTRY), ".yaml")
    assert canonical.dump(again, REGISTRY) == canonical.dump(original, REGISTRY)
    assert xml.dump(again, REGISTRY) == xml.dump(original, REGISTRY)


def test_text_that_reads_as_a_number_keeps_its_type():
    """XML has no types: an untyped attribute reads as YAML reads it, unless marked as text."""
    mission = load(ROOT / "tests" / "conformance" / "switch.yaml", TEST_REGISTRY)
    exported = xml.dump(mission, TEST_REGISTRY)
    assert '<SetBlackboard value="2.0" output_key="n" _icedock_text="value"/>' in exported
    plain = through(CASES / "x.xml", exported.replace(' _icedock_text="value"', ""), ".xml")
    values = [
        c.params["value"].value for c in plain.main_tree.root.children if c.type == "SetBlackboard"
    ]
    assert values == ["b", 2.0]


def test_a_number_is_read_only_in_the_decimal_form_btcpp_reads(tmp_path):
    """An audit: msec="0x10", "1_000" and "+5" were read the YAML way (16, 1000, 5), where
    BT.CPP 4 reads 0 and 1 and refuses "+5": the same file flew another mission there."""
    path = tmp_path / "n.xml"
    sleeps = "".join(f'<Sleep msec="{v}"/>' for v in ("0x10", "1_000", "+5", "16"))
    path.write_text(
        '<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M"><Sequence>'
        f'{sleeps}<SetBlackboard value="0x1F" output_key="a"/>'
        '<SetBlackboard value="-2.5e3" output_key="b"/></Sequence></BehaviorTree></root>'
    )
    assert Float().from_string("-2.5e3") == -2500.0
    with pytest.raises(ValueError, match="expected a number"):  # float()'s 10.5, std::stod's 1
        Float().from_string("1_0.5")
    with pytest.raises(InputError) as err:
        load(path)
    messages = [d.message for d in err.value.diagnostics]
    assert [m.split("got ")[-1] for m in messages] == ["'0x10'", "'1_000'", "'+5'"]
    path.write_text(re.sub(r'<Sleep msec="(0x10|1_000|\+5)"/>', "", path.read_text()))
    values = [c.params["value"].value for c in load(path).main_tree.root.children[1:]]
    assert values == ["0x1F", -2500.0]  # untyped: the text, as BT.CPP keeps it; a decimal, a number


# --------------------------------------------------------------------------- the format
PORT_NAME = re.compile(r"[A-Za-z][^ \t\n\r<>&\"'/\\:*?|.]*")  # BT.CPP IsAllowedPortName


def check_btcpp_structure(text: str, registry, tree_ids) -> None:
    """The rules BT.CPP 4's parser applies (xml_parsing.cpp), checked on our output; ``tree_ids``
    are the trees of the file and its includes."""
    root = ET.fromstring(text)
    assert root.tag == "root" and root.get("BTCPP_format") == "4"
    trees = root.findall("BehaviorTree")
    assert root.get("main_tree_to_execute") in {t.get("ID") for t in trees}
    includes = root.findall("include")
    assert [c.tag for c in root] == ["include"] * len(includes) + ["BehaviorTree"] * len(trees) + [
        "TreeNodesModel"
    ]
    assert all(i.get("path", "").endswith(".xml") for i in includes)
    models = {m.get("ID"): m for m in root.find("TreeNodesModel")}
    for tree in trees:
        assert tree.get("ID") not in registry and len(tree) == 1
        for element in tree.iter():
            if element is tree:
                continue
            if element.tag == "SubTree":
                assert element.get("ID") in tree_ids and len(element) == 0
                ports = {}
            else:
                model = registry[element.tag]
                assert "ID" not in element.attrib
                assert element.tag in xml.BUILTIN_NODES or element.tag in models
                lo, hi = model.children
                assert lo <= len(element) and (hi is None or len(element) <= hi)
                ports = model.ports
            for name in element.attrib:
                assert (
                    name in ports
                    or name in ("name", "ID", "_autoremap", xml.TEXT_HINT)
                    or name in CONDITIONS
                    or (element.tag == "SubTree" and PORT_NAME.fullmatch(name))
                )
    for model_id, model in models.items():
        if model.tag == "SubTree":  # a called subtree's ports, for Groot2
            assert model_id in tree_ids
            assert all(
                p.tag in ("input_port", "inout_port") and PORT_NAME.fullmatch(p.get("name"))
                for p in model
            )
            continue
        entry = registry[model_id]
        assert model.tag == entry.kind.value and model_id not in xml.BUILTIN_NODES
        ports = [p for p in model if p.tag != "description"]
        assert [p.get("name") for p in ports] == list(entry.ports)
        assert all(
            p.tag in ("input_port", "output_port", "inout_port")
            and PORT_NAME.fullmatch(p.get("name"))
            for p in ports
        )


@pytest.mark.parametrize("path", YAML_FILES + XML_FILES, ids=lambda p: p.name)
def test_exported_xml_follows_btcpp_4(path):
    mission = load(path, REGISTRY)
    check_btcpp_structure(xml.dump(mission, REGISTRY), REGISTRY, set(mission.trees))


def test_tree_nodes_model_comes_from_the_registry():
    registry = TEST_REGISTRY.extend()

    @registry.register
    class GoTo(ActionNode):
        """Drive to a point."""

        PORTS = (
            input_port("target", List(Float(), length=3), unit="m", description="NED point"),
            input_port("speed", Float(min=0.0), default=0.5, unit="m/s", description="cruise"),
            output_port("arrived_at", Float(), description="when", required=False),
        )

        def on_start(self):
            return Status.SUCCESS

    model = ET.fromstring(xml.dump(load(CASES / "inverter.xml", registry), registry)).find(
        "TreeNodesModel"
    )
    goto = model.find("Action[@ID='GoTo']")
    assert [(p.tag, p.attrib, p.text) for p in goto] == [
        ("input_port", {"name": "target", "type": "std::vector<double>"}, "NED point [m]"),
        ("input_port", {"name": "speed", "type": "double", "default": "0.5"}, "cruise [m/s]"),
        ("output_port", {"name": "arrived_at", "type": "double"}, "when"),
        ("description", {}, "Drive to a point."),
    ]
    assert model.find("Control[@ID='RecoveryNode']/input_port").attrib == {
        "name": "number_of_retries",
        "type": "int",
        "default": "1",
    }
    assert model.find("*[@ID='Sequence']") is None  # BT.CPP's own nodes: Groot2 knows them


def test_tree_nodes_model_gives_each_called_subtree_the_ports_every_call_remaps(tmp_path):
    """Groot2 shows a subtree's ports from its <SubTree> model (issue 17); a port only some
    calls remap is left out, as the model would make it mandatory or defaulted for the rest."""
    path = tmp_path / "calls.yaml"
    path.write_text(
        textwrap.dedent(
            """\
            main: Main
            trees:
              Main:
                Sequence:
                  - SetBlackboard: {output_key: target, value: 1.0}
                  - SubTree: {id: Leg, name: first, speed: 0.5, goal: "{target}"}
                  - SubTree: {id: Leg, speed: 0.3, goal: "{target}", extra: "{result}"}
                  - SubTree: {id: Plain}
              Leg:
                Sequence:
                  - SetBlackboard: {output_key: a, value: "{speed}"}
                  - SetBlackboard: {output_key: b, value: "{goal}"}
                  - SetBlackboard: {output_key: extra, value: 2}
              Plain: AlwaysSuccess
            """
        )
    )
    mission = load(path, REGISTRY)
    exported = xml.dump(mission, REGISTRY)
    model = ET.fromstring(exported).find("TreeNodesModel")
    assert [(p.tag, p.attrib) for p in model.find("SubTree[@ID='Leg']")] == [
        ("inout_port", {"name": "goal"}),
        ("input_port", {"name": "speed"}),
    ]
    assert list(model.find("SubTree[@ID='Plain']")) == []
    # read back, the models change nothing: every call remaps what its model declares
    again = through(path, exported, ".xml")
    assert canonical.dump(again, REGISTRY) == canonical.dump(mission, REGISTRY)


def test_groot2_example_runs():
    with Executive(load(GROOT_EXAMPLE)) as ex:
        assert ex.run(0.1, 50) is Status.SUCCESS
        assert ex.blackboard()["report"] == "docked after 2 attempts"


# --------------------------------------------------------------------------- bad input
def problems(
    tmp_path: Path, body: str, name: str = "m.xml", **files: str
) -> list[tuple[str, int, int, str]]:
    for other, text in files.items():
        (tmp_path / other.replace("__", ".")).write_text(textwrap.dedent(text))
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    with pytest.raises(InputError) as exc:
        load(path, TEST_REGISTRY)
    result = CliRunner().invoke(cli, ["validate", str(path)])
    assert result.exit_code == 2 and str(path) in result.stderr
    return [(Path(d.file).name, d.line, d.column, d.message) for d in exc.value.diagnostics]


def test_malformed_xml(tmp_path):
    [(f, line, col, msg)] = problems(
        tmp_path,
        """\
        <root BTCPP_format="4">
          <BehaviorTree ID="Main">
            <Sequence>
          </BehaviorTree>
        </root>
        """,
    )
    assert (f, line, col) == ("m.xml", 4, 5) and msg == "XML syntax error: mismatched tag"


def test_unknown_node_and_attribute_and_bad_value(tmp_path):
    assert problems(
        tmp_path,
        """\
        <root BTCPP_format="4">
          <BehaviorTree ID="Main">
            <Sequence>
              <AlwaysSucess/>
              <Sleep msec="soon"/>
              <Timeout mesc="10" _skipif="true"><AlwaysSuccess/></Timeout>
            </Sequence>
          </BehaviorTree>
        </root>
        """,
    ) == [
        (
            "m.xml",
            4,
            7,
            "trees.Main/Sequence[0]/AlwaysSucess: unknown node type 'AlwaysSucess'"
            " (did you mean 'AlwaysSuccess'?)",
        ),
        (
            "m.xml",
            5,
            20,
            "trees.Main/Sequence[1]/Sleep: parameter 'msec': expected an integer, got 'soon'",
        ),
        ("m.xml", 6, 7, "trees.Main/Sequence[2]/Timeout: missing required parameter 'msec'"),
        (
            "m.xml",
            6,
            16,
            "trees.Main/Sequence[2]/Timeout: unknown parameter 'mesc' (did you mean 'msec'?)",
        ),
        (
            "m.xml",
            6,
            26,
            "trees.Main/Sequence[2]/Timeout: unknown parameter '_skipif' (did you mean '_skipIf'?)",
        ),
    ]


def test_undefined_and_recursive_subtrees(tmp_path):
    assert problems(
        tmp_path,
        """\
        <root BTCPP_format="4" main_tree_to_execute="A">
          <BehaviorTree ID="A">
            <Sequence>
              <SubTree ID="Base"/>
              <SubTree ID="Bsae"/>
            </Sequence>
          </BehaviorTree>
          <BehaviorTree ID="Base">
            <Fallback>
              <SubTree ID="A"/>
            </Fallback>
          </BehaviorTree>
        </root>
        """,
    ) == [
        (
            "m.xml",
            5,
            20,
            "trees.A/Sequence[1]/SubTree: tree 'Bsae' is not defined (did you mean 'Base'?)",
        ),
        ("m.xml", 10, 7, "trees.Base/Fallback[0]/SubTree: recursive subtree: A -> Base -> A"),
    ]


def test_script_syntax_error_points_into_the_attribute(tmp_path):
    assert problems(
        tmp_path,
        """\
        <root BTCPP_format="4">
          <BehaviorTree ID="Main">
            <Script code="x := 1 +* 2" _post="y := x &amp;&amp;"/>
          </BehaviorTree>
        </root>
        """,
    ) == [
        (
            "m.xml",
            3,
            27,
            "trees.Main/Script: parameter 'code': script error at column 9: expected a value,"
            " a blackboard entry or '(', found '*'",
        ),
        # an entity in the attribute: the text is not verbatim, the value's start is given
        (
            "m.xml",
            3,
            39,
            "trees.Main/Script: _post: script error at column 10: expected a value,"
            " a blackboard entry or '(', found the end of the script",
        ),
    ]


def test_document_shape_errors(tmp_path):
    assert problems(
        tmp_path,
        """\
        <root BTCPP_format="3" main_tree_to_execute="Mian">
          <BehaviorTree ID="Main">
            <Sequence ID="x">
              <SubTree name="no id"/>
            </Sequence>
          </BehaviorTree>
          <Tree/>
        </root>
        """,
    ) == [
        ("m.xml", 1, 21, 'BTCPP_format="3": only BehaviorTree.CPP 4\'s format is supported'),
        ("m.xml", 1, 46, "main: tree 'Mian' is not defined (did you mean 'Main'?)"),
        ("m.xml", 3, 15, "trees.Main/Sequence: attribute ID is not allowed in <Sequence>"),
        ("m.xml", 4, 7, "trees.Main/Sequence[0]/SubTree: <SubTree> needs an ID attribute"),
        (
            "m.xml",
            7,
            3,
            "unexpected <Tree> in <root> (expected <BehaviorTree>, <include> or <TreeNodesModel>)",
        ),
    ]


def test_subtree_models_give_defaults_and_mandatory_ports(tmp_path):
    body = """\
        <root BTCPP_format="4" main_tree_to_execute="Main">
          <BehaviorTree ID="Main">
            <Sequence>
              <SubTree ID="Approach" speed="{fast}"/>
              <SubTree ID="Approach" CALL/>
            </Sequence>
          </BehaviorTree>
          <BehaviorTree ID="Approach">
            <Script code="@used := speed; @at := depth"/>
          </BehaviorTree>
          <TreeNodesModel>
            <SubTree ID="Approach">
              <input_port name="speed" default="0.5"/>
              <input_port name="depth"/>
            </SubTree>
          </TreeNodesModel>
        </root>
        """
    missing = "declares port 'depth' without default, and this call does not remap it"
    found = problems(tmp_path, body.replace("CALL", ""))
    assert {  # (and, as for any missing remapping, the subtree's reads of 'depth' are reported)
        (
            "m.xml",
            4,
            7,
            "trees.Main/Sequence[0]/SubTree: "
            f"the <TreeNodesModel> of subtree 'Approach' (line 12) {missing}",
        ),
        (
            "m.xml",
            5,
            7,
            "trees.Main/Sequence[1]/SubTree: "
            f"the <TreeNodesModel> of subtree 'Approach' (line 12) {missing}",
        ),
        (
            "m.xml",
            4,
            37,
            "trees.Main/Sequence[0]/SubTree: parameter 'speed': "
            "blackboard entry 'fast' is never written (did you mean 'at'?)",  # Main's, from '@at'
        ),
    } <= set(found)
    path = tmp_path / "ok.xml"
    path.write_text(
        textwrap.dedent(body).replace('speed="{fast}"', 'depth="2"').replace("CALL", 'depth="3"')
    )
    with Executive(load(path)) as ex:
        assert ex.tick() is Status.SUCCESS and ex.blackboard() == {"used": 0.5, "at": 3}


def test_unreadable_input_is_bad_input(tmp_path):
    assert problems(tmp_path, "<Root/>\n") == [
        ("m.xml", 1, 1, "the document element must be <root>, got <Root>")
    ]
    assert problems(tmp_path, "") == [("m.xml", 1, 1, "XML syntax error: no element found")]


def test_which_tree_runs(tmp_path):
    no_tree = "<root> has no <BehaviorTree>: a mission file needs at least one tree"
    assert problems(tmp_path, '<root BTCPP_format="4"></root>\n') == [("m.xml", 1, 1, no_tree)]
    models_only = '<?xml version="1.0"?>\n<root BTCPP_format="4">\n  <TreeNodesModel/>\n</root>\n'
    assert problems(tmp_path, models_only) == [("m.xml", 2, 1, no_tree)]
    two = (
        '<BehaviorTree ID="A"><AlwaysSuccess/></BehaviorTree>'
        '<BehaviorTree ID="B"><AlwaysFailure/></BehaviorTree>'
    )
    # to run, a file of two trees needs its main named; to validate or convert, it is a file
    # of trees to include (BT.CPP's registerBehaviorTreeFromFile)
    library = tmp_path / "library.xml"
    library.write_text(f'<root BTCPP_format="4">{two}</root>')
    with pytest.raises(InputError, match="missing 'main_tree_to_execute': which of the 2 trees"):
        load(library)
    assert load(library, library=True).main is None
    assert CliRunner().invoke(cli, ["validate", str(library)]).exit_code == 0
    assert problems(tmp_path, f'<root BTCPP_format="4" main_tree_to_execute="C">{two}</root>') == [
        ("m.xml", 1, 46, "main: tree 'C' is not defined")
    ]
    one = tmp_path / "one.xml"
    one.write_text(
        '<root BTCPP_format="4"><BehaviorTree ID="A"><AlwaysSuccess/></BehaviorTree></root>'
    )
    assert load(one).main == "A"  # as BT.CPP: a file's only tree is its main tree


def test_a_wrong_value_gets_the_message_yaml_gives(tmp_path):
    """Attributes are text, read as the port's type: a number out of range is reported as out
    of range, not as text that is not a number."""
    in_xml = problems(
        tmp_path,
        """\
        <root BTCPP_format="4"><BehaviorTree ID="M"><Sequence>
          <GoToWaypoint x="1" y="2" z="-2" speed="5" yaw_deg="400" frame="ned"/>
          <Sleep msec="-3"/>
          <Sleep msec="1.5"/>
          <MarkerVisibility tag_id="999" decay="soon"/>
          <FollowPath waypoints="1,0,2.5;2,-1,2,90"/>
          <RunOnce then_skip="maybe"><AlwaysSuccess/></RunOnce>
        </Sequence></BehaviorTree></root>
        """,
    )
    in_yaml = problems(
        tmp_path,
        """\
        trees:
          M:
            Sequence:
              - GoToWaypoint: {x: 1, y: 2, z: -2, speed: 5, yaw_deg: 400, frame: ned}
              - Sleep: {msec: -3}
              - Sleep: {msec: 1.5}
              - MarkerVisibility: {tag_id: 999, decay: soon}
              - FollowPath: {waypoints: [[1, 0, 2.5], [2, -1, 2, 90]]}
              - RunOnce: {then_skip: maybe, child: AlwaysSuccess}
        """,
        "m.yaml",
    )
    assert [msg for *_, msg in in_xml] == [msg for *_, msg in in_yaml]
    assert [msg for *_, msg in in_xml][:2] == [
        "trees.M/Sequence[0]/GoToWaypoint: parameter 'z': value -2.0 out of range [0.0, inf)",
        "trees.M/Sequence[0]/GoToWaypoint: parameter 'speed': value 5.0 out of range [0.01, 2.0]",
    ]


def test_nesting_deeper_than_64_levels_is_reported_where_it_passes_them(tmp_path):
    def nested(levels: int) -> str:
        inverters = "<Inverter>" * levels + "<AlwaysSuccess/>" + "</Inverter>" * levels
        return f'<root BTCPP_format="4"><BehaviorTree ID="M">{inverters}</BehaviorTree></root>'

    [(_, line, column, message)] = problems(tmp_path, nested(65))
    assert (line, column) == (1, 45 + 65 * len("<Inverter>"))  # the node at depth 65
    assert message == "trees.M" + "/Inverter" * 65 + ": nodes nested deeper than 64 levels"
    assert problems(tmp_path, nested(5000)) == [("m.xml", line, column, message)]


def test_an_at_output_in_a_subtree_is_the_main_trees_entry(tmp_path):
    path = tmp_path / "at.xml"
    path.write_text(
        textwrap.dedent("""\
        <root BTCPP_format="4" main_tree_to_execute="Main">
          <BehaviorTree ID="Main">
            <Sequence><SubTree ID="W"/><ScriptCondition code="result == 3"/></Sequence>
          </BehaviorTree>
          <BehaviorTree ID="W"><SetBlackboard value="3" output_key="{@result}"/></BehaviorTree>
        </root>
        """)
    )
    with Executive(load(path)) as ex:
        assert ex.tick() is Status.SUCCESS and ex.blackboard() == {"result": 3}


# --------------------------------------------------------------------------- commands
def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def test_import_and_export_commands(tmp_path):
    imported = invoke("import-xml", GROOT_EXAMPLE)
    assert imported.exit_code == 0
    # the file's head comment, as YAML comments above its keys
    assert imported.output.startswith("# Built-in nodes only, as Groot2 saves a tree")
    assert "\nmain: DockCheck\ntrees:\n" in imported.output
    yaml_file = tmp_path / "dock.yaml"
    assert invoke("import-xml", GROOT_EXAMPLE, "-o", yaml_file).exit_code == 0
    assert yaml_file.read_text() == imported.output
    exported = invoke("export-xml", yaml_file)
    assert exported.exit_code == 0
    assert "<!-- Built-in nodes only, as Groot2 saves a tree" in exported.output
    # the same canonical form and comments as the file it came from
    assert invoke("fmt", GROOT_EXAMPLE).output == invoke("fmt", yaml_file).output
    xml_file = tmp_path / "dock.xml"
    assert invoke("export-xml", yaml_file, "-o", xml_file).exit_code == 0
    assert xml_file.read_text() == exported.output
    for command in ("validate", "tree", "fmt"):
        assert invoke(command, xml_file).exit_code == 0
    ticked = invoke("tick", xml_file)
    assert ticked.exit_code == 0 and '  report: "docked after 2 attempts"' in ticked.output


def _packaged(suffix: str) -> list[Path]:
    return sorted((ROOT / "missions").rglob(f"*{suffix}"))


@pytest.mark.parametrize("mission", _packaged(".yaml"), ids=lambda p: p.name)
def test_yaml_to_xml_to_yaml_gives_the_same_fmt_with_its_comments(tmp_path, mission):
    """Issue 7's round trip as a user runs it, with ``icedock fmt`` (which keeps comments: an
    audit found export-xml dropped them, so no commented mission came back the same)."""
    for m in _packaged(".yaml"):  # side by side, for the includes
        (tmp_path / m.name).write_text(m.read_text())
    for m in _packaged(".yaml"):
        assert (
            invoke("export-xml", tmp_path / m.name, "-o", tmp_path / f"{m.stem}.xml").exit_code == 0
        )
    back = tmp_path / f"{mission.stem}.back.yaml"
    assert invoke("import-xml", tmp_path / f"{mission.stem}.xml", "-o", back).exit_code == 0
    before = invoke("fmt", tmp_path / mission.name).output
    assert "#" in before and invoke("fmt", back).output == before


@pytest.mark.parametrize("mission", _packaged(".xml"), ids=lambda p: p.name)
def test_xml_to_yaml_to_xml_gives_the_same_fmt_with_its_comments(tmp_path, mission):
    source = tmp_path / mission.name
    source.write_text(mission.read_text())
    assert invoke("import-xml", source, "-o", tmp_path / "m.yaml").exit_code == 0
    assert invoke("export-xml", tmp_path / "m.yaml", "-o", tmp_path / "back.xml").exit_code == 0
    before = invoke("fmt", source).output
    assert "#" in before and invoke("fmt", tmp_path / "back.xml").output == before


def test_a_file_of_trees_to_include_converts_both_ways_and_its_includer_runs(tmp_path):
    """An audit: a library of trees without a main (BT.CPP's registerBehaviorTreeFromFile) was
    refused by validate, fmt and export-xml, so an exported mission's <include> had no file."""
    (tmp_path / "lib").mkdir()
    lib = tmp_path / "lib" / "common.yaml"
    lib.write_text("trees:\n  Bump:\n    Script: {code: counter += 1}\n  Other: AlwaysSuccess\n")
    top = tmp_path / "top.yaml"
    top.write_text(
        "include: [lib/common.yaml]\nmain: Main\ntrees:\n  Main:\n    Sequence:\n"
        '      - Script: {code: "counter := 0"}\n      - SubTree: {id: Bump, _autoremap: true}\n'
    )
    for command in (["validate", lib], ["fmt", "--check", lib]):
        assert invoke(*command).exit_code == 0, command
    assert invoke("export-xml", lib, "-o", tmp_path / "lib" / "common.xml").exit_code == 0
    assert invoke("export-xml", top, "-o", tmp_path / "top.xml").exit_code == 0
    ticked = invoke("tick", tmp_path / "top.xml")
    assert ticked.exit_code == 0 and "counter: 1" in ticked.output
    back = invoke("import-xml", tmp_path / "lib" / "common.xml")
    assert back.exit_code == 0 and back.output == lib.read_text()  # in canonical form
    # what runs needs a main: tick and run say which trees there are
    for command in (["tick", lib], ["run", "--dry-run", lib]):
        result = invoke(*command)
        assert (
            result.exit_code == 2 and "missing 'main': which of the 2 trees runs?" in result.stderr
        )


def test_import_xml_refuses_a_yaml_mission(tmp_path):
    output = tmp_path / "out.yaml"
    result = invoke("import-xml", "basin_docking", "-o", output)
    assert result.exit_code == 2 and not output.exists()
    assert "import-xml reads a BehaviorTree.CPP XML file" in result.stderr
    assert "icedock fmt basin_docking.yaml prints it" in result.stderr


def test_every_command_refuses_a_document_without_trees(tmp_path):
    path = tmp_path / "notree.xml"
    path.write_text('<root BTCPP_format="4"><TreeNodesModel/></root>')
    output = tmp_path / "notree.yaml"
    for command in (
        ["validate"],
        ["tick"],
        ["tree"],
        ["run", "--dry-run"],
        ["import-xml", "-o", output],
        ["export-xml", "-o", output],
    ):
        result = invoke(*command, path)
        assert (result.exit_code, result.stderr) == (
            2,
            f"error: {path}:1:1: <root> has no <BehaviorTree>: a mission file needs at least"
            " one tree\n",
        ), command
    assert not output.exists()


def test_a_mission_written_to_another_folder_still_includes_its_files(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "sub.xml").write_text(
        '<root BTCPP_format="4"><BehaviorTree ID="Sub"><AlwaysSuccess/></BehaviorTree></root>'
    )
    (tmp_path / "lib" / "more.yaml").write_text("trees:\n  More: AlwaysSuccess\n")
    (tmp_path / "pool.yaml").write_text("")  # the scenario it is written for, beside it
    top = tmp_path / "top.xml"
    top.write_text(
        '<root BTCPP_format="4" main_tree_to_execute="Top" icedock_scenario="pool.yaml">'
        '<include path="lib/sub.xml"/><include path="lib/more.yaml"/>'
        '<BehaviorTree ID="Top"><Sequence><SubTree ID="Sub"/><SubTree ID="More"/></Sequence>'
        "</BehaviorTree></root>"
    )
    imported = tmp_path / "other" / "top.yaml"
    assert invoke("import-xml", top, "-o", imported).exit_code == 0
    mission = load(imported)
    assert [i.path for i in mission.includes] == ["../lib/sub.xml", "../lib/more.yaml"]
    assert mission.scenario == "../pool.yaml"
    exported = tmp_path / "exp" / "top.xml"
    assert invoke("export-xml", imported, "-o", exported).exit_code == 0
    assert (
        invoke(
            "export-xml", tmp_path / "lib" / "more.yaml", "-o", tmp_path / "lib" / "more.xml"
        ).exit_code
        == 0
    )
    assert [i.path for i in load(exported).includes] == ["../lib/sub.xml", "../lib/more.xml"]
    # printed, the paths stay as written: relative to the mission's own folder
    assert "  - lib/sub.xml\n" in invoke("import-xml", top).output


def test_a_mission_says_where_it_names_its_scenario(tmp_path):
    """For `icedock run` to point at the mission's line when the scenario it names is wrong."""
    yaml_file = tmp_path / "m.yaml"
    yaml_file.write_text("main: M\nscenario: nosuch\ntrees:\n  M: AlwaysSuccess\n")
    assert load(yaml_file).scenario_pos == Pos(str(yaml_file), 2, 11)
    xml_file = tmp_path / "m.xml"
    xml_file.write_text(
        '<root BTCPP_format="4"\n      icedock_scenario="basin:nosuch">'
        '<BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>'
    )
    assert load(xml_file).scenario_pos == Pos(str(xml_file), 2, 25)


def test_export_refuses_what_xml_cannot_say(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("trees:\n  Main: {SetBlackboard: {value: [1, 2], output_key: x}}\n")
    result = invoke("export-xml", path)
    assert result.exit_code == 2
    assert result.stderr == (
        f"error: {path}:2:33: SetBlackboard: parameter 'value': [1, 2] has no BT.CPP XML"
        " spelling: an untyped port takes text, not a list\n"
    )


def test_a_tree_named_as_a_node_type_is_refused_in_yaml_and_xml(tmp_path):
    """BT.CPP refuses ``<SubTree ID="Timeout">`` ("must not use the name of a registered
    Node"): an audit had such a mission validate, tick, and export XML BT.CPP would not load."""
    path = tmp_path / "m.yaml"
    path.write_text("main: Main\ntrees:\n  Main: AlwaysSuccess\n  GoToWaypoint: AlwaysSuccess\n")
    result = invoke("validate", path)
    assert result.exit_code == 2
    assert f"{path}:4:3: tree ID 'GoToWaypoint' is the name of a node type" in result.stderr
    path = tmp_path / "m.xml"
    path.write_text(
        '<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M"><AlwaysSuccess/>'
        '</BehaviorTree><BehaviorTree ID="Sleep"><AlwaysSuccess/></BehaviorTree></root>\n'
    )
    result = invoke("validate", path)
    assert result.exit_code == 2 and "tree ID 'Sleep' is the name of a node type" in result.stderr


def test_export_refuses_a_control_character_xml_cannot_spell(tmp_path):
    """An audit: the file was written, and no XML parser could read it back."""
    path = tmp_path / "m.yaml"
    path.write_text('trees:\n  Main: {SetBlackboard: {value: "a\\x01b", output_key: x}}\n')
    result = invoke("export-xml", path, "-o", tmp_path / "m.xml")
    assert result.exit_code == 2 and not (tmp_path / "m.xml").exists()
    assert result.stderr == (
        f"error: {path}:2:33: SetBlackboard: parameter 'value': control character U+0001 has"
        " no XML spelling\n"
    )


def test_strings_yaml_writes_plain_only_in_block_style_are_quoted(tmp_path):
    """An audit: ``fmt`` wrote ``{name: ?a}``, which no YAML parser reads (``fmt -i`` broke a
    valid file; import-xml wrote an unreadable one)."""
    path = tmp_path / "m.xml"
    path.write_text(
        '<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence><AlwaysSuccess name="?a"/>'
        '<SetBlackboard value=": y" output_key="k"/><SetBlackboard value="? x" output_key="j"/>'
        "</Sequence></BehaviorTree></root>\n"
    )
    yaml_file = tmp_path / "m.yaml"
    assert invoke("import-xml", path, "-o", yaml_file).exit_code == 0
    assert "{name: '?a'}" in yaml_file.read_text()
    result = invoke("tick", yaml_file, "--json")
    assert result.exit_code == 0, result.stderr
    assert json.loads(result.stdout)["blackboard"] == {"k": ": y", "j": "? x"}


def test_tick_reports_script_faults(tmp_path):
    path = tmp_path / "m.xml"
    tree = '<root BTCPP_format="4"><BehaviorTree ID="M"><Script code="{}"/></BehaviorTree></root>\n'
    path.write_text(tree.format("n := true; n = &apos;x&apos;"))
    result = invoke("tick", path)
    assert result.exit_code == 3 and "status: FAILURE" in result.output  # a fault, as run's
    assert result.stderr == (
        f"fault: {path}:1:45: trees.M/Script: parameter 'code': cannot use the text 'x' as a"
        " number\n"
    )
    # '=' to an entry nothing creates fails every run, so validation refuses it (issue 17)
    path.write_text(tree.format("n = 1"))
    result = invoke("tick", path)
    assert result.exit_code == 2
    assert "'n = ...' sets an entry nothing creates (create it with 'n := ...'" in result.stderr


# --------------------------------------------------------------------------- fuzzing
SEEDS = [p.read_text() for p in XML_FILES]
TOKENS = [
    "<",
    ">",
    '"',
    "/",
    "&",
    "=",
    "{x}",
    "{",
    "Sequence",
    "SubTree",
    ' _skipIf="x"',
    ' _while="(("',
    ' msec="-1"',
    ' ID="Main"',
    ":=",
    ";",
    "'",
    "&amp;",
    "<AlwaysSuccess/>",
    "</Sequence>",
    "<!--",
    "\n",
]


@settings(
    max_examples=1000, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(
    seed=st.sampled_from(SEEDS),
    ops=st.lists(
        st.tuples(st.booleans(), st.integers(0, 10**6), st.sampled_from(TOKENS)),
        min_size=1,
        max_size=3,
    ),
)
def test_mutated_xml_is_loaded_or_rejected_with_a_position(tmp_path_factory, seed, ops):
    """Every mutant loads (and then converts both ways and runs) or is bad input located in the
    file."""
    text = seed
    for insert, at, token in ops:
        i = at % (len(text) + 1)
        text = text[:i] + token + text[i:] if insert else text[:i] + text[i + 1 :]
    path = tmp_path_factory.getbasetemp() / "fuzz.xml"
    path.write_text(text)
    try:
        mission = load(path, REGISTRY)
    except InputError as exc:
        assert exc.diagnostics and all(
            d.file == str(path) and d.line >= 1 and d.column >= 1 for d in exc.diagnostics
        )
        return
    assert canonical.dump(
        through(path, canonical.dump(mission, REGISTRY), ".yaml"), REGISTRY
    ) == canonical.dump(mission, REGISTRY)
    try:
        ex = Executive(mission, registry=REGISTRY)
    except InputError as exc:  # vehicle nodes without the vehicle's services: refused, located
        assert exc.diagnostics and all(d.file == str(path) and d.line >= 1 for d in exc.diagnostics)
        return
    with ex:
        try:
            ex.run(0.1, 20)
        except InputError as exc:  # a port read before the write: still located
            assert all(d.line >= 1 for d in exc.diagnostics)


def test_an_xml_file_of_more_than_the_node_limit_is_refused_where_it_passes(tmp_path):
    """An audit: XML had no node limit, and a file on one line took 109 s to read at 200 000
    nodes (each position decoded the text before it).  Positions count characters, not bytes:
    the tag after "é" (two bytes) is at its column."""
    path = tmp_path / "many.xml"
    head = '<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M"><Sequence>'
    leaf = "<AlwaysSuccess/>"
    path.write_text(
        head + '<Sleep name="é" msec="1"/>' + leaf * 20_000 + "</Sequence></BehaviorTree></root>"
    )
    with pytest.raises(InputError) as err:
        load(path)
    [problem] = err.value.diagnostics
    # the Sequence and 19 999 leaves read: the 20 001st node, a leaf, is refused
    column = len(head) + len('<Sleep name="é" msec="1"/>') + 19_998 * len(leaf) + 1
    assert (problem.line, problem.column) == (1, column)
    assert problem.message.endswith(": the file holds more than 20000 nodes")
