"""The docking stages and score checkers against fake services, without a simulator.

The leaves see the same interfaces as on the vehicle — localization's estimate, guidance
commands, the detection and dock-contact feeds, the told dock pose and the vehicle geometry —
here served by a kinematic stand-in that flies straight to each command (and can be held back
to play a vehicle caught on the funnel's arms, or a slow one).
"""

from __future__ import annotations

import numpy as np
import pytest
from cli_runner import icedock
from icedock.behaviors.clock import ManualClock
from icedock.behaviors.docking import DockingPlan, StuckMonitor
from icedock.behaviors.node import Status
from icedock.config import InputError
from icedock.contracts import (
    CameraSample,
    DockContactSample,
    DockPose,
    PoseEstimate,
    TagObservation,
    VehicleGeometry,
    euler_to_matrix,
)
from icedock.missions import load
from icedock.missions.executive import Executive
from icedock.vehicle.feeds import DetectionFeed, DockContactFeed

DOCK = DockPose(np.array([9.0, 0.0, 2.5]), np.pi)  # x axis south: a docked vehicle heads north
BODY = VehicleGeometry(np.array([0.9, 0.0, 0.0]), 0.14)
DT = 0.1  # s, tick period


def frame(t, *ids):
    return CameraSample(
        t, t, tuple(TagObservation(i, np.zeros((4, 2)), np.zeros((4, 3))) for i in ids)
    )


class FakeVehicle:
    """Localization and guidance in one: flies at ``speed`` to the commanded waypoint, or at
    ``push_speed`` along a push; never gets its nose nearer the goal than ``blocked_at``."""

    def __init__(
        self,
        nose_d=(3.2, 0.4, -0.3),
        yaw_offset_deg=8.0,
        speed=0.2,
        push_speed=0.1,
        blocked_at=-np.inf,
    ):
        self.c = euler_to_matrix(0, 0, DOCK.docked_heading + np.deg2rad(yaw_offset_deg))
        self.p = DOCK.to_nav(nose_d) - self.c @ BODY.nose_b
        self.v = np.zeros(3)
        self.speed, self.push_speed, self.blocked_at = speed, push_speed, blocked_at
        self.target, self.pushing, self.commands, self.holds = None, None, [], 0

    def nose_d(self):
        return DOCK.to_dock(self.p + self.c @ BODY.nose_b)

    # localization
    def estimate(self):
        return PoseEstimate(
            0.0, self.p.copy(), self.c.copy(), self.c.T @ self.v, np.zeros(3), np.eye(9)
        )

    # guidance
    def go_to(self, wp):
        if self.target is None or not np.array_equal(wp.position, self.target.position):
            self.commands.append(wp)
        self.target, self.pushing = wp, None

    def push(self, command):
        self.pushing, self.target = command, None

    def hold(self):
        self.holds += 1
        self.target, self.pushing = None, None

    def reached(self):
        return (
            self.target is not None
            and np.linalg.norm(self.p - self.target.position) < self.target.tolerance_position
            and np.linalg.norm(self.v) < 0.05
        )

    def switch_closed(self):
        return bool(self.nose_d()[0] < 0.01)

    def step(self, dt):
        old = self.p.copy()
        if self.target is not None:
            self.c = euler_to_matrix(*self.target.attitude)
            d = self.target.position - self.p
            self.p = self.p + d * min(1.0, self.speed * dt / max(np.linalg.norm(d), 1e-9))
        elif self.pushing is not None:
            self.p = self.p + self.push_speed * dt * self.pushing.direction
        nose = self.nose_d()
        if nose[0] < self.blocked_at:
            self.p = self.p + DOCK.c_d_n @ [self.blocked_at - nose[0], 0, 0]
        if nose[0] < 0.0:  # the end stop
            self.p = self.p + DOCK.c_d_n @ [-nose[0], 0, 0]
        self.v = (self.p - old) / dt


