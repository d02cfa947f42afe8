"""The simulator's judgement of docking: truth-side monitors and the attempt records.

Nothing here reaches the vehicle's software.  The tree *claims* a docking when its
``docking_state`` reaches COMPLETED; the simulator says whether it is true:

    docked ⇔ over the last WINDOW_S of simulated time (sampled at the control rate):
             the nose tip within AXIAL_TOLERANCE, along the dock axis, of where a nose resting
             on the end stop sits (the goal for a centred nose; further out by
             :func:`~icedock.sim.dock.seat_shortfall` for one off the axis, which rests on the
             frame's nearer rod higher up its curve) throughout,
             the nose hemisphere's centre off the axis by no more than the tube's rods allow
             (:func:`~icedock.sim.dock.free_radius`) + AXIAL_TOLERANCE throughout (in the
             tube; the centre, not the tip: a hull resting on the stop and on one side of the
             tube's front ring is tilted, and its tip is further off),
             the mean end-stop switch force > the scenario's switch_threshold,
             and the mean speed of the nose tip ≤ REST_SPEED (the docking point at rest; the
             hull may still pivot on it by a few mm/s)

all in the *true* dock frame.  The window, not one instant, because a hull pressed on the end
stop chatters on its contacts at the millisecond scale (the switch reads 0 for single steps).
Each docking attempt (``docking_state`` leaving anything for STARTING) gets a record: start, end,
final stage, error, the minimum distance of the nose tip to the true goal, and whether the hull
touched a funnel arm (a contact monitor on the MuJoCo contacts), so that campaigns tell "stuck
and detected" from "stuck and undetected".  The stages
come from ``docking_history``, every change in order, as several can happen within one tick.
"""

from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass

import numpy as np
from icedock.sim.dock import free_radius, seat_shortfall
from icedock.sim.faults import DOCK_ARM_PREFIX
from icedock.sim.scenario import Dock

AXIAL_TOLERANCE = 0.005  # m: contact penetration on the end stop is a few millimetres
REST_SPEED = 0.01  # m/s
WINDOW_S = 1.0  # s


@dataclass
class Attempt:
    """One docking attempt as the summary reports it; times in s of simulation time."""

    start_s: float
    end_s: float | None = None
    final_stage: str = "STARTING"
    error: str = ""
    min_distance_m: float = float("inf")  # nose tip to the true goal
    arm_contact: bool = False
    claimed: bool = False  # the tree reached COMPLETED
    truth: bool | None = None  # the simulator's judgement when the attempt ended

    def as_dict(self) -> dict:
        """The record for the summary JSON, floats rounded to 4 decimals."""
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in asdict(self).items()}


