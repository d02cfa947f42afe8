"""The vehicle's software never reaches the simulator: neither by import nor, at run time, by
following references from what the leaves are given."""

import gc
import subprocess
import sys
import types
from pathlib import Path

import mujoco
import pytest
from icedock.app.parts import World
from icedock.app.recording import RunRecorder
from icedock.app.runtime import Run, RunOptions
from icedock.sim.simulator import Simulator

MISSION = Path(__file__).parent / "missions" / "dock_from_front.yaml"


@pytest.mark.parametrize(
    "package",
    [
        "icedock.behaviors",
        "icedock.vehicle.guidance",
        "icedock.vehicle.control",
        "icedock.vehicle.feeds",
        "icedock.estimation.service",
        "icedock.missions.executive",
    ],
)
def test_vehicle_software_imports_neither_mujoco_nor_the_simulator(package):
    code = (
        f"import sys, {package}; print(sorted(m for m in sys.modules if m == 'mujoco' "
        "or m.startswith(('icedock.sim', 'icedock.app'))))"
    )
    assert (
        subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout.strip()
        == "[]"
    )


def reachable(root, limit=200_000):
    """Every object reachable from ``root`` by reference, without going through modules, classes
    or functions' globals (a reference, not an import, is what would leak truth at run time)."""
    seen, stack, out = set(), [root], []
    while stack and len(seen) < limit:
        obj = stack.pop()
        if id(obj) in seen or isinstance(obj, (types.ModuleType, type)):
            continue
        seen.add(id(obj))
        out.append(obj)
        if isinstance(obj, types.FunctionType):
            stack.extend(
                c.cell_contents for c in (obj.__closure__ or ()) if c.cell_contents is not None
            )
            continue
        stack.extend(gc.get_referents(obj))
    return out


@pytest.mark.parametrize("recorded", [False, True])
def test_nothing_the_leaves_are_given_leads_to_the_simulator(tmp_path, recorded):
    """With a recording too: an audit found the recorder, which holds the world's camera and
    Rerun's stream, among the localization service's listeners."""
    record = tmp_path / "r.rrd" if recorded else None
    run = Run(RunOptions(mission=MISSION, seed=1, record=record))
    context = run.vehicle.executive.context
    found = reachable(context)
    assert any(o is run.vehicle.loc for o in found) and any(
        o is run.vehicle.detections for o in found
    )  # the walk does follow references
    truth = (Simulator, mujoco.MjData, mujoco.MjModel, Run, RunRecorder, World)
    leaks = [type(o).__name__ for o in found if isinstance(o, truth)]
    assert leaks == []
    assert not recorded or any(isinstance(o, RunRecorder) for o in reachable(run))
    run.world.close()
    if run.recorder is not None:
        run.recorder.close()
