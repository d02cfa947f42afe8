"""Conformance of the built-in nodes with BehaviorTree.CPP 4 / Nav2, case by case.

Each tests/conformance/<case>.yaml tree is run tick by tick with scripted leaves; its expected
statuses, trace of leaf ticks/halts and final blackboard are in tests/conformance/expected.yaml.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from bt_scripted import TEST_REGISTRY
from icedock.behaviors.clock import ManualClock
from icedock.missions import load
from icedock.missions.executive import Executive
from ruamel.yaml import YAML

HERE = Path(__file__).parent / "conformance"
EXPECTED = YAML(typ="safe").load((HERE / "expected.yaml").read_text())


def test_every_case_has_a_tree_and_an_expectation():
    assert sorted(p.stem for p in HERE.glob("*.yaml") if p.name != "expected.yaml") == sorted(
        EXPECTED
    )


@pytest.mark.parametrize("case", sorted(EXPECTED))
def test_conformance(case):
    expect = EXPECTED[case]
    trace: list[str] = []
    mission = load(HERE / f"{case}.yaml", TEST_REGISTRY)
    with Executive(mission, registry=TEST_REGISTRY, clock=ManualClock(), trace=trace) as ex:
        statuses, per_tick = [], []
        for _ in expect["ticks"]:
            start = len(trace)
            statuses.append(ex.tick().value)
            per_tick.append(trace[start:])
            ex.clock.advance(expect.get("step_ms", 100) / 1000.0)
        assert statuses == expect["ticks"]
        assert per_tick == expect["trace"]
        if "blackboard" in expect:
            assert ex.blackboard() == expect["blackboard"]
