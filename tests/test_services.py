"""The services leaves use are declared per node and checked when the executive is built."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from icedock.behaviors.node import ActionNode
from icedock.behaviors.registry import REGISTRY
from icedock.config import InputError
from icedock.contracts import DockPose
from icedock.missions import load
from icedock.missions.executive import Executive

REPO = Path(__file__).parent.parent


def mission(tmp_path, tree):
    path = tmp_path / "m.yaml"
    path.write_text(f"main: M\ntrees:\n  M:\n    {tree}\n")
    return load(path)


def test_a_missing_service_is_named_with_the_node_before_anything_runs(tmp_path):
    with pytest.raises(InputError) as err:
        Executive(
            mission(tmp_path, "Sequence: [AlwaysSuccess, {GoToWaypoint: {x: 1, y: 2, z: 3}}]")
        )
    [d] = err.value.diagnostics
    assert (
        d.line == 4
        and "GoToWaypoint needs the services 'localization', 'guidance', 'dock'" in d.message
    )


def test_a_wrong_service_says_what_it_lacks(tmp_path):
    class Sink:  # an old guidance: no push, no reached
        def go_to(self, wp): ...
        def hold(self): ...

    class Loc:
        def estimate(self): ...

    with pytest.raises(
        InputError,
        match=r"needs a Guidance as service 'guidance', but its Sink lacks push, reached",
    ):
        Executive(
            mission(tmp_path, "HoldPosition: {duration_s: 1}"),
            guidance=Sink(),
            localization=Loc(),
            dock=DockPose(np.zeros(3), 0.0),
        )


def test_a_missing_and_a_wrong_service_are_said_together(tmp_path):
    """An audit: with one missing, the wrong one alongside was said only once that was given."""
    with pytest.raises(InputError) as err:
        Executive(mission(tmp_path, "GoToWaypoint: {x: 1, y: 2, z: 3}"), guidance=object())
    message = err.value.diagnostics[0].message
    assert "needs the services 'localization', 'dock'" in message
    assert "needs a Guidance as service 'guidance', but its object lacks" in message


def test_a_clock_without_now_or_a_misspelt_service_is_said_when_built(tmp_path):
    """Audits: the executive built with clock=5 failed at the first tick with an
    AttributeError, and a misspelt service was taken silently."""
    m = mission(tmp_path, "Timeout: {msec: 1000, child: {Sleep: {msec: 300}}}")
    with pytest.raises(TypeError, match="the clock must have now"):
        Executive(m, clock=5)
    with pytest.raises(TypeError, match=r"no service 'gudiance' \(did you mean 'guidance'\?\)"):
        Executive(m, gudiance=object())
    with Executive(m, trace=[]) as ex:  # a run's own context entry, for its own nodes
        assert ex.context.trace == []


def test_a_node_using_an_unknown_service_is_refused_when_registered():
    registry = REGISTRY.extend()

    class Sonar(ActionNode):
        SERVICES = ("sonar",)

    with pytest.raises(ValueError, match="node type 'Sonar' uses the unknown service 'sonar'"):
        registry.register(Sonar)


def test_tick_refuses_vehicle_nodes_up_front():
    res = subprocess.run(
        [sys.executable, "-m", "icedock", "tick", str(REPO / "missions" / "basin_docking.yaml")],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2
    assert (
        "basin_docking.yaml:12:9: trees.BasinDocking/Sequence[0]/BackOut(undock): "
        "BackOut needs the services" in res.stderr
    )
    assert "Traceback" not in res.stderr
