"""The paper's docking algorithm (III-B, Algorithm 1, fig. 4) as tree leaves.

The state machine of fig. 4 is spread over the tree, where a user sees and changes it::

    WaitForDockingCommand          WAIT_FOR_COMMAND
    StartDocking                   STARTING: read the dock pose, plan, publish the thresholds
    ReactiveSequence:
      - DockingConditions: [MarkerVisibility, Glideslope]
      - DockingInProgress          IN_PROGRESS: step along the axis until the nose is in the cone
    ReactiveSequence:
      - DockingConditions: [MarkerVisibility]
      - FinishDocking              FINISHING: push forward until still at the goal → COMPLETED

A condition score below its threshold or a stuck vehicle makes the stage fail (ERROR, with the
reason in ``docking_error``); recovery (BackOut, retries) is the tree's business, not the leaves'.
The stage is published in the run's root blackboard as ``docking_state`` so that the tree, the
summary and the recording show the paper's states; the plan is ``docking_plan``.

Everything here is judged on the vehicle's estimate and the dock pose it is told: the simulator
judges the result separately (``docked.truth`` in the run summary).
"""

from __future__ import annotations

import enum
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from icedock.behaviors.node import ActionNode, BtNode, Status
from icedock.behaviors.ports import Bool, Float, Port, input_port
from icedock.behaviors.registry import register
from icedock.contracts import PoseEstimate, Push, Waypoint, YawMode, euler_to_matrix

STATE, ERROR, PLAN = "@docking_state", "@docking_error", "@docking_plan"
# every change of docking_state as (t, state, error), in order: several may happen in one tick
# (STARTING → IN_PROGRESS → ERROR), and the run's judge and the checkers' restarts need each one
HISTORY = "@docking_history"
STAGE = (STATE, ERROR, HISTORY)  # what publish_state writes


class DockingState(enum.Enum):
    """The paper's stages (fig. 4), as published in ``docking_state``."""

    WAIT_FOR_COMMAND = "WAIT_FOR_COMMAND"
    STARTING = "STARTING"
    IN_PROGRESS = "IN_PROGRESS"
    FINISHING = "FINISHING"
    COMPLETED = "COMPLETED"
    ERROR = "ERROR"


def publish_state(node: BtNode, state: DockingState, error: str = "") -> None:
    """Set ``docking_state`` (and ``docking_error``), recording a change in the history."""
    scope = node.scope
    if STATE not in scope or scope.get(STATE) != state.value:
        history = scope.get(HISTORY) if HISTORY in scope else []
        scope.set(HISTORY, [*history, (node.context.clock.now(), state.value, error)])
    scope.set(STATE, state.value)
    scope.set(ERROR, error)


def stage_epoch(node: BtNode) -> int:
    """How many times docking_state has changed in this run."""
    return len(node.scope.get(HISTORY)) if HISTORY in node.scope else 0


def nose_in_dock(node: BtNode, est: PoseEstimate) -> np.ndarray:
    """The nose tip in the told dock frame (x out of the dock; 0 at the docking goal), on the
    estimate."""
    nose_n = est.position + est.c_b_n @ node.context.body.nose_b
    return node.context.dock.to_dock(nose_n)


@dataclass(frozen=True)
class DockingPlan:
    """What StartDocking decided, for the stages after it."""

    waypoints: tuple[Waypoint, ...]  # align, depth, lateral, then the forward steps
    first_step: int  # index of the first forward step (stuck detection runs from there)
    finish_distance: float  # m, nose to goal: IN_PROGRESS → FINISHING
    completion_distance: float  # m
    stuck_time_s: float  # s
    progress_m: float  # m, progress along the axis that resets the stuck timer


