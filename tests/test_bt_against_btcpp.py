"""icedock against BehaviorTree.CPP itself, through behaviortreepy (BT.CPP 4 built into a wheel).

tests/conformance/xml/expected.yaml was written from BT.CPP's sources and documentation.  Here
the same XML runs in BT.CPP and in icedock's executive and the two results are compared with each
other, so a regression on either side shows; BT.CPP also runs each tree as ``icedock export-xml``
writes it, and parses and instantiates the export of every mission and conformance tree.

The binding (0.1.4) limits what BT.CPP can check:

* ``register_simple_action/condition/decorator`` take a name and a callback, no ports: icedock's
  own nodes are registered as placeholders without ports, so BT.CPP would refuse their attributes
  ("not in the providedPorts()"); they are removed before BT.CPP instantiates the tree.  Their
  IDs, kinds and child counts, and every built-in node's ports, are BT.CPP's to check;
* there is no registration of control nodes: icedock's controls (RecoveryNode, PipelineSequence,
  RoundRobin) become ``Sequence`` for BT.CPP;
* ``registerScriptingEnums`` is not bound: ``script_enums`` cannot run;
* the blackboard gives text and conversions, not the type: see :func:`btcpp_value`.
"""

from __future__ import annotations

import ctypes
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

btpy = pytest.importorskip("behaviortreepy")

from bt_scripted import TEST_REGISTRY  # noqa: E402
from icedock.behaviors.node import NodeKind  # noqa: E402
from icedock.behaviors.registry import Registry  # noqa: E402
from icedock.missions import load, xml  # noqa: E402
from icedock.missions.executive import Executive  # noqa: E402
from icedock.missions.loader import parse  # noqa: E402
from icedock.missions.model import Mission  # noqa: E402
from ruamel.yaml import YAML  # noqa: E402

ROOT = Path(__file__).parent.parent
CASES = ROOT / "tests" / "conformance" / "xml"
EXPECTED = YAML(typ="safe").load((CASES / "expected.yaml").read_text())
YAML_CASES = ROOT / "tests" / "conformance"
YAML_EXPECTED = YAML(typ="safe").load((YAML_CASES / "expected.yaml").read_text())
REGISTRY = TEST_REGISTRY.extend()  # exports see every case's enums, as in test_missions_xml
for _expect in EXPECTED.values():
    REGISTRY.register_enums(_expect.get("enums", {}))
MISSIONS = (
    sorted((ROOT / "missions").rglob("*.yaml"))
    + sorted((ROOT / "missions").rglob("*.xml"))
    + sorted(YAML_CASES.glob("[!e]*.yaml"))
)
TIMED = frozenset({"Sleep", "Delay", "Timeout"})  # BT.CPP's read the wall clock
STEP_S, MAX_TICKS = 0.1, 50  # as expected.yaml's header


def _btcpp_version() -> str:
    """The BT.CPP version compiled into the binding, which does not expose it:
    BT::LibraryVersionNumber() (4.8.2 is 40802) is an exported C function of the extension
    module."""
    number = ctypes.CDLL(btpy._behaviortreepy.__file__)._ZN2BT20LibraryVersionNumberEv
    number.restype = ctypes.c_int
    n = number()
    return f"{n // 10000}.{n // 100 % 100}.{n % 100}"


BTCPP_VERSION = _btcpp_version()


# --------------------------------------------------------------------------- running both
@dataclass
class Outcome:
    status: str  # SUCCESS, FAILURE...; for a run that threw (BT.CPP) or faulted (icedock): FAILURE
    blackboard: dict[str, Any]
    errors: list[str] = field(default_factory=list)  # BT.CPP's exception, icedock's faults


def node_types(mission: Mission) -> set[str]:
    types, stack = set(), [t.root for t in mission.trees.values()]
    while stack:
        node = stack.pop()
        types.add(node.type)
        stack += node.children
    return types


