"""Decorator nodes of BehaviorTree.CPP 4 and Nav2, each following the C++ source it cites.

Time-based decorators (Timeout, Delay, RateController) read the executive's clock and compare
at tick time: where BT.CPP's timer thread fires between two ticks, we notice at the next tick,
which gives the same statuses at the same ticks, deterministically.
"""

from __future__ import annotations

from collections.abc import Sequence

from icedock.behaviors.node import (
    FAILURE,
    IDLE,
    RUNNING,
    SKIPPED,
    SUCCESS,
    BtNode,
    DecoratorNode,
    Execution,
    NodeArgs,
    NodeKind,
    Status,
    reset,
)
from icedock.behaviors.ports import Bool, Choice, Float, Int, Str, input_port
from icedock.behaviors.registry import register
from icedock.behaviors.script import Script, ScriptRuntimeError, truth


@register
class Inverter(DecoratorNode):
    """Swap the child's SUCCESS and FAILURE; RUNNING and SKIPPED pass through.

    Source: BehaviorTree.CPP src/decorators/inverter_node.cpp.
    """

    def execute(self) -> Execution:
        """Swap a finished child's status, resetting the child for the next tick."""
        yield from self.child.tick()
        status = self.child.result
        if status.completed:
            reset(self.child)
            return FAILURE if status is SUCCESS else SUCCESS
        return status


class _Force(DecoratorNode):
    """ForceSuccess / ForceFailure: a finished child gives ``FORCED``."""

    FORCED: Status

    def execute(self) -> Execution:
        yield from self.child.tick()
        status = self.child.result
        if status.completed:
            reset(self.child)
            return self.FORCED
        return status


@register
class ForceSuccess(_Force):
    """Succeed whenever the child finishes; RUNNING and SKIPPED pass through.

    Source: BehaviorTree.CPP include/behaviortree_cpp/decorators/force_success_node.h.
    """

    FORCED = SUCCESS


@register
class ForceFailure(_Force):
    """Fail whenever the child finishes; RUNNING and SKIPPED pass through.

    Source: BehaviorTree.CPP include/behaviortree_cpp/decorators/force_failure_node.h.
    """

    FORCED = FAILURE