class World:
    """A mission executed against the fake vehicle, a detection feed (the centre tag in view
    while the nose is 0.5-6 m out, unless hidden) and a dock-contact feed."""

    def __init__(self, tmp_path, tree: str, vehicle=None, blackboard=None):
        path = tmp_path / "m.yaml"
        path.write_text(
            "main: M\ntrees:\n  M:\n"
            + "".join(f"    {line}\n" for line in tree.strip().splitlines())
        )
        self.vehicle = vehicle or FakeVehicle()
        self.detections, self.contact, self.clock = (
            DetectionFeed(),
            DockContactFeed(),
            ManualClock(),
        )
        self.tag_hidden = False
        self.ex = Executive(
            load(path, provided=set(blackboard or ())),
            clock=self.clock,
            localization=self.vehicle,
            guidance=self.vehicle,
            dock=DOCK,
            detections=self.detections,
            dock_contact=self.contact,
            body=BODY,
            blackboard=blackboard,
        )
        self.states: list[str] = []

    def board(self, key):
        return self.ex.scope.get(key) if key in self.ex.scope else None

    def tick(self, frames=1):
        for _ in range(frames):
            distance = np.linalg.norm(self.vehicle.nose_d())
            visible = 0.5 < distance < 6.0 and not self.tag_hidden
            self.detections.push(frame(self.clock.now(), *([0] if visible else [])))
        status = self.ex.tick()
        state = self.board("@docking_state")
        if state and (not self.states or self.states[-1] != state):
            self.states.append(state)
        return status

    def run(self, seconds: float, until_done=True) -> Status:
        status = Status.RUNNING
        for _ in range(round(seconds / DT)):
            status = self.tick()
            if until_done and status is not Status.RUNNING:
                return status
            self.vehicle.step(DT)
            self.clock.advance(DT)
            self.contact.push(
                DockContactSample(
                    self.clock.now(), self.clock.now(), closed=self.vehicle.switch_closed()
                )
            )
        return status


DOCKING = """
Sequence:
  - WaitForDockingCommand
  - StartDocking
  - ReactiveSequence:
      - DockingConditions: [MarkerVisibility, Glideslope]
      - DockingInProgress
  - ReactiveSequence:
      - DockingConditions: [MarkerVisibility]
      - FinishDocking
"""


def test_the_paper_stages_dock_and_publish_the_state_machine(tmp_path):
    w = World(tmp_path, DOCKING)
    assert w.run(300.0) is Status.SUCCESS
    assert w.states == ["IN_PROGRESS", "FINISHING", "COMPLETED"]  # as seen between ticks
    assert [s for _, s, _ in w.board("@docking_history")] == [
        "STARTING",
        "IN_PROGRESS",
        "FINISHING",
        "COMPLETED",
    ]  # every change
    assert np.linalg.norm(w.vehicle.nose_d()) < 0.01
    assert w.board("@score_MarkerVisibility") == 1.0 and w.board("@score_Glideslope") == 1.0


def test_a_still_time_of_zero_completes_once_inside(tmp_path):
    """An audit: 0 s is in the port's range, and the vehicle docked, but 'still' (a span under
    still_speed × 0) could never hold: the tree never claimed and timed out."""
    w = World(tmp_path, DOCKING.replace("- FinishDocking", "- FinishDocking: {still_time_s: 0}"))
    assert w.run(300.0) is Status.SUCCESS and w.states[-1] == "COMPLETED"


def test_the_plan_aligns_then_depth_then_lateral_then_steps(tmp_path):
    w = World(tmp_path, "StartDocking: {step_size: 0.3, approach_distance: 3.0}")
    assert w.tick() is Status.SUCCESS
    plan: DockingPlan = w.board("@docking_plan")
    noses = [
        DOCK.to_dock(wp.position + euler_to_matrix(*wp.attitude) @ BODY.nose_b)
        for wp in plan.waypoints
    ]
    start = w.vehicle.nose_d()
    align, depth, lateral, *steps = noses
    # at the approach distance, keeping the lateral offset and the depth; heading along the axis
    np.testing.assert_allclose(align[:2], [3.0, start[1]], atol=1e-9)
    assert plan.waypoints[0].position[2] == pytest.approx(w.vehicle.p[2])
    np.testing.assert_allclose(depth, [3.0, start[1], 0.0], atol=1e-9)  # then the dock's depth
    np.testing.assert_allclose(lateral, [3.0, 0.0, 0.0], atol=1e-9)  # then onto the axis
    np.testing.assert_allclose(
        [s[0] for s in steps], np.arange(2.7, -0.01, -0.3), atol=1e-9
    )  # 0.3 m steps to the goal
    assert all(np.allclose(s[1:], 0.0) for s in steps)
    assert all(wp.attitude[2] == pytest.approx(DOCK.docked_heading) for wp in plan.waypoints)
    assert plan.first_step == 3


