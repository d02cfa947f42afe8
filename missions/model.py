"""The mission model: what a mission file means, independent of its format.

YAML (:mod:`~icedock.missions.loader`) and BehaviorTree.CPP XML (:mod:`~icedock.missions.xml`)
parse into these dataclasses; validation, the canonical form, rendering and the executive only
ever see them.
A node is BT.CPP's element: its type (the registration ID), its attributes (``params``: port
values and, for a SubTree, remappings; ``conditions``: the pre/post-condition scripts
``_skipIf``, ``_onSuccess``... named in :data:`icedock.behaviors.node.CONDITIONS`), an optional
name and its children.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

BROKEN = "?"  # type of a node the parser could not read (already reported); validation skips it


@dataclass(frozen=True)
class Pos:
    """Where something was written (file, line, column), so every diagnostic points at it."""

    file: str
    line: int  # 1-based
    column: int  # 1-based

    def as_tuple(self) -> tuple[str, int, int]:
        """As :class:`~icedock.behaviors.node.NodeArgs` carries it (``where``): the behaviors
        report run-time errors at their node without knowing the mission model."""
        return (self.file, self.line, self.column)


@dataclass
class Param:
    """A node attribute's value with where its name and its value stand, so validation can
    point at the one that is wrong."""

    value: Any
    key_pos: Pos  # where the parameter's name is (unknown parameter)
    value_pos: Pos  # where its value is (wrong type, out of range)
    text_pos: Pos | None = None  # where a string value's first character is, if the file holds
    #                              the text verbatim on one line: script errors point into it
    implied: bool = False  # not written at the call: a subtree's <TreeNodesModel> default

    def pos_in_text(self, column: int) -> Pos:
        """Where the ``column``-th (1-based) character of the value is in the file."""
        text = self.value if isinstance(self.value, str) else ""
        if self.text_pos is None or "\n" in text[:column]:
            return self.value_pos
        return Pos(self.text_pos.file, self.text_pos.line, self.text_pos.column + column - 1)


@dataclass
class NodeSpec:
    """A node as written, in either format (see above): what validation checks against the
    registry and the executive builds a behavior from."""

    type: str
    pos: Pos
    params: dict[str, Param] = field(default_factory=dict)
    children: list[NodeSpec] = field(default_factory=list)
    name: str | None = None
    conditions: dict[str, Param] = field(default_factory=dict)
    name_pos: Pos | None = None  # where ``name`` is written, if it is
    # parameters written with a value no port can take (``~``, a date), already reported: they
    # were given, so not also "missing"
    refused: set[str] = field(default_factory=set)

    def values(self) -> dict[str, Any]:
        """The parameters' values without their positions: what the node says, to compare
        readings of one mission (a YAML file and its XML export) whatever their layout."""
        return {k: p.value for k, p in self.params.items()}


@dataclass
class TreeDef:
    """One tree of a file: ``trees.<id>`` in YAML, ``<BehaviorTree ID="...">`` in XML."""

    id: str
    root: NodeSpec | None  # None if the tree's body could not be parsed
    pos: Pos

    @property
    def valid_root(self) -> NodeSpec:
        """The root, for code that only sees validated missions (the parser reports a tree
        without one, so validation never passes it)."""
        if self.root is None:
            raise ValueError(f"{tree_path(self.id)} has no root: the mission was not validated")
        return self.root


@dataclass
class Include:
    """An ``include`` of another mission file, positioned for "not found" and cycle errors."""

    path: str  # as written, relative to the including file
    pos: Pos


@dataclass
class Mission:
    """A mission file with everything it includes; ``trees`` holds the trees of all files."""

    file: str
    main: str | None
    main_pos: Pos
    trees: dict[str, TreeDef]
    includes: list[Include] = field(default_factory=list)
    scenario: str | None = None  # what `icedock run` uses without --scenario (e.g. "basin:docked")
    scenario_pos: Pos | None = None  # where the file names it: errors about it point there
    files: list[Path] = field(default_factory=list)  # every file read (it, its includes), resolved

    @property
    def main_tree(self) -> TreeDef:
        """The tree that runs; a KeyError if it is not defined (validation reports that)."""
        if self.main is None:
            raise KeyError(self.main)
        return self.trees[self.main]

    def own_trees(self) -> list[TreeDef]:
        """The trees defined in this file itself (not in its includes), in file order."""
        return [t for t in self.trees.values() if t.pos.file == self.file]


def walk(
    node: NodeSpec, path: str, is_decorator: Callable[[str], bool] = lambda node_type: False
) -> Iterator[tuple[NodeSpec, str]]:
    """Every node under ``node`` (included) with its path, e.g. ``trees.Dock/Sequence[1]/Inverter``.

    A path names each node by its type (and ``(name)`` if it has one); ``[i]`` after a
    control says which child comes next (a decorator has only one).
    """
    here = f"{path}/{node.type}" + (f"({node.name})" if node.name else "")
    yield node, here
    indexed = not is_decorator(node.type)
    for i, child in enumerate(node.children):
        yield from walk(child, f"{here}[{i}]" if indexed else here, is_decorator)


def tree_path(tree_id: str) -> str:
    """How diagnostics name a tree (``trees.Dock``), the start of its nodes' paths."""
    return f"trees.{tree_id}"
