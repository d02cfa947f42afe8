"""Control nodes of BehaviorTree.CPP 4 and Nav2, one class per node, each following its C++ source.

py_trees' own Sequence/Selector/Parallel differ from BT.CPP in ways missions notice (py_trees'
``memory=True`` restarts on every re-entry, there is no SKIPPED, Parallel has no thresholds), so
each node below re-implements the BT.CPP ``tick()`` it cites on py_trees' ``Composite``.
The mirror pairs (Sequence/Fallback, ReactiveSequence/ReactiveFallback) share one implementation
with the roles of SUCCESS and FAILURE swapped; PipelineSequence shares the reactive pair's sweep.
"""

from __future__ import annotations

from collections import abc
from typing import Any, cast

from icedock.behaviors.node import (
    FAILURE,
    IDLE,
    RUNNING,
    SKIPPED,
    SUCCESS,
    BtNode,
    ControlNode,
    Execution,
    LeafNode,
    NodeArgs,
    Status,
    reset,
)
from icedock.behaviors.ports import Int, Scalar, input_port
from icedock.behaviors.registry import register


class _Ordered(ControlNode):
    """Sequence (``BREAK`` = FAILURE) or Fallback (``BREAK`` = SUCCESS) with BT.CPP's memory:
    a RUNNING child is resumed on the next tick without re-ticking the ones before it."""

    BREAK: Status
    CONTINUE: Status

    def __init__(self, args: NodeArgs, children: abc.Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.index = 0
        self.skipped = 0

    def execute(self) -> Execution:
        children = cast("list[BtNode]", self.children)  # see ControlNode
        n = len(children)
        if self.result is IDLE or self.result is SKIPPED:
            self.skipped = 0
        while self.index < n:
            child = children[self.index]
            was_idle = child.result is IDLE
            yield from child.tick()
            status = child.result
            if status is RUNNING:
                return RUNNING
            if status is self.BREAK:
                self.on_break()
                return status
            if status is SKIPPED:
                self.skipped += 1
            self.index += 1
            if status is self.CONTINUE and self.yields_after_success(was_idle):
                return RUNNING
        all_skipped = self.skipped == n
        self.reset_children()
        self.index = self.skipped = 0
        return SKIPPED if all_skipped else self.CONTINUE

    def on_break(self) -> None:
        self.reset_children()
        self.index = 0

    def yields_after_success(self, was_idle: bool) -> bool:
        """BT.CPP 4 hands control back (RUNNING + wake-up) after a synchronous success."""
        return False

    def halt(self) -> None:
        self.index = self.skipped = 0
        super().halt()


@register
class Sequence(_Ordered):
    """Tick children in order while they succeed; fail at the first failure, restarting from the
    first child next time.

    A RUNNING child is resumed without re-ticking the children before it; skipped children
    are ignored and if all were skipped the Sequence is SKIPPED.
    Source: BehaviorTree.CPP src/controls/sequence_node.cpp.
    """

    BREAK, CONTINUE = FAILURE, SUCCESS


@register
class Fallback(_Ordered):
    """Tick children in order until one succeeds; fail if all fail.

    A RUNNING child is resumed without re-ticking the children before it.
    Source: BehaviorTree.CPP src/controls/fallback_node.cpp.
    """

    BREAK, CONTINUE = SUCCESS, FAILURE


@register
class SequenceWithMemory(Sequence):
    """A Sequence that, after a failure, resumes at the failed child instead of the first.

    After a child succeeds synchronously it returns RUNNING and wakes the tree up (BT.CPP 4
    hands control back between children); halting does not rewind it either.
    Source: BehaviorTree.CPP src/controls/sequence_with_memory_node.cpp.
    """

    def on_break(self) -> None:
        """Keep the index, so that the next tick resumes at the failed child; only it and those
        after it are reset."""
        for child in cast("list[BtNode]", self.children)[self.index :]:  # see ControlNode
            reset(child)

    def yields_after_success(self, was_idle: bool) -> bool:
        """RUNNING with a wake-up after a child that started and succeeded within this tick, unless
        it was the last (BT.CPP 4)."""
        if was_idle and self.index < len(self.children):
            self.emit_wake_up()
            return True
        return False

    def halt(self) -> None:
        """Reset the children only: a halted sequence resumes where it was, as in BT.CPP."""
        ControlNode.halt(self)


class _FromFirst(ControlNode):
    """The controls that tick their children in order from the first on every tick
    (ReactiveSequence, ReactiveFallback, PipelineSequence); they differ only in what a RUNNING
    or a SKIPPED child does.

    A ``BREAK`` child ends the tick with its status; past the last child the node gives
    ``CONTINUE``, or SKIPPED if every child was skipped.  Either way the node halts itself: the
    children go back to IDLE and its own state is reset."""

    BREAK: Status
    CONTINUE: Status

    def execute(self) -> Execution:
        children = cast("list[BtNode]", self.children)  # see ControlNode
        all_skipped = True
        for i, child in enumerate(children):
            if not self.keeps(child):
                yield from child.tick()
            status = child.result
            all_skipped = all_skipped and status is SKIPPED
            if status is RUNNING:
                if self.stops_at_running(i):
                    return RUNNING
            elif status is self.BREAK:
                self.halt()
                return status
            elif status is SKIPPED:
                self.on_skipped(child)
        self.halt()
        return SKIPPED if all_skipped else self.CONTINUE

    def stops_at_running(self, index: int) -> bool:
        """Child ``index`` returned RUNNING: whether the tick ends there, returning RUNNING."""
        raise NotImplementedError

    def keeps(self, child: BtNode) -> bool:
        """Whether ``child`` keeps its last status this tick, not ticked (the reactive
        controls tick every child)."""
        return False

    def on_skipped(self, child: BtNode) -> None:
        """``child`` was SKIPPED; the tick goes on with the next one."""


class _Reactive(_FromFirst):
    """ReactiveSequence / ReactiveFallback: every tick starts again from the first child, and a
    child that returns RUNNING halts all the others (so an earlier condition that changes its
    answer halts the running action after it)."""

    def stops_at_running(self, index: int) -> bool:
        for j, other in enumerate(cast("list[BtNode]", self.children)):  # see ControlNode
            if j != index:
                reset(other)
        return True

    def on_skipped(self, child: BtNode) -> None:
        reset(child)  # BT.CPP halts it, so that it can be skipped again


@register
class ReactiveSequence(_Reactive):
    """Tick all children from the first on every tick; fail as soon as one fails, halting a
    running one.

    Source: BehaviorTree.CPP src/controls/reactive_sequence.cpp.
    """

    BREAK, CONTINUE = FAILURE, SUCCESS


@register
class ReactiveFallback(_Reactive):
    """Tick children from the first on every tick until one succeeds, halting a running one.

    Source: BehaviorTree.CPP src/controls/reactive_fallback.cpp.
    """

    BREAK, CONTINUE = SUCCESS, FAILURE


def _threshold(value: int, n: int) -> int:
    """BT.CPP's negative thresholds count from the number of children: -1 means all."""
    return value if value >= 0 else max(n + value + 1, 0)


def _unreachable(
    params: abc.Mapping[str, Any], n_children: int, *thresholds: tuple[str, str]
) -> list[str]:
    """The parallels' ``check_static``: each ``(port, what reaching it does)`` whose literal
    threshold asks for more children than there are."""
    return [
        f"{port}={params[port]} but only {n_children} children: it can never {what}"
        for port, what in thresholds
        if port in params and _threshold(params[port], n_children) > n_children
    ]


@register
class Parallel(ControlNode):
    """Tick all children each tick; succeed when success_count of them succeeded, fail when
    failure_count failed.

    Finished children are not ticked again until the Parallel completes; it completes as
    soon as a threshold is reached (halting the rest), or fails when success is no longer
    reachable.  Skipped children count towards success when success_count is negative.
    Source: BehaviorTree.CPP src/controls/parallel_node.cpp.
    """

    PORTS = (
        input_port(
            "success_count",
            Int(),
            default=-1,
            description="successes needed; -1 means all children",
        ),
        input_port(
            "failure_count",
            Int(),
            default=1,
            description="failures that make it fail; -1 means all",
        ),
    )

    def __init__(self, args: NodeArgs, children: abc.Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.clear()

    def clear(self) -> None:
        """Forget which children finished and the counts, for the next round."""
        self.completed: set[int] = set()
        self.successes = self.failures = 0

    @classmethod
    def check_static(cls, params: abc.Mapping[str, Any], n_children: int) -> list[str]:
        """A threshold above the number of children: the node could never succeed or fail."""
        return _unreachable(
            params, n_children, ("success_count", "succeed"), ("failure_count", "fail")
        )

    def execute(self) -> Execution:
        """Tick the unfinished children, checking after each: success_count successes (with a
        negative one, successes and skips) succeed; failure_count failures, or too few children left
        to succeed, fail."""
        children = cast("list[BtNode]", self.children)  # see ControlNode
        n = len(children)
        success_count, failure_count = (
            self.get_input("success_count"),
            self.get_input("failure_count"),
        )
        need_success, need_failure = _threshold(success_count, n), _threshold(failure_count, n)
        if need_success > n or need_failure > n:
            raise self.error(f"thresholds {success_count}/{failure_count} exceed the {n} children")
        skipped = 0
        for i, child in enumerate(children):
            if i not in self.completed:
                yield from child.tick()
                status = child.result
                if status is SKIPPED:
                    skipped += 1
                elif status is SUCCESS:
                    self.completed.add(i)
                    self.successes += 1
                elif status is FAILURE:
                    self.completed.add(i)
                    self.failures += 1
            if self.successes >= need_success or (
                success_count < 0 and self.successes + skipped >= need_success
            ):
                self.clear()
                self.reset_children()
                return SUCCESS
            if n - self.failures < need_success or self.failures == need_failure:
                self.clear()
                self.reset_children()
                return FAILURE
        return SKIPPED if skipped == n else RUNNING

    def halt(self) -> None:
        """Forget the round so far, then halt the children."""
        self.clear()
        super().halt()


@register
class ParallelAll(ControlNode):
    """Tick all children until every one has finished; fail if at least max_failures of them failed.

    Source: BehaviorTree.CPP src/controls/parallel_all_node.cpp.
    """

    PORTS = (
        input_port(
            "max_failures",
            Int(),
            default=1,
            description="failures that make it fail; -1 means all children",
        ),
    )

    def __init__(self, args: NodeArgs, children: abc.Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.completed: set[int] = set()
        self.failures = 0

    @classmethod
    def check_static(cls, params: abc.Mapping[str, Any], n_children: int) -> list[str]:
        """max_failures above the number of children: the node could never fail."""
        return _unreachable(params, n_children, ("max_failures", "fail"))

    def execute(self) -> Execution:
        """Tick the unfinished children; once each has finished or was skipped, FAILURE if at least
        max_failures failed, else SUCCESS."""
        children = cast("list[BtNode]", self.children)  # see ControlNode
        n = len(children)
        threshold = _threshold(self.get_input("max_failures"), n)
        if threshold > n:
            raise self.error(f"max_failures exceeds the {n} children")
        skipped = 0
        for i, child in enumerate(children):
            if i in self.completed:
                continue
            yield from child.tick()
            status = child.result
            if status is SUCCESS:
                self.completed.add(i)
            elif status is FAILURE:
                self.completed.add(i)
                self.failures += 1
            elif status is SKIPPED:
                skipped += 1
        if skipped == n:
            return SKIPPED
        if skipped + len(self.completed) >= n:
            self.reset_children()
            self.completed.clear()
            status = FAILURE if self.failures >= threshold else SUCCESS
            self.failures = 0
            return status
        return RUNNING

    def halt(self) -> None:
        """Forget the finished children and the failures, then halt the children."""
        self.completed.clear()
        self.failures = 0
        super().halt()


@register
class IfThenElse(ControlNode):
    """If the first child succeeds tick the second, otherwise the third (or fail if there is none).

    The condition is not re-checked while the chosen branch runs.  A skipped condition makes
    the node SKIPPED (BT.CPP raises a logic error there).
    Source: BehaviorTree.CPP src/controls/if_then_else_node.cpp.
    """

    CHILDREN = (2, 3)

    def __init__(self, args: NodeArgs, children: abc.Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.branch = 0

    def execute(self) -> Execution:
        """Tick the condition only while no branch is chosen, then the chosen branch; its status is
        the node's, and when it finishes the choice is forgotten."""
        children = cast("list[BtNode]", self.children)  # see ControlNode
        if self.branch == 0:
            condition = children[0]
            yield from condition.tick()
            status = condition.result
            if status is RUNNING or status is SKIPPED:
                return status
            if status is SUCCESS:
                self.branch = 1
            elif len(children) == 3:
                self.branch = 2
            else:
                return FAILURE
        child = children[self.branch]
        yield from child.tick()
        status = child.result
        if status is RUNNING:
            return RUNNING
        self.reset_children()
        self.branch = 0
        return status

    def halt(self) -> None:
        """Forget the chosen branch, so that the next tick checks the condition again."""
        self.branch = 0
        super().halt()


@register
class WhileDoElse(ControlNode):
    """Re-check the first child every tick: while it succeeds tick the second, otherwise the third.

    Switching branch halts the other one.  Without a third child a failed condition fails.
    A skipped condition makes the node SKIPPED (BT.CPP returns IDLE, an error).
    Source: BehaviorTree.CPP src/controls/while_do_else_node.cpp.
    """

    CHILDREN = (2, 3)

    def execute(self) -> Execution:
        """The condition first on every tick, then its branch; with an else branch, the one not
        taken is halted."""
        children = cast("list[BtNode]", self.children)  # see ControlNode
        condition = children[0]
        yield from condition.tick()
        status = condition.result
        if status is RUNNING or status is SKIPPED:
            return status
        three = len(children) == 3
        if status is SUCCESS or three:
            chosen, other = (1, 2) if status is SUCCESS else (2, 1)
            if three:
                reset(children[other])
            yield from children[chosen].tick()
            status = children[chosen].result
        if status is RUNNING:
            return RUNNING
        self.reset_children()
        return status


_UNSET = object()


def _same(a: Any, b: Any) -> bool:
    """BT.CPP's CheckStringEquality: equal as text, or equal as numbers read from the text (a
    boolean is its text "true"/"false", which is no number: ``case_1: true`` does not match a
    script's ``true``, the integer 1)."""
    ta, tb = _case_text(a), _case_text(b)
    if ta == tb:
        return True
    try:
        return float(ta) == float(tb)
    except ValueError:
        return False


def _case_text(value: Any) -> str:
    return ("true" if value else "false") if isinstance(value, bool) else str(value)


class _Switch(ControlNode):
    """Tick the child whose case_N equals variable, or the last (default) child.

    When the matched case changes, the previously running child is halted; a missing
    blackboard entry selects the default child.
    Source: BehaviorTree.CPP include/behaviortree_cpp/controls/switch_node.h.
    """

    CASES = 0

    def __init__(self, args: NodeArgs, children: abc.Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.running = -1

    def execute(self) -> Execution:
        children = cast("list[BtNode]", self.children)  # see ControlNode
        match = self.CASES
        variable = self.input_or("variable", _UNSET)  # BT.CPP: no variable, the default child
        if variable is not _UNSET:
            for i in range(self.CASES):
                if _same(variable, self.get_input(f"case_{i + 1}")):
                    match = i
                    break
        if self.running != -1 and self.running != match:
            reset(children[self.running])
        child = children[match]
        yield from child.tick()
        status = child.result
        if status is SKIPPED:
            self.running = -1
        elif status is RUNNING:
            self.running = match
        else:
            self.reset_children()
            self.running = -1
        return status

    def halt(self) -> None:
        self.running = -1
        super().halt()


def _make_switch(cases: int) -> type[_Switch]:
    ports = (
        input_port("variable", Scalar(), description="the value to match, usually {key}"),
    ) + tuple(
        input_port(f"case_{i}", Scalar(), description=f"value selecting child {i}")
        for i in range(1, cases + 1)
    )
    # type() makes a subclass of _Switch, which mypy only knows as a ``type``
    cls = cast(
        "type[_Switch]",
        type(
            f"Switch{cases}",
            (_Switch,),
            {
                "CASES": cases,
                "PORTS": ports,
                "CHILDREN": (cases + 1, cases + 1),
                "__doc__": (_Switch.__doc__ or "").replace(
                    "the last (default) child", f"the last (default) child; {cases} cases"
                ),
                "__module__": __name__,
            },
        ),
    )
    return register(cls)


Switch2, Switch3, Switch4, Switch5, Switch6 = (_make_switch(n) for n in range(2, 7))


@register
class RecoveryNode(ControlNode):
    """Tick the first child; if it fails tick the second (the recovery) and, if that
    succeeds, retry the first, up to number_of_retries times.

    A skipped recovery fails the node; a skipped first child skips it.
    Source: Nav2 nav2_behavior_tree/plugins/control/recovery_node.cpp.
    """

    CHILDREN = (2, 2)
    PORTS = (
        input_port("number_of_retries", Int(min=0), default=1, description="recoveries to try"),
    )

    def __init__(self, args: NodeArgs, children: abc.Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.index = self.retries = 0

    def execute(self) -> Execution:
        """Loops within one tick while the children finish at once, as Nav2's does: RUNNING from
        either ends the tick, and the next one resumes there."""
        children = cast("list[BtNode]", self.children)  # see ControlNode
        allowed = self.get_input("number_of_retries")
        while self.index < 2 and self.retries <= allowed:
            child = children[self.index]
            yield from child.tick()
            status = child.result
            if self.index == 0:
                if status is RUNNING:
                    return RUNNING
                if status is FAILURE and self.retries < allowed:
                    reset(child)
                    self.index = 1
                    continue
                self.halt()
                return status
            if status is RUNNING:
                return RUNNING
            if status is SUCCESS:
                reset(child)
                self.retries += 1
                self.index = 0
            elif status is SKIPPED:  # no recovery possible; does not count as a retry
                self.index = 0
                reset(child)
                return FAILURE
            else:
                self.halt()
                return FAILURE
        self.halt()
        return FAILURE

    def halt(self) -> None:
        """Halt the children and start over at the first child, with no retry used."""
        super().halt()
        self.index = self.retries = 0


@register
class PipelineSequence(_FromFirst):
    """Tick children in order every tick, re-ticking the earlier ones while a later one runs.

    Fails, halting all, when any child fails; succeeds when the last succeeds.  An earlier
    child that succeeded is not reset, as in Nav2: a control, a condition or a one-tick
    action runs again, and a stateful action (Sleep, GoToWaypoint) keeps its SUCCESS, as
    BT.CPP's ``StatefulActionNode`` does, so ``[GoToWaypoint A, GoToWaypoint B]`` does not
    command A again while B flies (its post-conditions, unlike BT.CPP's, run once).  Skipped
    children are passed over (Nav2 raises an error for them).
    Source: Nav2 nav2_behavior_tree/plugins/control/pipeline_sequence.cpp.
    """

    BREAK, CONTINUE = FAILURE, SUCCESS

    def __init__(self, args: NodeArgs, children: abc.Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.last = 0  # the furthest child that returned RUNNING

    def stops_at_running(self, index: int) -> bool:
        """An earlier child still RUNNING is ticked past; the tick ends at the furthest one."""
        if index < self.last:
            return False
        self.last = index
        return True

    def keeps(self, child: BtNode) -> bool:
        return child.result is SUCCESS and isinstance(child, LeafNode) and child.stateful()

    def halt(self) -> None:
        """Halt the children and forget how far the pipeline got."""
        super().halt()
        self.last = 0


@register
class RoundRobin(ControlNode):
    """Tick one child at a time, moving to the next on failure (wrapping around); succeed
    when one succeeds, fail when all failed.

    The next tick after a success starts again at the child that succeeded.  Skipped
    children are passed over; if all were skipped the node is SKIPPED.
    Source: Nav2 nav2_behavior_tree/plugins/control/round_robin_node.cpp.
    """

    def __init__(self, args: NodeArgs, children: abc.Sequence[BtNode]) -> None:
        super().__init__(args, children)
        self.index = self.failed = 0

    def execute(self) -> Execution:
        """From the current child on, until one succeeds or runs (resumed there next tick); failures
        count across ticks, so FAILURE once each child has failed in turn."""
        children = cast("list[BtNode]", self.children)  # see ControlNode
        n = len(children)
        skipped = 0
        while self.failed + skipped < n:
            child = children[self.index]
            yield from child.tick()
            status = child.result
            if status is SUCCESS:
                self.failed = 0
                self.reset_children()
                return SUCCESS
            if status is RUNNING:
                return RUNNING
            self.index = (self.index + 1) % n
            if status is FAILURE:
                self.failed += 1
            else:
                skipped += 1
        self.reset_children()
        all_skipped = skipped == n
        self.index = self.failed = 0
        return SKIPPED if all_skipped else FAILURE

    def halt(self) -> None:
        """Halt the children and start again at the first, with no failure counted."""
        super().halt()
        self.index = self.failed = 0
