"""The simulator's judgement of docking: truth-side monitors and the attempt records.

Nothing here reaches the vehicle's software.  The tree *claims* a docking when its
``docking_state`` reaches COMPLETED; the simulator says whether it is true:

    docked ⇔ |nose tip − goal| along the dock axis ≤ AXIAL_TOLERANCE
             and the nose tip's radial offset ≤ radial_clearance + AXIAL_TOLERANCE (in the tube)
             and the end-stop switch force > the scenario's switch_threshold
             and the vehicle's speed ≤ REST_SPEED

all in the *true* dock frame.  Each docking attempt (``docking_state`` leaving anything for
STARTING) gets a record: start, end, final stage, error, the minimum distance of the nose tip to
the true goal, and whether the hull touched a funnel arm (a contact monitor on the MuJoCo
contacts), so that campaigns tell "stuck and detected" from "stuck and undetected".  (The
tree may pass STARTING within one tick: an attempt also opens on IN_PROGRESS or FINISHING.)
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from icedock.sim.faults import DOCK_ARM_PREFIX
from icedock.sim.scenario import Dock

AXIAL_TOLERANCE = 0.005  # m: contact penetration on the end stop is a few millimetres
REST_SPEED = 0.01  # m/s


@dataclass
class Attempt:
    start_s: float
    end_s: float | None = None
    final_stage: str = "STARTING"
    error: str = ""
    min_distance_m: float = float("inf")  # nose tip to the true goal
    arm_contact: bool = False
    claimed: bool = False  # the tree reached COMPLETED
    truth: bool | None = None  # the simulator's judgement when the attempt ended

    def as_dict(self) -> dict:
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in asdict(self).items()}


class DockingJudge:
    """Watches the true state at the control rate and the tree's ``docking_state`` at each tick."""

    def __init__(self, sim, dock: Dock, nose_offset: float):
        self.sim = sim
        self.dock = dock
        self.nose_b = np.array([nose_offset, 0.0, 0.0])
        model = sim.model
        self._hull = {i for i in range(model.ngeom) if model.geom_bodyid[i] == sim.hydro.body}
        self._arms = {i for i in range(model.ngeom) if model.geom(i).name.startswith(DOCK_ARM_PREFIX)}
        self.attempts: list[Attempt] = []
        self.state = ""
        self.events: list[dict] = []

    def nose_in_dock(self) -> np.ndarray:
        st = self.sim.truth()
        return self.dock.c_d_n.T @ (st.position + st.c_b_n @ self.nose_b - np.asarray(self.dock.position))

    def docked(self) -> bool:
        """The rule of the module docstring, on the true state now."""
        x, y, z = self.nose_in_dock()
        speed = float(np.linalg.norm(self.sim.truth().nu[:3]))
        return bool(
            abs(x) <= AXIAL_TOLERANCE
            and np.hypot(y, z) <= self.dock.radial_clearance + AXIAL_TOLERANCE
            and self.sim.switch_force() > self.dock.switch_threshold
            and speed <= REST_SPEED
        )

    def _touching_arm(self) -> bool:
        d = self.sim.data
        for c in d.contact[: d.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            if (g1 in self._hull and g2 in self._arms) or (g2 in self._hull and g1 in self._arms):
                return True
        return False

    def sample(self) -> None:
        """At the control rate: the running attempt's truth monitors."""
        if not self.attempts or self.attempts[-1].end_s is not None:
            return
        a = self.attempts[-1]
        a.min_distance_m = min(a.min_distance_m, float(np.linalg.norm(self.nose_in_dock())))
        a.arm_contact = a.arm_contact or self._touching_arm()

    def observe(self, t: float, state: str, error: str) -> None:
        """After each tick: the tree's docking_state and docking_error."""
        if state == self.state:
            return
        self.state = state
        self.events.append({"t": round(t, 3), "docking_state": state, "docking_error": error})
        open_attempt = bool(self.attempts) and self.attempts[-1].end_s is None
        if state == "STARTING" or (state in ("IN_PROGRESS", "FINISHING") and not open_attempt):
            self._end(t)
            self.attempts.append(Attempt(start_s=round(t, 3), final_stage=state))
        elif open_attempt:
            a = self.attempts[-1]
            a.final_stage, a.error = state, error
            if state in ("COMPLETED", "ERROR"):
                a.claimed = state == "COMPLETED"
                self._end(t)
                if a.claimed and not a.truth:
                    self.events.append({"t": round(t, 3), "false_claim": True, "attempt": len(self.attempts)})

    def _end(self, t: float) -> None:
        if self.attempts and self.attempts[-1].end_s is None:
            a = self.attempts[-1]
            a.end_s = round(t, 3)
            a.truth = self.docked()

    def finish(self, t: float) -> dict:
        """At the end of the run: close the attempt and give the summary's ``docked``."""
        self._end(t)
        claimed = self.state == "COMPLETED"
        return {"claimed": claimed, "truth": self.docked()}