class StuckMonitor:
    """Forward motion is commanded but the vehicle makes no progress along the dock axis.

    Progress is the distance travelled into the dock: the estimated velocity along the axis,
    integrated over the ticks — the vehicle's own odometry (DVL and IMU), which corrections of
    the *position* estimate do not move.  (Measured on the estimated position instead, a
    vehicle held on an arm while the tags pull its estimate a few centimetres along the axis
    was reported 18 s late.)  The vehicle is stuck when its farthest point into the dock has
    moved on by no more than ``progress_m`` over the last ``stuck_time_s``: a sliding window,
    so a stop is reported ``stuck_time_s`` after the motion ended.  (Counted from the last
    whole ``progress_m`` gained instead, a vehicle that crept the last centimetres onto a snag
    was reported 13.8 s after it stood still, with 10 s asked: an audit.)  A slow vehicle gains
    ``progress_m`` in every window (any speed above progress_m / stuck_time_s, 5 mm/s with the
    defaults) and is never reported; one held by the arms or the tube gains nothing and is.
    Backing off and coming again is no progress: the farthest point is what counts.
    """

    def __init__(self, stuck_time_s: float, progress_m: float):
        self.stuck_time_s = stuck_time_s
        self.progress_m = progress_m
        self.restart()

    def restart(self) -> None:
        """Forget the progress so far (a new stage)."""
        self.travelled, self.best = 0.0, 0.0
        self.t: float | None = None  # the time of the last sample
        # (t, farthest point by then), from the newest at or before t − stuck_time_s on
        self._window: deque[tuple[float, float]] = deque()

    def stuck(self, t: float, speed_in: float) -> bool:
        """At time ``t`` with the estimated speed into the dock ``speed_in`` (m/s)."""
        if self.t is not None:
            self.travelled += speed_in * (t - self.t)
        self.t = t
        self.best = max(self.best, self.travelled)
        window = self._window
        window.append((t, self.best))
        while len(window) > 1 and window[1][0] <= t - self.stuck_time_s:
            window.popleft()
        t0, best0 = window[0]
        return t - t0 >= self.stuck_time_s and self.best - best0 <= self.progress_m


def speed_into_dock(node: BtNode, est: PoseEstimate) -> float:
    """The estimated velocity along the told dock axis, positive into the dock, m/s."""
    return float(-(est.c_b_n @ est.velocity_b) @ node.context.dock.c_d_n[:, 0])


def _below(params: Mapping[str, Any], name: str, limit: str, unit: str, why: str) -> list[str]:
    """check_static's problem when parameter ``name`` is not below parameter ``limit``."""
    value, bound = params.get(name), params.get(limit)
    if value is None or bound is None or value < bound:
        return []
    return [
        f"parameter '{name}': {value:g} {unit} is not less than {limit} ({bound:g} {unit}){why}"
    ]


def _stage_ports(distance: str, what: str) -> tuple[Port, Port, Port]:
    """A moving stage's own distance threshold, then stuck time and timeout (None:
    StartDocking's)."""
    return (
        input_port(
            distance,
            Float(min=0.0),
            default=None,
            unit="m",
            description=f"{what} (default: StartDocking's)",
        ),
        input_port(
            "stuck_time_s",
            Float(min=0.5),
            default=None,
            unit="s",
            description="no progress along the axis for this long while pushing forward:"
            " FAILURE stuck (default: StartDocking's)",
        ),
        input_port(
            "timeout_s",
            Float(min=1.0),
            default=180.0,
            unit="s",
            description="FAILURE timeout after this long",
        ),
    )


@register
class WaitForDockingCommand(ActionNode):
    """RUNNING until the command entry is true; an entry nobody wrote means go."""

    PUBLISHES = STAGE
    PORTS = (
        input_port(
            "command",
            Bool(),
            default="{dock_command}",
            description="the docking command (true, or an entry nobody wrote: go)",
            unwritten_ok=True,
        ),
    )

    def on_start(self) -> Status:
        """SUCCESS for a true command or an entry nobody wrote; otherwise publish
        WAIT_FOR_COMMAND and check again next tick.  The entry is read as BT.CPP reads a bool
        (a number is true unless 0, "true"/"false" text is parsed); anything else ("maybe")
        fails the node, naming the port, rather than wait for ever."""
        if self.input_or("command", True):
            return Status.SUCCESS
        publish_state(self, DockingState.WAIT_FOR_COMMAND)
        return Status.RUNNING