def btcpp_value(board, key: str) -> Any:
    """An entry of a BT.CPP blackboard as the Python value of its C++ type (None: no value yet).

    The binding reads entries as text or by conversion, never their type; BT.CPP's conversions
    tell it: ``get_bool`` of a std::string fails naming the type ("no known safe conversion between
    [std::string] ..."), and ``std::to_string`` writes a double with a decimal point (``3.000000``,
    six decimals only: the value itself comes from ``get_double``), an integer without.  A bool
    reads as the integer 0/1."""
    try:
        text = board.get_string(key)
    except RuntimeError as exc:
        if "hasn't been initialized" in str(exc):
            return None
        raise
    try:
        board.get_bool(key)
    except RuntimeError as exc:
        if "std::string" in str(exc) or "basic_string" in str(exc):
            return text
    return board.get_double(key) if set(text) & set(".ein") else int(text)


def run_btcpp(path: Path, timed: bool) -> Outcome:
    """BT.CPP's tickOnce every STEP_S seconds (real ones, for BT.CPP's timers; only where a node
    reads the clock) until the root is no longer RUNNING, at most MAX_TICKS times."""
    tree = btpy.BehaviorTreeFactory().create_tree_from_file(str(path))
    status, errors = "RUNNING", []
    for _ in range(MAX_TICKS):
        try:
            status = tree.tick_once().name
        except RuntimeError as exc:
            status, errors = "FAILURE", [str(exc)]
        if status != "RUNNING":
            break
        if timed:
            time.sleep(STEP_S)
    board = tree.root_blackboard()
    values = {key: btcpp_value(board, key) for key in board.get_keys()}
    return Outcome(status, {k: v for k, v in values.items() if v is not None}, errors)


def run_icedock(path: Path, registry: Registry) -> Outcome:
    with Executive(load(path, registry), registry=registry) as ex:
        status = ex.run(STEP_S, MAX_TICKS).value
        return Outcome(status, ex.blackboard(), [d.message for d in ex.faults])


def same_value(ours: Any, theirs: Any) -> bool:
    """Equal with the same type: a script's ``true`` is the integer 1 and a comparison the real
    1.0 in both."""
    return type(ours) is type(theirs) and ours == theirs


def btcpp_should_give(expect: dict, ours: Outcome) -> Outcome:
    """What BT.CPP must return: icedock's result, or for the wrapped version the result of a
    BT.CPP defect the case documents (``btcpp``), so that a fixed BT.CPP shows up as well."""
    known = expect.get("btcpp")
    if known is not None and known["version"] == BTCPP_VERSION:
        return Outcome(known["status"], known["blackboard"])
    return ours


def assert_agree(ours: Outcome, theirs: Outcome) -> None:
    """Same status and root blackboard; a script error at run time fails the node in icedock and
    throws out of tickOnce in BT.CPP (deliberate), so either both runs end in one or neither."""
    assert (ours.status, bool(ours.errors)) == (theirs.status, bool(theirs.errors)), (ours, theirs)
    assert ours.blackboard.keys() == theirs.blackboard.keys(), (ours, theirs)
    assert all(same_value(v, theirs.blackboard[k]) for k, v in ours.blackboard.items()), (
        ours,
        theirs,
    )


# --------------------------------------------------------------------------- exporting
def placeholder_form(text: str, registry: Registry) -> str:
    """The exported XML as BT.CPP can instantiate it with port-less placeholders (see the module
    docstring): icedock's nodes lose their port attributes, its controls become Sequence."""
    root = ET.fromstring(text)
    for tree in root.iter("BehaviorTree"):
        for element in tree.iter():
            model = registry.get(element.tag)
            if model is None or element.tag in xml.BUILTIN_NODES:
                continue
            for port in set(model.ports) & set(element.attrib):
                del element.attrib[port]
            if model.kind is NodeKind.CONTROL:
                element.tag = "Sequence"
    return ET.tostring(root, encoding="unicode")