def test_a_vehicle_caught_on_the_arms_is_stuck_within_stuck_time(tmp_path):
    w = World(tmp_path, DOCKING, FakeVehicle(blocked_at=2.0))
    assert w.run(400.0) is Status.FAILURE
    assert w.board("@docking_state") == "ERROR" and w.board("@docking_error") == "stuck"
    assert w.vehicle.target is None and w.vehicle.pushing is None  # left holding its pose
    assert w.states == ["IN_PROGRESS", "ERROR"]  # never claimed


def test_stuck_is_detected_stuck_time_after_progress_stops(tmp_path):
    w = World(
        tmp_path,
        DOCKING.replace("StartDocking", "StartDocking: {stuck_time_s: 6.0}"),
        FakeVehicle(blocked_at=2.0),
    )
    t_blocked = None
    for _ in range(4000):
        status = w.tick()
        if status is not Status.RUNNING:
            break
        if t_blocked is None and w.vehicle.nose_d()[0] <= 2.0 + 0.05:
            t_blocked = w.clock.now()
        w.vehicle.step(DT)
        w.clock.advance(DT)
    assert w.board("@docking_error") == "stuck"
    assert 6.0 - 1e-6 <= w.clock.now() - t_blocked <= 6.0 + 2.0


@pytest.mark.parametrize("creep_m", np.arange(0.005, 0.15, 0.005).round(3))
def test_a_vehicle_creeping_onto_a_snag_is_stuck_within_stuck_time_of_standing_still(creep_m):
    """As in an audit's snag run: 0.1 m/s into the dock, then held by friction, the last
    ``creep_m`` crept at an ever slower speed (the remaining distance decaying with a 2 s time
    constant).  Counted from the last whole 5 cm gained, the report came 13.8 s after the
    vehicle stood still with 10 s asked; the issue allows stuck_time_s + 2 s, whatever the
    creep."""
    dt, tau = 0.1, 2.0
    monitor, t, stuck_at, still_at = StuckMonitor(10.0, 0.05), 0.0, None, None
    while stuck_at is None and t < 60.0:
        speed = 0.1 if t < 3.0 else creep_m / tau * np.exp(-(t - 3.0) / tau)
        if still_at is None and speed < 0.05 / 10.0:  # slower than a slow vehicle may be
            still_at = t
        if monitor.stuck(t, speed):
            stuck_at = t
        t = round(t + dt, 9)
    assert stuck_at is not None and still_at is not None
    assert still_at <= stuck_at <= still_at + 10.0 + 2.0


def test_a_slow_vehicle_is_not_stuck(tmp_path):
    # 8 mm/s: above progress_m / stuck_time_s = 5 mm/s, far below the 0.15 m/s the plan asks for
    tree = DOCKING.replace("StartDocking", "StartDocking: {approach_distance: 1.4}")
    w = World(tmp_path, tree, FakeVehicle(speed=0.008, nose_d=(1.4, 0.0, 0.0), yaw_offset_deg=0.0))
    assert w.run(400.0) is Status.SUCCESS
    assert w.states[-1] == "COMPLETED"


def test_stuck_while_finishing_is_detected(tmp_path):
    w = World(tmp_path, DOCKING, FakeVehicle(blocked_at=0.4))
    assert w.run(400.0) is Status.FAILURE
    assert w.states[-2:] == ["FINISHING", "ERROR"] and w.board("@docking_error") == "stuck"


