"""BehaviorTree.CPP 4's node model on top of py_trees behaviours.

Every node is a ``py_trees.behaviour.Behaviour`` (controls are ``Composite``\\ s, decorators
``Decorator``\\ s), so py_trees' iteration, visitors and display work on our trees.  What py_trees
lacks is layered here:

* **Status.**  BT.CPP 4 has IDLE, RUNNING, SUCCESS, FAILURE and SKIPPED; py_trees has no SKIPPED.
  Each node keeps its BT.CPP status in ``result`` and mirrors it into py_trees' ``status``
  (SKIPPED and IDLE show as INVALID).  Controls read ``child.result``, so a skipped child is
  ignored by Sequence/Fallback and a control whose children were all skipped is SKIPPED, as in
  BT.CPP.
* **Ticking.**  ``tick()`` keeps py_trees' generator protocol; a control's ``execute()`` is a
  generator that ``yield from``\\ s its children's ticks and *returns* its status, so each node's
  code reads like the BT.CPP ``tick()`` it mirrors.  :meth:`BtNode.tick` is the one path for
  every node (conditions, logic, settling the status); a leaf's logic is a plain call there,
  not a generator, because leaves are most of the ticks.  The rule for reading a status:
  nodes read ``result`` (BT.CPP's); ``status`` is only py_trees' mirror, for its display and
  visitors.
* **Halting.**  py_trees interrupts with ``stop(INVALID)``; here that is BT.CPP's
  ``haltNode(); resetStatus()``: a RUNNING node is halted (a control halts its children, a leaf
  gets ``on_halted()``), then it goes back to IDLE.  So halting a running subtree calls every
  running node's halt, from the leaves up.
* **Wake-up.**  BT.CPP 4's RetryUntilSuccessful, Repeat and SequenceWithMemory hand control back
  with RUNNING after a child finished synchronously, and ``tickOnce()`` re-ticks from the root at
  once.  Nodes call :meth:`BtNode.emit_wake_up`; the executive re-ticks in the same clock instant.

* **Pre/post conditions.**  Every node takes BT.CPP 4's ``_failureIf``, ``_successIf``,
  ``_skipIf``, ``_while`` (scripts checked before the node's own tick) and ``_onSuccess``,
  ``_onFailure``, ``_post``, ``_onHalted`` (scripts run after it), implemented once here in
  :meth:`BtNode.tick` and :meth:`BtNode.stop` after BT.CPP's ``TreeNode::executeTick``,
  ``checkPreConditions``, ``checkPostConditions`` and ``haltNode`` (src/tree_node.cpp).
  :data:`CONDITIONS` is the one list of their names every format, the validator and the
  schema use.  A script that fails while running (an entry that does not exist...) fails the
  node: the message goes to ``context.faults`` and the node's ``feedback_message``, where BT.CPP
  would throw out of ``tickOnce``.  So does an exception raised by a leaf's own code.

Leaves implement ``on_start`` / ``on_running`` / ``on_halted`` (BT.CPP's StatefulActionNode);
a leaf that only defines ``on_start`` is re-evaluated every tick, like a SyncActionNode.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Collection, Generator, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, TypeAlias, cast

import py_trees
from icedock.behaviors.blackboard import BlackboardError, Scope
from icedock.behaviors.clock import Clock
from icedock.behaviors.ports import Port, PortType, PortValueError, Ref
from icedock.behaviors.script import NO_ENUMS, Program, ScriptRuntimeError, compile_script, truth
from icedock.config import Diagnostic, InputError
from py_trees.common import Status as PyStatus

if TYPE_CHECKING:
    from icedock.behaviors.services import (
        Area,
        Body,
        Detections,
        Dock,
        DockContact,
        Guidance,
        Localization,
    )

# BT.CPP's PreCond and PostCond names (tree_node.h), in its order: the pre-conditions are
# checked in this order, the post-conditions written (XML, canonical form) in it.
PRE_CONDITIONS = ("_failureIf", "_successIf", "_skipIf", "_while")
POST_CONDITIONS = ("_onHalted", "_onFailure", "_onSuccess", "_post")
CONDITIONS = PRE_CONDITIONS + POST_CONDITIONS


class Status(enum.Enum):
    """BehaviorTree.CPP 4's ``NodeStatus``."""

    IDLE = "IDLE"
    RUNNING = "RUNNING"
    SUCCESS = "SUCCESS"
    FAILURE = "FAILURE"
    SKIPPED = "SKIPPED"

    @property
    def completed(self) -> bool:
        """SUCCESS or FAILURE: the node finished (what resets it and runs post-conditions)."""
        return self is Status.SUCCESS or self is Status.FAILURE