def export(path: Path, dest: Path, placeholders: bool = False) -> tuple[Path, Mission]:
    """``path`` exported into ``dest``, its includes (recursively) where the export refers to them.
    Parsed, not validated: an included file need not be a valid mission on its own."""
    mission, problems = parse(path, None, REGISTRY)
    assert problems == []
    text = xml.dump(mission, REGISTRY)
    out = dest / path.with_suffix(".xml").name
    out.write_text(placeholder_form(text, REGISTRY) if placeholders else text)
    for include in mission.includes:
        beside = (dest / include.path).parent
        beside.mkdir(parents=True, exist_ok=True)
        export(path.parent / include.path, beside, placeholders)
    return out, mission


def placeholder_factory(registry: Registry):
    """A factory knowing icedock's leaves and decorators by ID (without ports: the binding has
    none)."""
    factory = btpy.BehaviorTreeFactory()
    register = {
        NodeKind.ACTION: factory.register_simple_action,
        NodeKind.CONDITION: factory.register_simple_condition,
        NodeKind.DECORATOR: factory.register_simple_decorator,
    }
    for model in registry.models():
        if model.id not in xml.BUILTIN_NODES and model.kind in register:
            register[model.kind](model.id, lambda *_: btpy.NodeStatus.SUCCESS)
    return factory


# --------------------------------------------------------------------------- the conformance trees
def test_wrapped_btcpp_is_4():
    assert BTCPP_VERSION.startswith("4.")


@pytest.mark.parametrize("case", sorted(EXPECTED))
def test_btcpp_runs_the_tree_and_its_export_as_icedock_does(case, tmp_path):
    expect = EXPECTED[case]
    if "enums" in expect:
        pytest.skip("behaviortreepy does not bind registerScriptingEnums")
    path = CASES / f"{case}.xml"
    registry = TEST_REGISTRY.extend()
    ours = run_icedock(path, registry)
    exported, mission = export(path, tmp_path)
    timed = bool(node_types(mission) & TIMED)
    theirs = run_btcpp(path, timed)
    assert_agree(btcpp_should_give(expect, ours), theirs)
    if "thrown" in expect:
        assert len(theirs.errors) == 1 and expect["thrown"] in theirs.errors[0]
    assert_agree(theirs, run_btcpp(exported, timed))


BUILTIN_ONLY = [p for p in MISSIONS if node_types(load(p, REGISTRY)) <= xml.BUILTIN_NODES]


@pytest.mark.parametrize("path", BUILTIN_ONLY, ids=lambda p: p.name)
def test_btcpp_runs_exported_missions_of_built_in_nodes_as_icedock_does(path, tmp_path):
    expect = YAML_EXPECTED.get(path.stem, {}) if path.parent == YAML_CASES else {}
    exported, mission = export(path, tmp_path)
    theirs = run_btcpp(exported, bool(node_types(mission) & TIMED))
    assert_agree(btcpp_should_give(expect, run_icedock(path, REGISTRY)), theirs)


# --------------------------------------------------------------------------- BT.CPP's parser
@pytest.mark.parametrize("path", MISSIONS + sorted(CASES.glob("*.xml")), ids=lambda p: p.name)
def test_btcpp_instantiates_the_export(path, tmp_path):
    """BT.CPP's loadDocImpl, VerifyXML and createNodeFromXML accept the export (with icedock's
    nodes as placeholders): format, includes, node IDs and child counts, built-in ports and their
    literal values, SubTree remappings, and every script, which BT.CPP compiles when building."""
    exported, _ = export(path, tmp_path, placeholders=True)
    assert (
        placeholder_factory(REGISTRY).create_tree_from_file(str(exported)).root_node() is not None
    )


def test_placeholders_without_ports_refuse_icedock_attributes(tmp_path):
    """Why the placeholder form exists: BT.CPP checks attributes against the registered ports."""
    exported, _ = export(ROOT / "missions" / "basin_waypoints.yaml", tmp_path)
    with pytest.raises(RuntimeError, match="not in the providedPorts"):
        placeholder_factory(REGISTRY).create_tree_from_file(str(exported))