class RockingVehicle(FakeVehicle):
    """Arrives hard: for ``rock_s`` after reaching the end stop it rocks sideways by ±10 mm at
    1 Hz with the switch open most of the time (as a 500-sequence campaign's one false claim
    did), then rests pressed on the stop, the switch closed."""

    def __init__(self, rock_s=6.0, **kw):
        super().__init__(**kw)
        self.rock_s, self.t, self.arrived = rock_s, 0.0, None

    def rocking(self):
        return self.arrived is not None and self.t - self.arrived < self.rock_s

    def switch_closed(self):
        return super().switch_closed() and not self.rocking()

    def step(self, dt):
        super().step(dt)
        self.t += dt
        if self.arrived is None and self.nose_d()[0] <= 0.0:
            self.arrived = self.t
        if self.rocking():
            y = 0.01 * np.sin(2 * np.pi * (self.t - self.arrived))
            self.p = DOCK.to_nav([0.0, y, 0.0]) - self.c @ BODY.nose_b


@pytest.mark.parametrize("share", [0.0, 0.8])
def test_completion_asks_the_end_stop_switch_to_confirm(tmp_path, share):
    # the rocking spans 20 mm, inside the still window's 0.02 m/s x 3 s: only the switch tells
    w = World(
        tmp_path,
        DOCKING.replace("- FinishDocking", f"- FinishDocking: {{contact_share: {share}}}"),
        RockingVehicle(nose_d=(1.0, 0.0, 0.0), yaw_offset_deg=0.0),
    )
    assert w.run(300.0) is Status.SUCCESS and w.states[-1] == "COMPLETED"
    settled = w.vehicle.arrived + w.vehicle.rock_s
    if share == 0.0:
        assert w.clock.now() < settled  # the paper's "still" claims while it rocks
    else:  # closed in 80 % of a 3 s window: 2.4 s after settling, to a tick
        assert settled + 0.8 * 3.0 - DT <= w.clock.now() <= settled + 0.8 * 3.0 + 2 * DT


class DepthBlindVehicle(FakeVehicle):
    """Pressed on the end stop, its estimated depth is 0.12 m shallow, beyond the 0.1 m
    completion distance (as with every tag hidden, where nothing observes absolute depth)."""

    def estimate(self):
        est = super().estimate()
        if not self.switch_closed():
            return est
        shallow = est.position + np.array([0.0, 0.0, -0.12])
        return PoseEstimate(
            est.t, shallow, est.c_b_n, est.velocity_b, est.angular_rate_b, est.covariance
        )


@pytest.mark.parametrize("share", [0.0, 0.8])
def test_a_closed_switch_leaves_the_cross_axis_to_the_tube(tmp_path, share):
    """Asked and closed, the switch puts the nose on the stop: only the axial distance counts,
    and the estimate's depth error no longer keeps the claim away.  Not asked, the 3-D region
    holds, the nose never reaches it on the estimate, and the docking ends without a claim."""
    w = World(
        tmp_path,
        DOCKING.replace("- FinishDocking", f"- FinishDocking: {{contact_share: {share}}}"),
        DepthBlindVehicle(nose_d=(1.0, 0.0, 0.0), yaw_offset_deg=0.0),
    )
    status = w.run(300.0)
    if share == 0.0:
        assert status is Status.FAILURE and w.states[-2:] == ["FINISHING", "ERROR"]
    else:
        assert status is Status.SUCCESS and w.states[-1] == "COMPLETED"


def test_marker_decay_counts_frames_not_ticks(tmp_path):
    w = World(
        tmp_path,
        "DockingConditions: {threshold: 0.0, children: [MarkerVisibility]}",
        FakeVehicle(nose_d=(3.0, 0.0, 0.0)),
    )
    w.tick()
    assert w.board("@score_MarkerVisibility") == 1.0
    w.tag_hidden = True
    w.tick(frames=3)  # three frames without the tag since the last tick
    assert w.board("@score_MarkerVisibility") == pytest.approx(0.7)
    w.tick(frames=0)
    w.tick(frames=0)  # ticks without new frames take nothing off
    assert w.board("@score_MarkerVisibility") == pytest.approx(0.7)
    w.tick(frames=10)
    assert w.board("@score_MarkerVisibility") == 0.0  # floored
    w.tag_hidden = False
    w.tick()
    assert w.board("@score_MarkerVisibility") == 1.0  # in the newest frame