# The statuses as bare names, for the controls and decorators: their code then reads like the
# BT.CPP source it follows, and a module global is quicker than ``Status.X`` on every tick.
IDLE, RUNNING, SUCCESS, FAILURE, SKIPPED = (
    Status.IDLE,
    Status.RUNNING,
    Status.SUCCESS,
    Status.FAILURE,
    Status.SKIPPED,
)

_TO_PY = {
    Status.RUNNING: PyStatus.RUNNING,
    Status.SUCCESS: PyStatus.SUCCESS,
    Status.FAILURE: PyStatus.FAILURE,
    Status.SKIPPED: PyStatus.INVALID,
}


def py_trees_status(status: Status) -> PyStatus:
    """py_trees' name for a BT.CPP status (IDLE and SKIPPED have none: INVALID)."""
    return _TO_PY.get(status, PyStatus.INVALID)


class NodeKind(enum.Enum):
    """The node families of BT.CPP's ``<TreeNodesModel>``."""

    ACTION = "Action"
    CONDITION = "Condition"
    CONTROL = "Control"
    DECORATOR = "Decorator"
    SUBTREE = "SubTree"


class MissionError(InputError):
    """A mission fault only visible while running (an entry read before anyone wrote it, a
    tree that never stops waking itself up): reported like bad input, at the node."""


class Context:
    """What every node of a run shares: the clock, and whatever the runtime adds (the
    localization service, the guidance command sink, ...) as keyword arguments."""

    # The services of behaviors.services, for the type checker only: a run sets those it
    # provides (``**services``), and the executive checks that a node's SERVICES are there
    # before anything runs, so leaves use them as plain attributes.  No class attribute is
    # created, so ``getattr(context, name, None)`` still tells a missing service.
    localization: Localization
    guidance: Guidance
    dock: Dock
    detections: Detections
    dock_contact: DockContact
    body: Body
    area: Area

    def __init__(self, clock: Clock, **services: Any):
        self.clock = clock
        self.woken = False
        self.enums: Mapping[str, int] = NO_ENUMS  # the registry's scripting enums
        # script errors and leaf exceptions that failed a node while running
        self.faults: list[Diagnostic] = []
        # called as on_status(node, status) whenever a node's status changes (the runtime's
        # event log)
        self.on_status: Callable[[BtNode, Status], None] | None = None
        self.__dict__.update(services)


@dataclass
class BoundRef:
    """An input bound to a blackboard entry, with the type to convert what is read."""

    key: str
    type: PortType


class Conditions:
    """A node's pre/post-condition scripts, compiled (validation already checked their syntax)."""

    _FORCED = {
        "_failureIf": Status.FAILURE,
        "_successIf": Status.SUCCESS,
        "_skipIf": Status.SKIPPED,
    }

    def __init__(self, scripts: Mapping[str, str]):
        self.pre: list[tuple[str, Program]] = [
            (n, compile_script(scripts[n])) for n in PRE_CONDITIONS if n in scripts
        ]
        self.post: dict[str, Program] = {
            n: compile_script(scripts[n]) for n in POST_CONDITIONS if n in scripts
        }

    def before(self, node: BtNode) -> Status | None:
        """BT.CPP ``checkPreConditions``: a status that replaces the node's tick, or None.

        Starting (IDLE or SKIPPED) the conditions are checked in order: a true ``_failureIf``/
        ``_successIf``/``_skipIf`` gives its status, a false ``_while`` SKIPPED.  While RUNNING
        only ``_while`` is checked: false halts the node and it is SKIPPED."""
        starting = node.result is Status.IDLE or node.result is Status.SKIPPED
        for name, program in self.pre:
            if starting:
                holds = truth(program(node.scope, node.context.enums))
                if holds and name in self._FORCED:
                    return self._FORCED[name]
                if not holds and name == "_while":
                    return Status.SKIPPED
            elif node.result is Status.RUNNING and name == "_while":
                if not truth(program(node.scope, node.context.enums)):
                    node.stop()
                    return Status.SKIPPED
        return None

    def after(self, node: BtNode, status: Status) -> None:
        """BT.CPP ``checkPostConditions``: ``_onSuccess`` or ``_onFailure``, then ``_post``."""
        for name in ("_onSuccess" if status is Status.SUCCESS else "_onFailure", "_post"):
            if name in self.post:
                self.post[name](node.scope, node.context.enums)