@register
class StartDocking(ActionNode):
    """Read the told dock pose and plan the docking trajectory (paper III-B); publish it and the
    stages' thresholds.

    The plan: go to the approach point (the nose ``approach_distance`` out along the dock axis,
    at the current lateral offset and depth) and align the heading with the axis; then the dock's
    depth; then the lateral offset (dock y = 0); then forward steps of ``step_size`` along the
    axis until the nose is at the docking goal.
    """

    SERVICES = ("localization", "dock", "body")
    PUBLISHES = (*STAGE, PLAN)
    PORTS = (
        input_port(
            "step_size",
            Float(min=0.05, max=2.0),
            default=0.3,
            unit="m",
            description="forward steps along the axis",
        ),
        input_port(
            "approach_distance",
            Float(min=0.5, max=20.0),
            default=3.0,
            unit="m",
            description="nose to goal along the axis where the approach starts"
            " (inside the centre tag's 0.5-6 m)",
        ),
        input_port(
            "speed",
            Float(min=0.01, max=1.0),
            default=0.15,
            unit="m/s",
            description="cruise speed between plan waypoints",
        ),
        input_port(
            "tolerance_m",
            Float(min=0.01),
            default=0.05,
            unit="m",
            description="a plan waypoint is reached within this distance",
        ),
        input_port(
            "tolerance_yaw_deg",
            Float(min=0.1, max=45.0),
            default=2.0,
            unit="deg",
            description="and within this heading error",
        ),
        input_port(
            "finish_distance",
            Float(min=0.0),
            default=1.6,
            unit="m",
            description="nose this close to the goal: FINISHING"
            " (inside the funnel, past its mouth at 1.8 m)",
        ),
        input_port(
            "completion_distance",
            Float(min=0.0),
            default=0.1,
            unit="m",
            description="docked within this distance of the goal",
        ),
        input_port(
            "stuck_time_s",
            Float(min=0.5),
            default=10.0,
            unit="s",
            description="no progress along the axis for this long: stuck",
        ),
        input_port(
            "progress_m",
            Float(min=0.001),
            default=0.05,
            unit="m",
            description="progress along the axis that counts as moving",
        ),
    )

    @classmethod
    def check_static(cls, params: Mapping[str, Any], n_children: int) -> list[str]:
        """FINISHING must start outside the completion distance: with it inside, the push that
        takes the nose into the tube would begin where the vehicle already counts as docked."""
        return _below(
            params, "completion_distance", "finish_distance", "m", ", where FINISHING starts"
        )

    def on_start(self) -> Status:
        """Plan from the estimate and the told dock pose (see the class docstring) into
        ``docking_plan``, going through STARTING to IN_PROGRESS in this one tick."""
        publish_state(self, DockingState.STARTING)
        dock, est = self.context.dock, self.context.localization.estimate()
        nose = self.context.body.nose_b
        heading = dock.docked_heading
        offset_n = (
            euler_to_matrix(0.0, 0.0, heading) @ nose
        )  # CO = nose point - offset, once aligned
        here_d = nose_in_dock(self, est)
        depth = float(dock.position[2] - offset_n[2])

        def at(x_d: float, y_d: float, z_n: float | None) -> Waypoint:
            p = dock.to_nav([x_d, y_d, 0.0]) - offset_n
            p[2] = depth if z_n is None else z_n
            return Waypoint(
                p,
                np.array([0.0, 0.0, heading]),
                YawMode.HOLD_YAW,
                self.get_input("tolerance_m"),
                np.deg2rad(self.get_input("tolerance_yaw_deg")),
                self.get_input("speed"),
            )

        approach, step = self.get_input("approach_distance"), self.get_input("step_size")
        lateral = float(here_d[1])
        plan = [
            at(approach, lateral, float(est.position[2])),
            at(approach, lateral, None),
            at(approach, 0.0, None),
        ]
        n_steps = int(np.ceil(approach / step - 1e-9))
        plan += [at(max(approach - k * step, 0.0), 0.0, None) for k in range(1, n_steps + 1)]
        self.scope.set(
            PLAN,
            DockingPlan(
                tuple(plan),
                3,
                self.get_input("finish_distance"),
                self.get_input("completion_distance"),
                self.get_input("stuck_time_s"),
                self.get_input("progress_m"),
            ),
        )
        publish_state(self, DockingState.IN_PROGRESS)
        return Status.SUCCESS