class _Loop(DecoratorNode):
    """Repeat (loops on SUCCESS) and RetryUntilSuccessful (loops on FAILURE).

    As in BT.CPP 4, after a child that finished within one tick the node returns RUNNING and
    wakes the tree up, so reactive conditions above it are re-checked between iterations.
    """

    AGAIN: Status
    LIMIT: str
    REFRESH: bool  # RetryUntilSuccessful re-reads its limit after each attempt; Repeat does not

    def __init__(self, args: NodeArgs, children: Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.count = 0

    def execute(self) -> Execution:
        limit = self.get_input(self.LIMIT)
        loop = self.count < limit or limit == -1
        while loop:
            was_idle = self.child.result is IDLE
            yield from self.child.tick()
            status = self.child.result
            if status is RUNNING:
                return RUNNING
            reset(self.child)
            if status is SKIPPED:  # skip too, keeping the count
                return SKIPPED
            if status is not self.AGAIN:
                self.count = 0
                return status
            self.count += 1
            if self.REFRESH:
                limit = self.get_input(self.LIMIT)
            loop = self.count < limit or limit == -1
            if was_idle and loop:
                self.emit_wake_up()
                return RUNNING
        self.count = 0
        return self.AGAIN

    def halt(self) -> None:
        self.count = 0
        super().halt()


@register
class Repeat(_Loop):
    """Tick the child until it has succeeded num_cycles times (-1: forever); fail as soon as it
    fails.

    Source: BehaviorTree.CPP src/decorators/repeat_node.cpp.
    """

    AGAIN, LIMIT, REFRESH = SUCCESS, "num_cycles", False
    PORTS = (input_port("num_cycles", Int(min=-1), description="successes to repeat; -1 forever"),)


@register
class RetryUntilSuccessful(_Loop):
    """Tick the child until it succeeds, at most num_attempts times (-1: no limit); fail if it
    never does.

    Source: BehaviorTree.CPP src/decorators/retry_node.cpp.
    """

    AGAIN, LIMIT, REFRESH = FAILURE, "num_attempts", True
    PORTS = (input_port("num_attempts", Int(min=-1), description="attempts; -1 without limit"),)


@register
class KeepRunningUntilFailure(DecoratorNode):
    """Return RUNNING while the child succeeds (re-ticking it), FAILURE once it fails.

    Source: BehaviorTree.CPP include/behaviortree_cpp/decorators/keep_running_until_failure_node.h.
    """

    def execute(self) -> Execution:
        """FAILURE when the child fails, else RUNNING; a finished child is reset, so that the next
        tick starts it again."""
        yield from self.child.tick()
        status = self.child.result
        if status.completed:
            reset(self.child)
        return FAILURE if status is FAILURE else RUNNING


class _Timed(DecoratorNode):
    """A decorator with a timer started on its first tick and cleared when it finishes or halts."""

    def __init__(self, args: NodeArgs, children: Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.started = False
        self.start = 0.0

    def start_timer(self) -> None:
        """Start the timer unless it is running."""
        if not self.started:
            self.started = True
            self.start = self.context.clock.now()

    def tick_child(self) -> Execution:
        """Tick the child; a finished child resets it and the timer."""
        yield from self.child.tick()
        status = self.child.result
        if status.completed:
            self.started = False
            reset(self.child)
        return status

    def halt(self) -> None:
        self.started = False
        super().halt()


@register
class Timeout(_Timed):
    """Halt the child and fail if it is still RUNNING msec after this node started it (0: never).

    Source: BehaviorTree.CPP src/decorators/timeout_node.cpp.
    """

    PORTS = (input_port("msec", Int(min=0), unit="ms", description="time allowed to the child"),)

    def execute(self) -> Execution:
        """FAILURE, halting the child, once msec have passed since this node started it (msec 0:
        never); until then the child's status."""
        msec = self.get_input("msec")
        if (
            self.started and msec > 0 and self.waited(self.start, msec)
        ):  # the timer fired since the last tick
            self.started = False
            reset(self.child)
            return FAILURE
        self.start_timer()
        return (yield from self.tick_child())


@register
class Delay(_Timed):
    """Return RUNNING for delay_msec, then tick the child (and pass its status through).

    Source: BehaviorTree.CPP src/decorators/delay_node.cpp.
    """

    PORTS = (
        input_port(
            "delay_msec", Int(min=0), unit="ms", description="wait before ticking the child"
        ),
    )

    def execute(self) -> Execution:
        """RUNNING until delay_msec have passed since the first tick, then the child's status; the
        delay starts over once the child finishes."""
        self.start_timer()
        if not self.waited(self.start, self.get_input("delay_msec")):
            return RUNNING
        return (yield from self.tick_child())


@register
class RunOnce(DecoratorNode):
    """Tick the child until it finishes once; afterwards be SKIPPED (then_skip) or repeat its
    status.

    Source: BehaviorTree.CPP include/behaviortree_cpp/decorators/run_once_node.h.
    """

    PORTS = (
        input_port(
            "then_skip",
            Bool(),
            default=True,
            description="after the first run: true, SKIPPED; false, the child's status",
        ),
    )

    def __init__(self, args: NodeArgs, children: Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.done: Status | None = None

    def execute(self) -> Execution:
        """The child's status until it first finishes; from then on SKIPPED (then_skip) or that
        status, without ticking the child again."""
        skip = self.get_input("then_skip")
        if self.done is not None:
            return SKIPPED if skip else self.done
        yield from self.child.tick()
        status = self.child.result
        if status.completed:
            self.done = status
            reset(self.child)
        return status


@register
class Precondition(DecoratorNode):
    """Tick the child only if the condition `if` holds when it starts; otherwise return `else`.

    The condition is not re-checked while the child runs.  Halting forgets that the child was
    running (BT.CPP keeps it, so a halted child would resume unchecked).  A script error while
    running fails the node.
    Source: BehaviorTree.CPP include/behaviortree_cpp/decorators/script_precondition.h.
    """

    PORTS = (
        input_port("if", Script(), description="the condition, a script"),
        input_port(
            "else",
            Choice(("FAILURE", "SUCCESS", "SKIPPED", "RUNNING")),
            default="FAILURE",
            description="status when the condition is false",
        ),
    )

    def __init__(self, args: NodeArgs, children: Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.running = False

    def execute(self) -> Execution:
        """Check ``if`` only when the child is not running: false returns ``else`` without ticking
        the child, a script error fails."""
        if not self.running:
            try:
                self.running = truth(self.evaluate("if"))
            except ScriptRuntimeError as exc:
                return self.fault(f"parameter 'if': {exc}")
            if not self.running:
                return Status(self.get_input("else"))
        yield from self.child.tick()
        status = self.child.result
        if status.completed:
            reset(self.child)
            self.running = False
        return status

    def halt(self) -> None:
        """Forget that the child was running, so that the next tick checks the condition again."""
        self.running = False
        super().halt()


@register
class RateController(DecoratorNode):
    """Tick the child at most hz times a second (and every tick while it runs); RUNNING in between.

    Source: Nav2 nav2_behavior_tree/plugins/decorator/rate_controller.cpp.
    """

    PORTS = (
        input_port(
            "hz", Float(min=0.001), default=10.0, unit="Hz", description="ticking rate of the child"
        ),
    )

    def __init__(self, args: NodeArgs, children: Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.start = 0.0
        self.first = False

    def execute(self) -> Execution:
        """Tick the child on the first tick, while it runs, and again once 1/hz has passed since the
        start or the last success; RUNNING in between."""
        now = self.context.clock.now()
        if self.result is IDLE:
            self.start, self.first = now, True
        if (
            self.first
            or self.child.result is RUNNING
            or self.waited(self.start, 1000.0 / self.get_input("hz"))
        ):
            self.first = False
            yield from self.child.tick()
            status = self.child.result
            if status is RUNNING:
                return RUNNING
            reset(self.child)
            if status is SUCCESS:
                self.start = now
                return SUCCESS
            return FAILURE
        return RUNNING


@register
class SubTree(DecoratorNode):
    """Run the tree `id` with its own blackboard; other parameters remap its entries ("{key}") or
    set them (literals).

    With _autoremap every entry not remapped explicitly is shared with the parent.
    Source: BehaviorTree.CPP src/decorators/subtree_node.cpp.
    """

    KIND = NodeKind.SUBTREE
    CHILDREN = (0, 0)  # in the mission; the executive gives it the referenced tree's root
    PORTS = (
        input_port("id", Str(), description="the tree to run"),
        input_port(
            "_autoremap", Bool(), default=False, description="share every entry with the parent"
        ),
    )

    def execute(self) -> Execution:
        """The referenced tree's status; a finished tree is reset, to run afresh next tick."""
        yield from self.child.tick()
        status = self.child.result
        if status.completed:
            reset(self.child)
        return status