def test_marker_absence_inside_the_blind_range_does_not_count(tmp_path):
    w = World(
        tmp_path,
        "DockingConditions: {threshold: 0.0, children: [MarkerVisibility]}",
        FakeVehicle(nose_d=(0.3, 0.0, 0.0)),
    )
    w.tag_hidden = True
    w.tick(frames=5)
    assert w.board("@score_MarkerVisibility") == 1.0


def test_in_turbid_water_the_tag_must_be_in_view_by_the_acquire_range(tmp_path):
    """``acquire_range_m``: further out, frames without the tag do not count, seen before or
    not (it flickers at the edge of the visibility); inside, the paper's decay holds."""
    checker = "{MarkerVisibility: {acquire_range_m: 2.5}}"
    conditions = f"DockingConditions: {{threshold: 0.0, children: [{checker}]}}"
    (tmp_path / "far").mkdir(), (tmp_path / "near").mkdir()
    far = World(tmp_path / "far", conditions, FakeVehicle(nose_d=(3.0, 0.0, 0.0)))
    far.tag_hidden = True
    far.tick(frames=5)
    far.tag_hidden = False
    far.tick()
    far.tag_hidden = True
    far.tick(frames=3)
    assert far.board("@score_MarkerVisibility") == 1.0
    near = World(tmp_path / "near", conditions, FakeVehicle(nose_d=(2.0, 0.0, 0.0)))
    near.tag_hidden = True
    near.tick()  # a stage's first tick judges the newest frame alone
    near.tick(frames=2)
    assert near.board("@score_MarkerVisibility") == pytest.approx(0.7)


@pytest.mark.parametrize(
    "params, scores, holds",
    [
        ("", (1.0, 1.0), True),  # the paper's default: all 1.0
        ("", (1.0, 0.99), False),
        # the reason shows 0.99, rounded down: "all must be 1.0" failed on "a=1.00" (an audit)
        ("", (0.999, 1.0), False),
        ("threshold: 1.5, mode: sum,", (1.0, 0.6), True),
        ("threshold: 1.5, mode: sum,", (0.8, 0.6), False),
        ("threshold: 0.8, mode: probability,", (1.0, 0.6), True),
        ("threshold: 0.8, mode: probability,", (1.0, 0.5), False),
        # at the threshold, which floating point puts a hair below: 0.7 + 0.1 = 0.7999999999999999
        ("threshold: 0.8, mode: sum,", (0.7, 0.1), True),
        ("threshold: 0.4, mode: probability,", (0.7, 0.1), True),
    ],
)
def test_threshold_modes(tmp_path, params, scores, holds):
    tree = (
        f"DockingConditions: {{{params} children: "
        '[{ProbabilityScore: {score: "{p}", name: a}}, '
        '{ProbabilityScore: {score: "{q}", name: b}}]}'
    )
    w = World(tmp_path, tree, blackboard={"p": scores[0], "q": scores[1]})
    assert w.tick() is (Status.SUCCESS if holds else Status.FAILURE)
    assert w.board("@score_a") == scores[0] and w.board("@score_b") == scores[1]
    if not holds:
        assert w.board("@docking_state") == "ERROR"
        shown = [f"{int(x * 100) / 100:.2f}" for x in scores]
        assert w.board("@docking_error") == f"score:a={shown[0]},b={shown[1]}"


@pytest.mark.parametrize("params", ["", "threshold: 0.6, mode: probability,"])
def test_checkers_of_one_name_each_count(tmp_path, params):
    """An audit: two unnamed checkers of one type (two MarkerVisibility of other tags) were
    one score, the last one's, so a 0.0 was hidden behind a 1.0."""
    tree = (
        f"DockingConditions: {{{params} children: "
        '[{ProbabilityScore: {score: "{p}"}}, {ProbabilityScore: {score: "{q}"}}]}'
    )
    w = World(tmp_path, tree, blackboard={"p": 0.0, "q": 1.0})
    assert w.tick() is Status.FAILURE  # all 1.0, or a mean of 0.5 < 0.6
    assert w.board("@docking_error") == "score:ProbabilityScore=0.00,ProbabilityScore=1.00"


