"""The node registry: every node type a mission may use, with its ports and child count.

One registry drives validation, the JSON Schema, ``icedock nodes`` and the XML export's
``<TreeNodesModel>``.  A node registers itself with a class decorator; its declaration is class
attributes, so the code and the contract sit together::

    @register
    class GoToWaypoint(ActionNode):
        \"\"\"Drive to a waypoint and hold there.\"\"\"

        PORTS = (
            input_port("x", Float(), unit="m", description="north"),
            input_port("speed", Float(min=0.0), default=0.5, unit="m/s"),
            output_port("reached_at", Float(), required=False),
        )

        def on_start(self):
            self.target = [self.get_input(p) for p in ("x", "y", "z")]
            self.context.guidance.go_to(self.target)     # services come in the Context
            return Status.RUNNING

        def on_running(self): ...
        def on_halted(self): self.context.guidance.stop()

The kind (action, condition, control, decorator) comes from the base class; the first paragraph
of the docstring is the node's description in the reference.  Tests and plug-ins add nodes to an
:meth:`Registry.extend`\\ ed copy rather than to the global :data:`REGISTRY`.

The registry also holds the scripting enums (BT.CPP's ``registerScriptingEnums``): names a script
may use as numbers, ``mode == DOCKING``, checked before blackboard entries of the same name.
"""

from __future__ import annotations

import enum
import inspect
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TypeVar, overload

from icedock.behaviors import services
from icedock.behaviors.node import BtNode, NodeKind
from icedock.behaviors.ports import Port

_NodeClass = TypeVar("_NodeClass", bound=type[BtNode])


@dataclass(frozen=True)
class NodeModel:
    """A registered node type: what validation, the schema and the reference know of it."""

    id: str
    cls: type[BtNode]
    kind: NodeKind
    ports: dict[str, Port]
    children: tuple[int, int | None]
    description: str

    @property
    def open_ports(self) -> bool:
        """A SubTree takes any remapping besides its declared ports."""
        return self.kind is NodeKind.SUBTREE

    def children_text(self) -> str:
        """How many children the node takes, in words (for messages and the reference)."""
        lo, hi = self.children
        if hi == 0:
            return "no children"
        if lo == hi:
            return f"exactly {lo} child" + ("ren" if lo != 1 else "")
        if hi is None:
            return f"at least {lo} child" + ("ren" if lo != 1 else "")
        return f"{lo} to {hi} children"

    def accepts_children(self, n: int) -> bool:
        """Whether ``n`` children are within the node's bounds."""
        lo, hi = self.children
        return n >= lo and (hi is None or n <= hi)


def _description(cls: type) -> str:
    doc = inspect.getdoc(cls) or ""
    return " ".join(doc.split("\n\n", 1)[0].split())


class Registry:
    """Node types by id, and the scripting enums; see the module docstring."""

    def __init__(self, parent: Registry | None = None):
        self._models: dict[str, NodeModel] = dict(parent._models) if parent else {}
        self.enums: dict[str, int] = dict(parent.enums) if parent else {}

    def register_enums(self, values: Mapping[str, int] | type[enum.IntEnum]) -> None:
        """Make names usable in scripts as their integer values (BT.CPP
        ``registerScriptingEnums``)."""
        items = {m.name: int(m.value) for m in values} if isinstance(values, type) else dict(values)
        for name, value in items.items():
            if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) or name in ("true", "false"):
                raise ValueError(f"enum name {name!r} is not usable in scripts")
            if self.enums.get(name, value) != value:
                raise ValueError(f"enum '{name}' is already registered as {self.enums[name]}")
            self.enums[name] = int(value)

    @overload
    def register(self, cls: _NodeClass, *, id: str | None = None) -> _NodeClass: ...

    @overload
    def register(
        self, cls: None = None, *, id: str | None = None
    ) -> Callable[[_NodeClass], _NodeClass]: ...

    def register(
        self, cls: _NodeClass | None = None, *, id: str | None = None
    ) -> _NodeClass | Callable[[_NodeClass], _NodeClass]:
        """Class decorator (bare or with ``id=``) adding a node type; returns the class."""

        def add(c: _NodeClass) -> _NodeClass:
            node_id = id or c.__name__
            if node_id in self._models:
                raise ValueError(f"node type '{node_id}' is already registered")
            ports = {p.name: p for p in c.PORTS}
            if len(ports) != len(c.PORTS):
                raise ValueError(f"node type '{node_id}' declares a port twice")
            unknown = [n for n in c.SERVICES if n not in services.PROTOCOLS]
            if unknown:
                raise ValueError(
                    f"node type '{node_id}' uses the unknown service"
                    f" {', '.join(repr(n) for n in unknown)} (services:"
                    f" {', '.join(services.PROTOCOLS)})"
                )
            self._models[node_id] = NodeModel(
                node_id, c, c.KIND, ports, c.CHILDREN, _description(c)
            )
            return c

        return add(cls) if cls is not None else add

    def extend(self) -> Registry:
        """A new registry with all of this one's nodes, to add more without touching this one."""
        return Registry(self)

    def get(self, node_id: str) -> NodeModel | None:
        """The model of node type ``node_id``, or None if there is no such type."""
        return self._models.get(node_id)

    def __getitem__(self, node_id: str) -> NodeModel:
        return self._models[node_id]

    def __contains__(self, node_id: str) -> bool:
        return node_id in self._models

    def ids(self) -> list[str]:
        """Every registered node id, sorted."""
        return sorted(self._models)

    def models(self) -> list[NodeModel]:
        """Every registered node type, sorted by id."""
        return [self._models[i] for i in self.ids()]


REGISTRY = Registry()
register = REGISTRY.register