@dataclass
class NodeArgs:
    """Everything the executive hands a node at construction."""

    name: str
    context: Context
    scope: Scope
    path: str = ""
    where: tuple[str, int, int] = ("<mission>", 1, 1)  # file, line, column of the node
    inputs: dict[str, Any] = field(default_factory=dict)  # port -> literal value or BoundRef
    outputs: dict[str, Ref] = field(default_factory=dict)  # port -> key it writes
    conditions: Conditions | None = None  # pre/post-condition scripts


# What a node's execute() is: a generator that yields the behaviours ticked (py_trees' tick
# protocol) and returns the node's status.
Execution: TypeAlias = Generator[py_trees.behaviour.Behaviour, None, Status]


class BtNode(py_trees.behaviour.Behaviour):
    """Base of every node; see the module docstring for how it maps onto py_trees."""

    KIND: ClassVar[NodeKind]
    PORTS: ClassVar[tuple[Port, ...]] = ()
    CHILDREN: ClassVar[tuple[int, int | None]] = (0, 0)  # min, max (None: unbounded)
    # context services it uses (behaviors.services), checked at build
    SERVICES: ClassVar[tuple[str, ...]] = ()
    LEAF: ClassVar[bool] = False  # a leaf's logic is a plain call (_step), not a generator
    # root entries ("@key") the node writes whatever its ports say (the docking stage)
    PUBLISHES: ClassVar[tuple[str, ...]] = ()
    # root entries it reads whatever its ports say, each with the node that writes it: the
    # validator refuses a tree where nothing does (a docking stage without StartDocking)
    NEEDS: ClassVar[tuple[tuple[str, str], ...]] = ()

    @classmethod
    def published(cls, name: str) -> set[str]:
        """The root entries a node of this type named ``name`` writes beyond its ports, so that
        the validator knows the tree may read them."""
        return set(cls.PUBLISHES)

    @classmethod
    def child_problem(cls, child: type[BtNode]) -> str | None:
        """Why a node of type ``child`` cannot be this node's child (None: it can); validation
        and the build both ask."""
        return None

    if TYPE_CHECKING:
        # How every node is built: ``model.cls(args, children)`` (the executive, through the
        # registry).  Each family implements it on its own py_trees base (LeafNode,
        # ControlNode, DecoratorNode); declared here so that ``type[BtNode]`` says so.
        def __init__(self, args: NodeArgs, children: Sequence[BtNode] = ()) -> None: ...

    def _bind(self, args: NodeArgs) -> None:
        self.result = Status.IDLE
        self.args = args
        self.context = args.context
        self.scope = args.scope
        self._inputs = args.inputs
        self._outputs = args.outputs
        self._conditions = args.conditions
        # the most frequent tick, a leaf without conditions, bound once: a plain call in tick()
        self._plain_step = self._step if self.LEAF and args.conditions is None else None

    @classmethod
    def check_static(cls, params: Mapping[str, Any], n_children: int) -> list[str]:
        """Problems visible before running, beyond each port's own type (override per node).
        ``params`` holds the literal values, and a port not given its default; blackboard-bound
        ones are left out."""
        return []

    @classmethod
    def check_given(cls, given: Collection[str]) -> list[str]:
        """Problems in which ports are given at all, as a literal or a reference (override for
        ports that stand in for each other, beyond each port's own ``required``)."""
        return []

    # ------------------------------------------------------------------ ports
    def get_input(self, name: str) -> Any:
        """The value of input ``name``: its literal, or its blackboard entry converted to the
        port's type (an unwritten entry or a value the type refuses is a :class:`MissionError`
        at this node)."""
        value = self._inputs[name]
        if value.__class__ is BoundRef:
            try:
                return value.type.coerce(self.scope.get(value.key))
            except BlackboardError as exc:
                raise self.error(f"parameter '{name}': {exc}") from None
            except PortValueError as exc:
                raise self.error(f"parameter '{name}' (from '{{{value.key}}}'): {exc}") from None
        return value

    def input_or(self, name: str, default: Any) -> Any:
        """As :meth:`get_input`, but ``default`` while its blackboard entry is unwritten (a port
        that means this for every entry declares ``unwritten_ok``, for the validator)."""
        value = self._inputs[name]
        if value.__class__ is BoundRef and value.key not in self.scope:
            return default
        return self.get_input(name)

    def set_output(self, name: str, value: Any) -> None:
        """Write ``value`` to the entry output ``name`` is connected to (if it is)."""
        ref = self._outputs.get(name)
        if ref is not None:  # optional outputs may be left unconnected
            self.scope.set(ref.key, value)

    def error(self, message: str) -> MissionError:
        """A :class:`MissionError` at this node's position in the mission, to raise."""
        file, line, column = self.args.where
        return MissionError([Diagnostic(file, line, column, f"{self.args.path}: {message}")])

    def fault(self, message: str) -> Status:
        """Fail because of a script error while running: the message is kept in the run's
        ``context.faults`` (with the node's position) and as the node's feedback message."""
        file, line, column = self.args.where
        self.context.faults.append(Diagnostic(file, line, column, f"{self.args.path}: {message}"))
        self.feedback_message = message
        return Status.FAILURE

    def evaluate(self, port: str) -> Any:
        """Run the script given to input ``port`` in this node's blackboard; returns its value.
        :class:`ScriptRuntimeError` is left to the caller, which decides what failing means."""
        return compile_script(self.get_input(port))(self.scope, self.context.enums)

    # ------------------------------------------------------------------ lifecycle
    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        """py_trees' tick protocol, the one path every node takes: the pre/post conditions if
        the node has any, its logic (:meth:`execute`, or a leaf's :meth:`LeafNode._step`
        called directly: no generator for the most frequent node), then the status settled
        into ``result`` and py_trees' ``status``."""
        step = self._plain_step
        if step is not None:
            result = step()
        elif self._conditions is not None:
            result = yield from self._conditioned(self._conditions)
        else:
            result = yield from self._guarded()
        self._settle(result)
        yield self

    def _guarded(self) -> Execution:
        """:meth:`execute`, a port it cannot read (an entry of the wrong type) failing this node
        as a leaf's would, its children halted, rather than ending the run."""
        try:
            return (yield from self.execute())
        except MissionError as exc:
            self.halt()
            return self.fault(self.fault_text(exc))

    def fault_text(self, exc: MissionError) -> str:
        """A :class:`MissionError` raised at this node (it already says where) as a fault's
        message, without the node's path, which the fault adds again."""
        return "; ".join(d.message.removeprefix(f"{self.args.path}: ") for d in exc.diagnostics)

    def _conditioned(self, conditions: Conditions) -> Execution:
        """BT.CPP ``executeTick``: pre-conditions may replace the tick; a finished status runs
        the post-conditions (also when a pre-condition gave it)."""
        try:
            result = conditions.before(self)
        except ScriptRuntimeError as exc:
            return self.fault(f"pre-condition: {exc}")
        if result is None:
            result = yield from self._guarded()
        if result.completed:
            try:
                conditions.after(self, result)
            except ScriptRuntimeError as exc:
                return self.fault(f"post-condition: {exc}")
        return result

    def execute(self) -> Execution:
        """The node's BT.CPP ``tick()``: ``yield from`` the children's ticks, return the status."""
        raise NotImplementedError

    def _step(self) -> Status:
        """A leaf's logic for one tick (LEAF nodes only; see :class:`LeafNode`)."""
        raise NotImplementedError

    def _settle(self, result: Status) -> None:
        try:
            self.status = _TO_PY[result]
        except KeyError:
            raise TypeError(
                f"{type(self).__name__} returned {result!r}, not RUNNING/SUCCESS/FAILURE/SKIPPED"
            ) from None
        if self.feedback_message and result is not Status.FAILURE:
            # it says why the node last failed: a retry that succeeds leaves no stale reason
            self.feedback_message = ""
        changed = result is not self.result
        self.result = result
        if changed and self.context.on_status is not None:
            self.context.on_status(self, result)

    def stop(self, new_status: PyStatus = PyStatus.INVALID) -> None:
        """BT.CPP's ``haltNode(); resetStatus()``: halt if running, then back to IDLE.

        This is how py_trees stops a behaviour from outside (``stop(INVALID)``: priority
        interrupts, ``remove_child``); our own completion never goes through here.  A halted
        RUNNING node then runs its ``_onHalted`` script (BT.CPP ``haltNode``)."""
        if self.result is Status.RUNNING:
            self.halt()
            on_halted = self._conditions.post.get("_onHalted") if self._conditions else None
            if on_halted is not None:
                try:
                    on_halted(self.scope, self.context.enums)
                except ScriptRuntimeError as exc:
                    self.fault(f"_onHalted: {exc}")
        self.result = Status.IDLE
        self.status = PyStatus.INVALID

    def halt(self) -> None:
        """Stop running: release whatever the node holds (BT.CPP ``halt()``)."""

    def waited(self, since: float, msec: float) -> bool:
        """Whether ``msec`` milliseconds have passed on the executive's clock since ``since``
        (with a nanosecond of slack, so 10 steps of 0.1 s make a second)."""
        return (self.context.clock.now() - since) * 1000.0 >= msec - 1e-6

    def emit_wake_up(self) -> None:
        """Ask the executive to tick again at once (BT.CPP ``emitWakeUpSignal``)."""
        self.context.woken = True

    def update(self) -> PyStatus:
        """Unused: py_trees' abstract hook, which :meth:`execute` replaces."""
        return self.status