class _DockingStage(ActionNode):
    """What both moving stages share: the plan, the clock, stuck detection, the timeout."""

    STATE: DockingState
    SERVICES: ClassVar[tuple[str, ...]] = ("localization", "guidance", "dock", "body")
    PUBLISHES = STAGE
    NEEDS = ((PLAN, "StartDocking"),)

    def plan(self) -> DockingPlan:
        if PLAN not in self.scope:
            raise self.error("no docking plan: run StartDocking first")
        plan: DockingPlan = self.scope.get(PLAN)  # written by StartDocking
        return plan

    def threshold(self, port: str, plan_value: float) -> float:
        value = self.get_input(port)
        return plan_value if value is None else value

    def on_start(self) -> Status:
        plan = self.plan()
        self._plan = plan
        self._started = self.context.clock.now()
        self._stuck = StuckMonitor(
            self.threshold("stuck_time_s", plan.stuck_time_s), plan.progress_m
        )
        publish_state(self, self.STATE)
        self.begin(plan)
        return self.on_running()

    def begin(self, plan: DockingPlan) -> None:
        raise NotImplementedError

    def fail(self, error: str) -> Status:
        self.context.guidance.hold()
        publish_state(self, DockingState.ERROR, error)
        self.feedback_message = error
        return Status.FAILURE

    def timed_out(self) -> bool:
        return self.waited(self._started, 1000.0 * self.get_input("timeout_s"))

    def on_halted(self) -> None:
        """Hold the vehicle; a stage halted from above while it ran (a Timeout, a reactive
        condition) ends its attempt as ERROR ``halted``, not left IN_PROGRESS for the rest of
        the run.  One whose own check already said why (DockingConditions' ``score:`` failure
        halting it in a ReactiveSequence) keeps that reason."""
        self.context.guidance.hold()
        if self.scope.get(STATE) == self.STATE.value:
            publish_state(self, DockingState.ERROR, "halted")


@register
class DockingInProgress(_DockingStage):
    """Fly the plan: SUCCESS when the nose is within finish_distance of the goal; FAILURE when
    stuck or out of time.

    Each tick (paper Algorithm 1): nose inside the cone → SUCCESS; waypoint reached → the next
    one; the pose command goes to guidance.  Stuck detection runs during the forward steps.
    """

    STATE = DockingState.IN_PROGRESS
    PORTS = _stage_ports("finish_distance", "SUCCESS when the nose is this close to the goal")

    def begin(self, plan: DockingPlan) -> None:
        """Send the plan's first waypoint; finish_distance is this node's, or the plan's when not
        given."""
        self._index = 0
        self._finish = self.threshold("finish_distance", plan.finish_distance)
        self.context.guidance.go_to(plan.waypoints[0])

    def on_running(self) -> Status:
        """In this order: the nose within finish_distance succeeds; stuck (from the first forward
        step on) or out of time fails; else the current waypoint, or the next once it is reached,
        goes to guidance."""
        est = self.context.localization.estimate()
        nose = nose_in_dock(self, est)
        if np.linalg.norm(nose) <= self._finish:
            return Status.SUCCESS
        if self._index >= self._plan.first_step and self._stuck.stuck(
            self.context.clock.now(), speed_into_dock(self, est)
        ):
            return self.fail("stuck")
        if self.timed_out():
            return self.fail("timeout")
        if self.context.guidance.reached() and self._index + 1 < len(self._plan.waypoints):
            self._index += 1
        self.context.guidance.go_to(self._plan.waypoints[self._index])
        return Status.RUNNING