class DockingJudge:
    """Watches the true state at the control rate and the tree's ``docking_state`` at each tick."""

    def __init__(self, sim, dock: Dock, nose_offset: float, hull_radius: float):
        self.sim = sim
        self.dock = dock
        self.nose_b = np.array([nose_offset, 0.0, 0.0])
        self.hull_radius = hull_radius
        self._nose_centre_b = np.array([nose_offset - hull_radius, 0.0, 0.0])  # its hemisphere
        self._radial_bound = free_radius(dock, hull_radius) + AXIAL_TOLERANCE
        model = sim.model
        # per geom: 1 on the hull, 2 a funnel arm, 0 anything else (a contact's pair is 1 and 2)
        self._role = np.zeros(model.ngeom, np.int8)
        self._role[model.geom_bodyid == sim.hydro.body] = 1
        arms = [i for i in range(model.ngeom) if model.geom(i).name.startswith(DOCK_ARM_PREFIX)]
        self._role[arms] = 2
        self.attempts: list[Attempt] = []
        self._distance = float("inf")  # the nose tip to the goal at the last sample (none yet)
        self.state = ""
        self.seen = 0  # entries of docking_history handled
        self.events: list[dict] = []
        rate = 50.0  # the runtime calls sample() at the control rate
        self._window_len = round(WINDOW_S * rate)
        self._window: deque[tuple[float, float, float, float]] = deque(
            maxlen=self._window_len
        )  # axial (from the seat), radial (the hemisphere's centre), force, speed

    def nose_in_dock(self, st=None, point_b=None) -> np.ndarray:
        """The true nose tip (or ``point_b``) in the true dock frame (``st``: the true state, if
        already read)."""
        st = self.sim.truth() if st is None else st
        p_b = self.nose_b if point_b is None else point_b
        return self.dock.c_d_n.T @ (st.position + st.c_b_n @ p_b - np.asarray(self.dock.position))

    def docked(self) -> bool:
        """The rule of the module docstring, on the window of true states up to now."""
        if len(self._window) < self._window_len:
            return False
        w = np.array(self._window)
        return bool(
            np.all(np.abs(w[:, 0]) <= AXIAL_TOLERANCE)
            and np.all(w[:, 1] <= self._radial_bound)
            and w[:, 2].mean() > self.dock.switch_threshold
            and w[:, 3].mean() <= REST_SPEED
        )

    def _touching_arm(self) -> bool:
        """Whether any MuJoCo contact joins the hull and a funnel arm (one array operation over
        the contacts: a docked vehicle has dozens, and this runs at 50 Hz)."""
        d = self.sim.data
        if d.ncon == 0:
            return False
        roles = self._role[d.contact.geom[: d.ncon]]  # (ncon, 2)
        return bool(np.any(roles[:, 0] * roles[:, 1] == 2))

    def sample(self, st) -> None:
        """At the control rate, with the true state ``st``: the docked window, and the running
        attempt's truth monitors."""
        nose = self.nose_in_dock(st)
        self._distance = float(np.linalg.norm(nose))
        centre = self.nose_in_dock(st, self._nose_centre_b)
        seat = seat_shortfall(centre[1:], self.hull_radius)
        nu = st.nu
        nose_speed = float(np.linalg.norm(nu[:3] + np.cross(nu[3:], self.nose_b)))
        self._window.append(
            (
                float(nose[0]) - seat,
                float(np.hypot(centre[1], centre[2])),
                self.sim.switch_force(),
                nose_speed,
            )
        )
        if not self.attempts or self.attempts[-1].end_s is not None:
            return
        a = self.attempts[-1]
        a.min_distance_m = min(a.min_distance_m, self._distance)
        a.arm_contact = a.arm_contact or self._touching_arm()

    def observe(self, history: list[tuple[float, str, str]]) -> None:
        """After each tick: the tree's docking-state changes (``docking_history``) not seen yet."""
        for t, state, error in history[self.seen :]:
            self._change(t, state, error)
        self.seen = len(history)

    def _change(self, t: float, state: str, error: str) -> None:
        self.state = state
        self.events.append({"t": round(t, 3), "docking_state": state, "docking_error": error})
        open_attempt = bool(self.attempts) and self.attempts[-1].end_s is None
        if state == "STARTING" or (state in ("IN_PROGRESS", "FINISHING") and not open_attempt):
            self._end(t)
            # where the nose is as it starts: an attempt ended at its first tick has no sample
            self.attempts.append(
                Attempt(start_s=round(t, 3), final_stage=state, min_distance_m=self._distance)
            )
        elif open_attempt:
            a = self.attempts[-1]
            a.final_stage, a.error = state, error
            if state in ("COMPLETED", "ERROR"):
                a.claimed = state == "COMPLETED"
                self._end(t)
                if a.claimed and not a.truth:
                    self.events.append(
                        {"t": round(t, 3), "false_claim": True, "attempt": len(self.attempts)}
                    )

    def _end(self, t: float) -> None:
        if self.attempts and self.attempts[-1].end_s is None:
            a = self.attempts[-1]
            a.end_s = round(t, 3)
            a.truth = self.docked()

    def false_claim(self) -> bool:
        """An attempt ended COMPLETED where the simulator saw no dock (its ``false_claim``
        event)."""
        return any(a.claimed and not a.truth for a in self.attempts)

    def finish(self, t: float) -> dict:
        """At the end of the run: close the attempt and give the summary's ``docked``."""
        self._end(t)
        claimed = self.state == "COMPLETED"
        return {"claimed": claimed, "truth": self.docked()}
