"""The physics loop: a compiled MuJoCo world with the vehicle's hydrodynamics applied each step."""

from __future__ import annotations

import mujoco
import numpy as np
from icedock.sim import frames
from icedock.sim.dock import SWITCH
from icedock.sim.vehicle_body import BODY, HydroBody
from icedock.vehicle.model import VehicleState
from icedock.vehicle.params import VehicleParams

# MuJoCo's warnings of a state it gave up on (and reset to the model's initial one)
_DIVERGED = (
    "the physics diverged (MuJoCo: NaN, Inf or huge {}, and the state reset); a force or"
    " current beyond what the model integrates at its step"
)
UNSTABLE = {
    mujoco.mjtWarning.mjWARN_BADQPOS: _DIVERGED.format("position"),
    mujoco.mjtWarning.mjWARN_BADQVEL: _DIVERGED.format("velocity"),
    mujoco.mjtWarning.mjWARN_BADQACC: _DIVERGED.format("acceleration"),
    # MuJoCo zeroes such a command and goes on: the vehicle would drift to the time limit
    mujoco.mjtWarning.mjWARN_BADCTRL: "the thruster commands are NaN, Inf or huge (MuJoCo:"
    " bad ctrl): the vehicle's software no longer computes numbers (its estimate diverged?)",
}


class SimulationUnstable(RuntimeError):
    """MuJoCo's integration diverged: the run cannot go on."""


class Simulator:
    """Owns ``MjModel``/``MjData``; steps physics with thruster commands and the truth
    hydrodynamics.

    This is truth: its state is for sensors, evaluation and recording, never for the vehicle's
    software.
    """

    def __init__(
        self,
        xml: str,
        truth: VehicleParams,
        water_density: float = 1000.0,
        current_ned=(0.0, 0.0, 0.0),
    ):
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.truth_params = truth
        self.hydro = HydroBody(self.model, truth, water_density)
        self.hydro.current_ned = np.asarray(current_ned, dtype=float)
        self.dt = float(self.model.opt.timestep)
        mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        """Simulated time, s (MuJoCo's ``data.time``)."""
        return float(self.data.time)

    def set_current(self, current_ned) -> None:
        """Water current in NED, m/s, that the hydrodynamics see from the next step."""
        self.hydro.current_ned = np.asarray(current_ned, dtype=float)

    def command(self, u: np.ndarray) -> None:
        """Normalised thruster commands in [−1, 1] (MuJoCo clamps: saturation)."""
        self.data.ctrl[self.hydro.actuators] = u

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps of ``dt``, applying the truth hydrodynamics before each."""
        for _ in range(n):
            self.hydro.apply(self.data)
            mujoco.mj_step(self.model, self.data)

    def check_stable(self) -> None:
        """Raise :class:`SimulationUnstable` once MuJoCo has met a non-finite or huge position,
        velocity or acceleration (it then resets the state to the model's initial one, time
        included, and a run would go on from there, or never reach its time limit) or thruster
        command."""
        for warning, why in UNSTABLE.items():
            if self.data.warning[warning].number:
                raise SimulationUnstable(why)

    def truth(self) -> VehicleState:
        """The vehicle's true state: for sensors, judging and recording, never for its software."""
        return self.hydro.state(self.data)

    def solids_cut(
        self, position_ned, c_b_n, depth: float, besides: str | None = None
    ) -> list[tuple[str, float]]:
        """(geom, m) of each solid of the world the vehicle would cut into by more than
        ``depth`` at this pose (CO in NED, C_b^n), deepest first, but those of the body
        ``besides`` (the dock, for a vehicle in it): MuJoCo's own contacts on a scratch state,
        so the geometry judged is the simulated one."""
        data = mujoco.MjData(self.model)
        adr = self.model.joint(BODY).qposadr[0]
        data.qpos[adr : adr + 3] = frames.ned_to_mj(position_ned)
        data.qpos[adr + 3 : adr + 7] = frames.quat_mj_from_c_b_n(c_b_n)
        mujoco.mj_fwdPosition(self.model, data)
        vehicle = self.model.body(BODY).id
        skip = self.model.body(besides).id if besides is not None else None
        cuts: dict[str, float] = {}
        for c in data.contact[: data.ncon]:
            roots = [self.model.body_rootid[self.model.geom_bodyid[g]] for g in c.geom]
            ours = [root == vehicle for root in roots]
            if ours.count(True) == 1 and -c.dist > depth:
                other = c.geom[ours.index(False)]
                if skip is not None and roots[ours.index(False)] == skip:
                    continue
                name = self.model.geom(other).name or f"geom {other}"
                cuts[name] = max(cuts.get(name, 0.0), -float(c.dist))
        return sorted(cuts.items(), key=lambda kv: -kv[1])

    def switch_force(self) -> float:
        """Normal force on the dock's end-stop contact switch, N (0 without a dock)."""
        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SENSOR, SWITCH)
        return float(self.data.sensordata[self.model.sensor_adr[sid]]) if sid >= 0 else 0.0