@register
class FinishDocking(_DockingStage):
    """Push forward into the dock; SUCCESS (COMPLETED) when within completion_distance of the goal
    and still for still_time_s.

    The push (paper: "simply thrusts forwards until docked") is an open-loop surge force while
    depth, heading and the dock axis are held on the estimate; it goes on after SUCCESS, so the
    vehicle stays pressed on the end stop until the tree commands something else.

    "Still" is judged on the vehicle's odometry over the last ``still_time_s`` (the estimated
    velocity integrated over the ticks, as :class:`StuckMonitor` measures progress): its 3-D
    path spans less than ``still_speed`` × ``still_time_s``.  Inside the tube the estimate runs
    without DVL lock (the rods are inside the DVL's blanking distance) and without the centre
    tag, so its instantaneous velocity wanders by a few cm/s around a vehicle at rest; its
    displacement over seconds does not.  The estimated *position* is no measure of motion there:
    each USBL fix moves it by centimetres (by 7–13 cm in a 3 s window under the ice, where the
    transceiver is 5 m away), though the vehicle is pressed on the stop.  A nose that rocks on
    the end stop after a hard arrival moves little on the estimate, though (a 500-sequence
    campaign had one such false claim), so ``contact_share`` can ask the end-stop switch: closed in
    that share of the window's ticks (the switch chatters while the nose rocks and reads closed
    steadily once it is pressed at rest).  Stuck detection applies until the nose has reached
    the completion region once: a vehicle that got there and cannot settle times out instead.
    """

    STATE = DockingState.FINISHING
    PORTS = (
        input_port(
            "surge_force_n",
            Float(min=0.5, max=80.0),
            default=10.0,
            unit="N",
            description="forward thrust",
        ),
        input_port(
            "still_speed",
            Float(min=0.001),
            default=0.02,
            unit="m/s",
            description="slower than this counts as not moving",
        ),
        input_port(
            "still_time_s",
            Float(min=0.0),
            default=3.0,
            unit="s",
            description="still for this long within completion_distance: COMPLETED (0: at once)",
        ),
        input_port(
            "contact_share",
            Float(min=0.0, max=1.0),
            default=0.0,
            description="share of the still window's ticks the dock's end-stop switch must read "
            "closed (0: the switch is not asked, as in the paper)",
        ),
        *_stage_ports("completion_distance", "docked within this distance of the goal"),
    )
    SERVICES = (*_DockingStage.SERVICES, "dock_contact")

    @classmethod
    def check_static(cls, params: Mapping[str, Any], n_children: int) -> list[str]:
        """A stillness window as long as the stage's timeout: it could never complete."""
        why = ": the stage would time out before it could complete"
        return _below(params, "still_time_s", "timeout_s", "s", why)

    def begin(self, plan: DockingPlan) -> None:
        """Start the push into the dock (along the told axis, holding its heading) with an empty
        stillness window."""
        self._completion = self.threshold("completion_distance", plan.completion_distance)
        self._track: deque[tuple[float, np.ndarray, bool]] = (
            deque()
        )  # (t, odometry, switch closed) over the still window
        self._odometry = np.zeros(3)  # m, the estimated velocity integrated over the ticks
        self._last_t: float | None = None
        self._reached = False
        dock = self.context.dock
        self.context.guidance.push(
            Push(
                self.get_input("surge_force_n"),
                np.asarray(dock.position, float),
                -dock.c_d_n[:, 0],
                dock.docked_heading,
            )
        )

    def on_running(self) -> Status:
        """COMPLETED once the nose has been inside completion_distance for a whole still_time_s
        window, its positions in it span less than still_speed × still_time_s, and the switch
        read closed in contact_share of its ticks; leaving the region empties the window (with
        contact_share > 0, a tick with the switch closed measures the axial distance only).
        Stuck counts only until the region was first reached, the timeout always."""
        now = self.context.clock.now()
        est = self.context.localization.estimate()
        if self._last_t is not None:
            self._odometry = self._odometry + est.c_b_n @ est.velocity_b * (now - self._last_t)
        self._last_t = now
        nose = nose_in_dock(self, est)
        closed = self.context.dock_contact.closed(now)
        # The switch closes only with the nose on the end stop, in the tube: across the axis it
        # is where the tube holds it, whatever the estimate says (with the tags hidden nothing
        # observes absolute depth, and the estimate can be a completion distance off in it),
        # so while the switch is asked and reads closed only the axial distance counts.
        asked = self.get_input("contact_share") > 0.0
        distance = abs(nose[0]) if asked and closed else np.linalg.norm(nose)
        inside = bool(distance <= self._completion)
        self._reached = self._reached or inside
        window = self.get_input("still_time_s")
        if not inside:
            self._track.clear()
        else:
            self._track.append((now, self._odometry, closed))
            while now - self._track[0][0] > window + 1e-9:
                self._track.popleft()
            path = np.array([p for _, p, _ in self._track])
            closed_share = np.mean([c for _, _, c in self._track])
            if (
                now - self._track[0][0] >= window - 1e-9
                # at most, so that a window of 0 (one position, no span) completes at once
                and np.linalg.norm(np.ptp(path, axis=0)) <= self.get_input("still_speed") * window
                and closed_share >= self.get_input("contact_share")
            ):
                publish_state(self, DockingState.COMPLETED)
                return Status.SUCCESS
        if not self._reached and self._stuck.stuck(now, speed_into_dock(self, est)):
            return self.fail("stuck")
        if self.timed_out():
            return self.fail("timeout")
        return Status.RUNNING