def test_the_tree_may_read_the_docking_stage_and_scores_the_nodes_publish(tmp_path):
    """An audit: reading score_MarkerVisibility (published, as issue 12 says, for the tree) or
    docking_state was refused as 'never written'.  A checker renamed publishes its own name's."""
    path = tmp_path / "reads.yaml"
    path.write_text(
        "main: T\ntrees:\n  T:\n    Sequence:\n      - StartDocking\n"
        "      - DockingConditions: [MarkerVisibility, {Glideslope: {name: cone}}]\n"
        "      - ScriptCondition:\n"
        "          code: \"docking_state == 'IN_PROGRESS' && @docking_error == ''\"\n"
        '      - ScriptCondition: {code: "score_MarkerVisibility + @score_cone >= 2"}\n'
        "      - ScriptCondition: {code: \"docking_plan != 0 && docking_conditions != ''\"}\n"
    )
    load(path)
    path.write_text(path.read_text().replace("@score_cone", "@score_Glideslope"))
    with pytest.raises(InputError, match="blackboard entry 'score_Glideslope' is never written"):
        load(path)


def test_glideslope_is_the_cone_in_front_of_the_dock(tmp_path):
    for nose, inside in [
        ((3.0, 0.0, 0.0), True),
        ((3.0, 0.6, 0.0), True),
        ((3.0, 0.8, 0.0), False),
        ((3.0, 0.0, -0.8), False),
        ((9.0, 0.0, 0.0), False),
        ((0.1, 0.1, 0.0), True),
        ((-0.6, 0.0, 0.0), False),
    ]:
        w = World(
            tmp_path,
            "DockingConditions: {threshold: 0.0, children: [Glideslope]}",
            FakeVehicle(nose_d=nose, yaw_offset_deg=0.0),
        )
        w.tick()
        # half-angle 12 deg from an apex 0.5 m behind the goal: 0.74 m of radius at 3 m out
        assert w.board("@score_Glideslope") == (1.0 if inside else 0.0), nose


def test_dock_contact_reads_the_switch_and_a_silent_link_is_open(tmp_path):
    w = World(tmp_path, "DockingConditions: {threshold: 0.0, children: [DockContact]}")
    w.contact.push(DockContactSample(0.0, 0.2, closed=True))
    w.tick()
    assert w.board("@score_DockContact") == 1.0
    w.clock.advance(1.5)  # no report for longer than the feed's 1 s
    w.tick()
    assert w.board("@score_DockContact") == 0.0


def test_halting_mid_stage_holds_the_vehicle(tmp_path):
    tree = """
ReactiveSequence:
  - ScriptCondition: {code: "go == true"}
  - Sequence: [StartDocking, DockingInProgress]
"""
    w = World(tmp_path, tree, blackboard={"go": True})
    for _ in range(30):
        assert w.tick() is Status.RUNNING
        w.vehicle.step(DT)
        w.clock.advance(DT)
    holds = w.vehicle.holds
    w.ex.scope.set("go", False)
    assert w.tick() is Status.FAILURE
    assert w.vehicle.holds == holds + 1 and w.vehicle.target is None
    # the attempt ends there, saying why (an audit found it IN_PROGRESS to the run's end)
    assert (w.board("@docking_state"), w.board("@docking_error")) == ("ERROR", "halted")


def test_a_stage_halted_by_a_failed_condition_keeps_the_conditions_reason(tmp_path):
    tree = """
Sequence:
  - StartDocking
  - ReactiveSequence:
      - DockingConditions: [MarkerVisibility]
      - DockingInProgress
"""
    w = World(tmp_path, tree)
    for _ in range(30):
        if w.tick() is not Status.RUNNING:
            break
        w.vehicle.step(DT)
        w.clock.advance(DT)
    w.tag_hidden = True
    for _ in range(50):
        if w.tick() is Status.FAILURE:
            break
        w.vehicle.step(DT)
        w.clock.advance(DT)
    assert w.board("@docking_state") == "ERROR"
    assert w.board("@docking_error").startswith("score:MarkerVisibility=")