def reset(node: BtNode) -> None:
    """BT.CPP's ``haltChild`` / ``resetChild``: halt it if running, then IDLE."""
    if node.result is not Status.IDLE:
        node.stop()


class LeafNode(BtNode):
    """An action or condition: no children."""

    LEAF = True

    def __init__(self, args: NodeArgs, children: Sequence[BtNode] = ()) -> None:
        py_trees.behaviour.Behaviour.__init__(self, args.name)
        self._bind(args)

    def execute(self) -> Execution:
        """The leaf's step as an :data:`Execution`, for :meth:`BtNode.tick`'s path with
        conditions."""
        yield from ()  # makes this a generator
        return self._step()

    def _step(self) -> Status:
        """The leaf's own logic for one tick.  An exception fails the node (kept in
        ``context.faults`` with the node's position), so the tree can still reach its safe
        branch instead of the whole run dying with the vehicle mid-water."""
        try:
            return self.on_running() if self.result is Status.RUNNING else self.on_start()
        except MissionError as exc:  # raised by self.error(): already says where
            return self.fault(self.fault_text(exc))
        except Exception as exc:  # noqa: BLE001 — any leaf bug must fail the leaf, not the run
            return self.fault(f"raised {type(exc).__name__}: {exc}")

    def on_start(self) -> Status:
        """Called on a tick when the node is not RUNNING."""
        raise NotImplementedError

    def on_running(self) -> Status:
        """Called on a tick while the node is RUNNING; by default the same as ``on_start``."""
        return self.on_start()

    @classmethod
    def stateful(cls) -> bool:
        """Whether it runs over ticks, as BT.CPP's ``StatefulActionNode`` (an ``on_running`` of
        its own: Sleep, the guidance and docking leaves), not once per tick as a
        ``SyncActionNode`` or a condition."""
        return cls.on_running is not LeafNode.on_running

    def on_halted(self) -> None:
        """Called when the node is halted while RUNNING."""

    def halt(self) -> None:
        """A halted leaf runs :meth:`on_halted`."""
        self.on_halted()


