"""Leaf nodes of BehaviorTree.CPP 4's library; icedock's own leaves register the same way."""

from __future__ import annotations

from icedock.behaviors import script
from icedock.behaviors.node import ActionNode, ConditionNode, Status
from icedock.behaviors.ports import ANY, Int, input_port, output_port
from icedock.behaviors.registry import register


class _Constant(ActionNode):
    RESULT: Status

    def on_start(self) -> Status:
        return self.RESULT


@register
class AlwaysSuccess(_Constant):
    """Succeed.

    Source: BehaviorTree.CPP include/behaviortree_cpp/actions/always_success_node.h.
    """

    RESULT = Status.SUCCESS


@register
class AlwaysFailure(_Constant):
    """Fail.

    Source: BehaviorTree.CPP include/behaviortree_cpp/actions/always_failure_node.h.
    """

    RESULT = Status.FAILURE


@register
class SetBlackboard(ActionNode):
    """Write value (a literal, or another entry "{key}") to the entry output_key, and succeed.

    Source: BehaviorTree.CPP include/behaviortree_cpp/actions/set_blackboard_node.h.
    """

    PORTS = (
        input_port("value", ANY, description="the value, or {key} to copy another entry"),
        output_port("output_key", ANY, description="the entry written"),
    )

    def on_start(self) -> Status:
        """Write value, the literal or the other entry's current value, to output_key."""
        self.set_output("output_key", self.get_input("value"))
        return Status.SUCCESS


@register
class Sleep(ActionNode):
    """Return RUNNING until msec have passed on the executive's clock, then succeed.

    Source: BehaviorTree.CPP src/actions/sleep_node.cpp.
    """

    PORTS = (input_port("msec", Int(min=0), unit="ms", description="how long to sleep"),)

    def on_start(self) -> Status:
        """Start the wait; msec 0 succeeds in this tick."""
        self.start = self.context.clock.now()
        return self.on_running()

    def on_running(self) -> Status:
        """SUCCESS once msec have passed on the executive's clock since the start."""
        return Status.SUCCESS if self.waited(self.start, self.get_input("msec")) else Status.RUNNING


@register
class Script(ActionNode):
    """Run the script code (assignments, several statements separated by ';') and succeed.

    A script error while running (e.g. ``x = 1`` when entry x does not exist) fails the node.
    Source: BehaviorTree.CPP include/behaviortree_cpp/actions/script_node.h.
    """

    PORTS = (input_port("code", script.Script(), description="the script to run"),)

    def on_start(self) -> Status:
        """Run code; a script error fails this node, with the message, rather than the run."""
        try:
            self.evaluate("code")
        except script.ScriptRuntimeError as exc:
            return self.fault(f"parameter 'code': {exc}")
        return Status.SUCCESS


@register
class ScriptCondition(ConditionNode):
    """Succeed if the script code evaluates to true (a non-zero number), fail otherwise.

    Source: BehaviorTree.CPP include/behaviortree_cpp/actions/script_condition.h.
    """

    PORTS = (input_port("code", script.Script(), description="the condition, e.g. battery > 0.3"),)

    def on_start(self) -> Status:
        """SUCCESS if code is true; a script error fails the node too, but is reported as a
        fault."""
        try:
            holds = script.truth(self.evaluate("code"))
        except script.ScriptRuntimeError as exc:
            return self.fault(f"parameter 'code': {exc}")
        return Status.SUCCESS if holds else Status.FAILURE