def test_wait_for_docking_command(tmp_path):
    w = World(tmp_path, "Sequence: [WaitForDockingCommand, AlwaysSuccess]")
    assert w.tick() is Status.SUCCESS  # no command entry: go
    w = World(
        tmp_path,
        "Sequence: [WaitForDockingCommand, AlwaysSuccess]",
        blackboard={"dock_command": False},
    )
    assert w.tick() is Status.RUNNING and w.board("@docking_state") == "WAIT_FOR_COMMAND"
    w.ex.scope.set("dock_command", True)
    assert w.tick() is Status.SUCCESS
    # the default written out (as Groot2 saves every port), or another entry nobody writes:
    # valid, and go (an audit found both refused as 'never written')
    for key in ("dock_command", "go"):
        w = World(
            tmp_path,
            f'Sequence: [{{WaitForDockingCommand: {{command: "{{{key}}}"}}}}, AlwaysSuccess]',
        )
        assert w.tick() is Status.SUCCESS


def test_a_docking_command_that_is_no_boolean_is_an_error_not_a_wait(tmp_path):
    """An audit: 'maybe' as the command validated and then waited for ever, with no message."""
    with pytest.raises(InputError, match="parameter 'command': expected true or false, got 'mayb"):
        World(tmp_path, "Sequence: [{WaitForDockingCommand: {command: maybe}}, AlwaysSuccess]")
    for value, status in ((1, Status.SUCCESS), (0, Status.RUNNING), ("true", Status.SUCCESS)):
        w = World(
            tmp_path,
            "Sequence: [WaitForDockingCommand, AlwaysSuccess]",
            blackboard={"dock_command": value},
        )
        assert w.tick() is status, value  # as BT.CPP reads a bool entry
    w = World(
        tmp_path,
        "Sequence: [WaitForDockingCommand, AlwaysSuccess]",
        blackboard={"dock_command": "yes"},
    )
    assert w.tick() is Status.FAILURE
    assert "parameter 'command' (from '{dock_command}'): expected true or false, got 'yes'" in (
        w.ex.context.faults[-1].message
    )


def test_docking_conditions_takes_checkers_only(tmp_path):
    with pytest.raises(
        InputError, match=r"m.yaml:\d+:\d+: .*DockingConditions takes score checkers only"
    ):
        World(tmp_path, "DockingConditions: [MarkerVisibility, AlwaysSuccess]")
    # icedock validate says so too, at the child's line, without building the tree
    text = "main: M\ntrees:\n  M:\n    DockingConditions:\n      - MarkerVisibility\n"
    (tmp_path / "v.yaml").write_text(text + "      - AlwaysSuccess\n")
    res = icedock("validate", tmp_path / "v.yaml")
    assert res.returncode == 2
    assert "v.yaml:6:9: trees.M/DockingConditions[1]/AlwaysSuccess: DockingConditions takes" in (
        res.stderr
    )
    (tmp_path / "v.yaml").write_text(text + "      - Glideslope\n")
    assert icedock("validate", tmp_path / "v.yaml").returncode == 0


