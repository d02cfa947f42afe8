"""The services leaves use are declared per node and checked when the executive is built."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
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