class ActionNode(LeafNode):
    """A leaf that acts (BT.CPP's ActionNode): commands, blackboard writes, waiting."""

    KIND = NodeKind.ACTION


class ConditionNode(LeafNode):
    """A leaf that checks something (BT.CPP's ConditionNode)."""

    KIND = NodeKind.CONDITION


class ControlNode(BtNode, py_trees.composites.Composite):
    """A node with one or more children, which it ticks in its own order.

    py_trees declares ``children: list[Behaviour]``; here every child is a :class:`BtNode` (the
    executive builds them all), which no override of that (invariant) list type can say, so
    the controls read their children as ``cast("list[BtNode]", self.children)``.
    """

    KIND = NodeKind.CONTROL
    CHILDREN: ClassVar[tuple[int, int | None]] = (1, None)

    def __init__(self, args: NodeArgs, children: Sequence[BtNode]) -> None:
        py_trees.composites.Composite.__init__(self, args.name, list(children))
        self._bind(args)

    def halt(self) -> None:
        """BT.CPP ``ControlNode::halt``: every child back to IDLE, running ones halted first."""
        self.reset_children()

    def reset_children(self) -> None:
        """BT.CPP ``resetChildren``: every child back to IDLE (a RUNNING one is halted first)."""
        for child in cast("list[BtNode]", self.children):
            if child.result is not Status.IDLE:
                child.stop()


class DecoratorNode(BtNode, py_trees.decorators.Decorator):
    """A node with exactly one child (``self.child``), whose status it transforms."""

    KIND = NodeKind.DECORATOR
    CHILDREN: ClassVar[tuple[int, int | None]] = (1, 1)

    def __init__(self, args: NodeArgs, children: Sequence[BtNode]) -> None:
        (child,) = children
        py_trees.decorators.Decorator.__init__(self, args.name, child)
        self.child: BtNode = child
        self._bind(args)

    def halt(self) -> None:
        """BT.CPP ``DecoratorNode::halt``: the child back to IDLE, halted first if running."""
        reset(self.child)
