"""Canonical form, JSON Schema and rendering of missions."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from bt_scripted import TEST_REGISTRY
from icedock.behaviors.registry import REGISTRY
from icedock.missions import load
from icedock.missions.canonical import dump
from icedock.missions.model import NodeSpec
from icedock.missions.render import dot_tree, text_tree
from icedock.missions.schema import mission_schema

ROOT = Path(__file__).parent.parent
FILES = sorted((ROOT / "missions").rglob("*.yaml")) + sorted(
    (ROOT / "tests" / "conformance").glob("[!e]*.yaml")
)


def shape(spec: NodeSpec):
    """A node without source positions, to compare meanings."""
    return spec.type, spec.name, spec.values(), [shape(c) for c in spec.children]


def meaning(mission):
    return (
        mission.main,
        [i.path for i in mission.includes],
        {t.id: shape(t.root) for t in mission.own_trees()},
    )


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_canonical_form_round_trips(path, tmp_path):
    original = load(path, TEST_REGISTRY)
    text = dump(original, TEST_REGISTRY)
    again = tmp_path / path.name
    again.write_text(text)
    for include in original.includes:  # included files beside it, as in the original's folder
        (tmp_path / include.path).write_text((path.parent / include.path).read_text())
    reread = load(again, TEST_REGISTRY)
    assert meaning(reread) == meaning(original)
    assert dump(reread, TEST_REGISTRY) == text  # a fixed point


def test_canonical_spelling(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("""\
trees:   # comment dropped
  Main:
    Sequence:
      children:
        - AlwaysSuccess: {}
        - Inverter: [{Sleep: {msec: 5, name: nap}}]
        - Timeout: {child: {SetBlackboard: {output_key: x, value: {y}}}, msec: 10}
""")
    assert (
        dump(load(path, provided=["y"]))
        == """\
main: Main
trees:
  Main:
    Sequence:
      - AlwaysSuccess
      - Inverter:
          child:
            Sleep: {name: nap, msec: 5}
      - Timeout:
          msec: 10
          child:
            SetBlackboard: {value: '{y}', output_key: '{x}'}
"""
    )


def test_schema_is_driven_by_the_registry():
    schema = mission_schema()
    json.dumps(schema)  # serialisable
    defs = schema["$defs"]
    assert {k.removeprefix("node-") for k in defs if k != "node"} == set(REGISTRY.ids())
    retry = defs["node-RetryUntilSuccessful"]["properties"]["RetryUntilSuccessful"]["anyOf"][0]
    assert retry["required"] == ["num_attempts", "child"] and retry["additionalProperties"] is False
    assert retry["properties"]["num_attempts"]["anyOf"][0] == {"type": "integer", "minimum": -1}
    sequence = defs["node-Sequence"]["properties"]["Sequence"]["anyOf"]
    assert {"type": "array", "items": {"$ref": "#/$defs/node"}} in sequence
    assert (
        "AlwaysSuccess" in defs["node"]["anyOf"][0]["enum"]
        and "Sleep" not in defs["node"]["anyOf"][0]["enum"]
    )
    subtree = defs["node-SubTree"]["properties"]["SubTree"]["anyOf"][0]
    assert subtree["additionalProperties"] != False  # noqa: E712  (remappings are free-form)


def test_text_and_dot_expand_subtrees():
    mission = load(ROOT / "missions" / "examples" / "retry_demo.yaml")
    text = text_tree(mission)
    assert text.splitlines()[:3] == [
        "RetryDemo",
        "└── Sequence",
        "    ├── SetBlackboard  value=approach output_key={stage}",
    ]
    assert "Switch2  variable={stage} case_1=approach case_2=final" in text
    dot = dot_tree(mission)
    assert (
        dot.startswith('digraph "RetryDemo" {')
        and "shape=box3d" in dot
        and dot.count("->") == text.count("── ") - 1
    )
