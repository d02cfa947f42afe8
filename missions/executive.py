"""The executive: turns a validated mission into a py_trees tree and runs it.

It lives in ``missions/`` rather than ``behaviors/`` because it is the bridge from the mission
model to nodes: ``missions`` depends on ``behaviors`` (registry, node library) and never the
reverse, so the node library stays usable, and testable, without the mission language.

The executive owns what BehaviorTree.CPP's ``Tree`` owns: the clock every time-based node reads
(injected: the runtime passes one that follows simulation time), the run's blackboard (a fresh
namespace per run, see :mod:`icedock.behaviors.blackboard`) and the :class:`Context` leaves
reach services through.  :meth:`Executive.tick` is BT.CPP's ``tickOnce()``: tick the root, and
tick again at once — same clock instant — while a node asked to be woken up.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, Protocol, cast

from icedock.behaviors import services
from icedock.behaviors.blackboard import Scope
from icedock.behaviors.clock import Clock, ManualClock
from icedock.behaviors.node import (
    BoundRef,
    BtNode,
    Conditions,
    Context,
    MissionError,
    NodeArgs,
    NodeKind,
    Status,
)
from icedock.behaviors.ports import Ref, parse_ref
from icedock.behaviors.registry import REGISTRY, Registry
from icedock.config import Diagnostic
from icedock.missions import load
from icedock.missions.model import Mission, NodeSpec, tree_path

MAX_WAKE_UPS = 10_000  # re-ticks within one tick before we call it a tree that never yields


class _SteppedClock(Clock, Protocol):
    """A clock :meth:`Executive.run` can move: :class:`ManualClock`, or any with ``advance``."""

    def advance(self, dt: float) -> None: ...


class Executive:
    """One run of a mission.  Use as a context manager, or call :meth:`close`, to remove the
    run's blackboard entries from py_trees' global storage."""

    def __init__(
        self,
        mission: Mission,
        *,
        registry: Registry = REGISTRY,
        clock: Clock | None = None,
        blackboard: Mapping[str, Any] | None = None,
        **provided: Any,
    ):
        self.mission = mission
        self.registry = registry
        self.clock = clock if clock is not None else ManualClock()
        # a misspelt service or a clock without now() is the caller's mistake, not the
        # mission's: said at once, not as an AttributeError at the first tick
        misspelt = services.misspelt(provided)
        if misspelt:
            raise TypeError(f"Executive: no service {', '.join(misspelt)}")
        if not isinstance(self.clock, Clock):
            raise TypeError(f"Executive: the clock must have now(), not {self.clock!r}")
        self.context = Context(self.clock, **provided)
        self.context.enums = registry.enums
        self.scope = Scope.for_run()
        for key, value in (blackboard or {}).items():
            self.scope.set(key, value)
        main = mission.main_tree
        # every node is built, so one build reports every problem (a missing service, each
        # waypoint outside the water), not only the first
        self._build_problems: list[Diagnostic] = []
        root = self._build(main.valid_root, self.scope, tree_path(main.id))
        if root is None or self._build_problems:
            self.scope.clear()
            raise MissionError(self._build_problems)
        self.root: BtNode = root
        self.status = Status.IDLE
        self.ticks = 0

    # ------------------------------------------------------------------ building
    def _problem(self, problem: Diagnostic) -> None:
        if problem not in self._build_problems:  # a subtree called 10 times builds 10
            self._build_problems.append(problem)

    def _build(self, spec: NodeSpec, scope: Scope, path: str) -> BtNode | None:
        """The node of ``spec`` and its children; None if it or one below could not be built
        (the problems are in ``_build_problems``)."""
        model = self.registry[spec.type]
        here = f"{path}/{spec.type}" + (f"({spec.name})" if spec.name else "")
        why = services.problem(self.context, model.cls.SERVICES)
        if why is not None:
            self._problem(Diagnostic(*spec.pos.as_tuple(), f"{here}: {spec.type} {why}"))
        if model.kind is NodeKind.SUBTREE:
            built = [self._subtree(spec, scope)]
        else:
            step: Callable[[int], str] = (
                (lambda i: here) if model.kind is NodeKind.DECORATOR else (lambda i: f"{here}[{i}]")
            )
            built = [self._build(c, scope, step(i)) for i, c in enumerate(spec.children)]
        inputs: dict[str, Any] = {}
        outputs = {}
        for name, port in model.ports.items():
            given = name in spec.params
            meaning = port.meaning(spec.params[name].value if given else port.default, given)
            if meaning.writes is not None:
                outputs[name] = Ref(meaning.writes)
                scope.declare(meaning.writes)
            if meaning.reads is not None:
                # BT.CPP creates the entries a node's ports name, typed as a typed port is
                typed = port.type.cpp_type in ("int", "double", "bool")
                scope.declare(
                    meaning.reads, (port.type.cpp_type, port.type.coerce) if typed else None
                )
                inputs[name] = BoundRef(meaning.reads, port.type)
            elif meaning.is_literal:
                inputs[name] = port.type.check(meaning.literal) if given else meaning.literal
        conditions = (
            Conditions({k: p.value for k, p in spec.conditions.items()})
            if spec.conditions
            else None
        )
        args = NodeArgs(
            spec.name or spec.type,
            self.context,
            scope,
            here,
            spec.pos.as_tuple(),
            inputs,
            outputs,
            conditions,
        )
        children = [c for c in built if c is not None]
        if len(children) < len(built):  # its own checks would judge a tree missing a part
            return None
        try:
            return model.cls(args, children)
        except MissionError as exc:
            for problem in exc.diagnostics:
                self._problem(problem)
            return None

    def _subtree(self, spec: NodeSpec, scope: Scope) -> BtNode | None:
        """Build the tree a SubTree node runs, in a blackboard of its own."""
        tree = self.mission.trees[spec.params["id"].value]
        autoremap = "_autoremap" in spec.params and spec.params["_autoremap"].value
        remap, literals = {}, {}
        for key, param in spec.params.items():
            if key not in ("id", "_autoremap"):
                ref = parse_ref(param.value, key)
                if ref is not None:
                    remap[key] = ref.key
                else:
                    literals[key] = param.value
        inner = scope.subtree(tree.id, remap, autoremap, frozenset(literals))
        for key, value in literals.items():
            inner.set(key, value)
        return self._build(tree.valid_root, inner, tree_path(tree.id))

    # ------------------------------------------------------------------ running
    def tick(self) -> Status:
        """Tick the tree once (BT.CPP ``tickOnce``); returns the root's status."""
        for _ in range(MAX_WAKE_UPS):
            self.context.woken = False
            for _node in self.root.tick():
                pass
            status = self.root.result
            if status is not Status.RUNNING or not self.context.woken:
                break
        else:
            main = self.mission.main_tree
            pos = main.pos
            raise MissionError(
                [
                    Diagnostic(
                        pos.file,
                        pos.line,
                        pos.column,
                        f"{tree_path(main.id)}: the tree re-ticked itself "
                        f"{MAX_WAKE_UPS} times without waiting (a Repeat -1 of instant children?)",
                    )
                ]
            )
        self.ticks += 1
        if status.completed:  # as BT.CPP's tickRoot: a finished root starts afresh next time
            self.root.stop()
        self.status = status
        return status

    def run(self, step: float, max_ticks: int) -> Status:
        """Tick every ``step`` seconds of the (manual) clock until the root stops RUNNING or
        ``max_ticks`` ticks have passed (then RUNNING is returned)."""
        for k in range(max_ticks):
            if k:  # between ticks: the clock reads the last tick's time when the run stops
                # a run moves the clock itself, so it needs one that can be moved (a
                # ManualClock, as documented); the constructor takes any Clock, and no type can
                # say which one came
                cast(_SteppedClock, self.clock).advance(step)
            if self.tick() is not Status.RUNNING:
                return self.status
        return Status.RUNNING

    def halt(self) -> None:
        """Halt every running node (BT.CPP ``haltTree``)."""
        self.root.stop()

    def blackboard(self) -> dict[str, Any]:
        """The root blackboard's entries."""
        return self.scope.entries()

    @property
    def faults(self) -> list[Diagnostic]:
        """Script errors that failed nodes during the run, in order, each at its node."""
        return self.context.faults

    def close(self) -> None:
        """Halt the tree and drop the run's blackboard (py_trees keeps it in global storage)."""
        self.halt()
        self.scope.clear()

    def __enter__(self) -> Executive:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        *,
        registry: Registry = REGISTRY,
        provided: Iterable[str] = (),
        **kwargs: Any,
    ) -> Executive:
        """Load and validate ``path``, then build it; ``provided`` names root entries the caller
        writes (the ``blackboard`` given counts too), ``kwargs`` go to the constructor."""
        blackboard = kwargs.get("blackboard") or {}
        mission = load(path, registry, provided=set(provided) | set(blackboard))
        return cls(mission, registry=registry, **kwargs)