@pytest.mark.parametrize(
    "node, message",
    [
        (
            "FinishDocking: {still_time_s: 500, timeout_s: 60}",
            "parameter 'still_time_s': 500 s is not less than timeout_s (60 s)",
        ),
        # against the port's default timeout, 180 s
        ("FinishDocking: {still_time_s: 200}", "is not less than timeout_s (180 s)"),
        (
            "StartDocking: {completion_distance: 2.0}",
            "parameter 'completion_distance': 2 m is not less than finish_distance (1.6 m)",
        ),
        (
            "DockingConditions: {mode: probability, children: [Glideslope]}",
            "parameter 'mode' combines the scores for 'threshold', which is not given",
        ),
    ],
    ids=["still_beyond_timeout", "still_beyond_default_timeout", "completion_past_finish", "mode"],
)
def test_docking_parameters_that_could_never_work_are_refused_before_the_run(
    tmp_path, node, message
):
    """An audit: they validated, and the stage could never complete (or the mode did nothing);
    DockingConditions already refused a threshold it could never reach.  A bound value
    (``{t}``) is judged when read."""
    path = tmp_path / "m.yaml"
    path.write_text(f"main: M\ntrees:\n  M:\n    Sequence:\n      - {node}\n")
    res = icedock("validate", path)
    assert res.returncode == 2 and f"{path}:5:9: trees.M/Sequence[0]/" in res.stderr
    assert message in res.stderr
    bound = "Sequence:\n      - SetBlackboard: {value: 500, output_key: t}\n"
    path.write_text(
        f"main: M\ntrees:\n  M:\n    {bound}      - FinishDocking: {{still_time_s: '{{t}}'}}\n"
    )
    assert "still_time_s" not in icedock("validate", path).stderr


@pytest.mark.parametrize("stage", ["DockingInProgress", "FinishDocking"])
def test_a_tree_whose_stages_have_no_startdocking_is_bad_input(tmp_path, stage):
    """Found by an audit: it validated, then every run ended in an internal error."""
    mission = tmp_path / "m.yaml"
    mission.write_text(f"main: M\ntrees:\n  M:\n    Sequence:\n      - {stage}: {{}}\n")
    res = icedock("validate", mission)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{mission}:5:9: trees.M/Sequence[0]/{stage}: it needs StartDocking to run" in res.stderr


def test_a_stage_ticked_before_startdocking_fails_saying_so(tmp_path):
    """StartDocking in the tree, but after the stage: the plan is missing when it is needed."""
    w = World(tmp_path, "Sequence:\n  - DockingInProgress: {}\n  - StartDocking: {}")
    assert w.tick() is Status.FAILURE
    assert "no docking plan: run StartDocking first" in str(w.ex.faults[-1])


def test_a_marker_the_told_dock_does_not_carry_is_refused_when_the_run_is_built(tmp_path):
    """An audit: tag_id 300 validated, and the docking then aborted on its marker score."""
    path = tmp_path / "m.yaml"
    text = "main: M\nscenario: basin:front\ntrees:\n  M:\n    Sequence:\n      - StartDocking\n"
    conditions = "      - DockingConditions: [{MarkerVisibility: {tag_id: %d}}, Glideslope]\n"
    path.write_text(text + conditions % 3)
    assert icedock("run", path, "--dry-run").returncode == 0
    path.write_text(text + conditions % 300)
    res = icedock("run", path, "--dry-run")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{path}:7:" in res.stderr and "has no tag 300 (its tags: 0, 1, 2, 3, 4, 5, 6)" in (
        res.stderr
    )


def test_a_docking_command_the_caller_writes_must_be_passed_to_the_subtree(tmp_path):
    """An audit: the caller wrote dock_command := false and called a subtree of
    WaitForDockingCommand without passing it; the subtree's own blackboard has none, which
    means go, and the vehicle docked uncommanded.  An error at the leaf; passed, it waits."""
    head = "main: T\ntrees:\n  T:\n    Sequence:\n      - Script: {code: 'dock_command := false'}\n"
    path = tmp_path / "m.yaml"
    path.write_text(head + "      - SubTree: {id: D}\n  D:\n    WaitForDockingCommand\n")
    res = icedock("validate", path)
    assert res.returncode == 2
    assert (
        f"{path}:8:5: trees.D/WaitForDockingCommand: parameter 'command' (its default,"
        " {dock_command}): entry 'dock_command' is written by the tree that calls this one"
    ) in res.stderr
    for call in ("{id: D, dock_command: '{dock_command}'}", "{id: D, _autoremap: true}"):
        path.write_text(head + f"      - SubTree: {call}\n  D:\n    WaitForDockingCommand\n")
        res = icedock("tick", path, "--max-ticks", "3")
        assert res.returncode == 1 and 'docking_state: "WAIT_FOR_COMMAND"' in res.stdout, res
