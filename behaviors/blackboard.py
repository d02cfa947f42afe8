"""Blackboards scoped per run and per subtree, as BehaviorTree.CPP 4 does.

py_trees keeps one process-global ``Blackboard.storage``.  Entries stay there — so py_trees'
display and introspection tools see them — but every run gets its own namespace
(``/icedock/run7/``) and every subtree instance a namespace inside its parent's
(``/icedock/run7/Dock#1/``).  A subtree sees only its own entries, except those its ``SubTree``
node remaps to the parent (``dock: "{dock_id}"``), all of them with ``_autoremap`` (but for the
private ``_key`` entries and the literals the SubTree sets, as BT.CPP 4's
``Blackboard::getEntry``), and ``@key``, which always means the run's root blackboard.  Two runs in
one process therefore never see each other, and :meth:`Scope.clear` on the root removes a finished
run's entries.

An entry *exists* once written or once a port refers to it: BT.CPP 4 creates an (empty) entry
for every ``{key}`` of a node's ports when it builds the tree, and a script's ``key = ...``
(assign to an existing entry) accepts those.  :meth:`Scope.declare` records such keys.  A
port of a number or boolean type types its entry, as BT.CPP's does: text written to the entry
afterwards (a script's ``n := '3'``) is converted to that type, or refused.

We go through ``Blackboard.storage`` rather than py_trees' ``Client`` objects: clients are
registered process-wide by name with per-key access declarations, which is the opposite of the
per-run isolation BT.CPP's model needs, and they cost an activity record per access.
"""

from __future__ import annotations

import itertools
from typing import Any, Callable

from py_trees.blackboard import Blackboard

_RUNS = itertools.count(1)


class BlackboardError(LookupError):
    """A node read an entry nobody has written (yet)."""


class Scope:
    """One blackboard: a namespace in py_trees' storage plus the remapping to its parent."""

    def __init__(
        self,
        prefix: str,
        parent: Scope | None = None,
        remap: dict[str, str] | None = None,
        autoremap: bool = False,
        local: frozenset[str] = frozenset(),
    ):
        self.prefix = prefix
        self.parent = parent
        self.root: Scope = parent.root if parent is not None else self
        self._remap = dict(remap or {})  # our key -> the parent's key
        self._autoremap = autoremap
        self._local = local  # keys kept here even with autoremap (set by the SubTree call)
        self._declared: set[str] = set() if parent is None else self.root._declared
        # storage key -> (its C++ type, the conversion of text to it): typed by a port
        self._typed: dict[str, tuple[str, Callable[[Any], Any]]] = (
            {} if parent is None else self.root._typed
        )
        self._resolved: dict[str, str] = {}  # remapping is static: resolve each key once
        self._children = itertools.count(1)

    @classmethod
    def for_run(cls) -> Scope:
        """A new root blackboard, in a namespace of its own (one per run)."""
        return cls(f"/icedock/run{next(_RUNS)}/")

    def subtree(
        self,
        tree_id: str,
        remap: dict[str, str],
        autoremap: bool,
        local: frozenset[str] = frozenset(),
    ) -> Scope:
        """The blackboard of a subtree instance inside this one, remapping ``remap``'s keys (and
        with ``autoremap`` all but ``local`` and private ones) to this scope's entries."""
        return Scope(
            f"{self.prefix}{tree_id}#{next(self._children)}/", self, remap, autoremap, local
        )

    def storage_key(self, key: str) -> str:
        """The absolute key in ``Blackboard.storage`` that ``key`` means in this scope."""
        try:
            return self._resolved[key]
        except KeyError:
            pass
        if key.startswith("@"):
            full = self.root.storage_key(key[1:])
        elif key in self._remap:
            full = self._up().storage_key(self._remap[key])
        elif self._autoremap and not key.startswith("_") and key not in self._local:
            full = self._up().storage_key(key)
        else:
            full = self.prefix + key
        self._resolved[key] = full
        return full

    def _up(self) -> Scope:
        """The parent scope, which remapping (``remap``, ``autoremap``) reads through: only a
        subtree's scope remaps, and :meth:`subtree` always gives it its parent."""
        if self.parent is None:
            raise TypeError(f"scope {self.prefix!r} remaps entries but has no parent scope")
        return self.parent

    def get(self, key: str) -> Any:
        """The entry's value; :class:`BlackboardError` if it has none."""
        try:
            return Blackboard.storage[self.storage_key(key)]
        except KeyError:
            raise BlackboardError(f"blackboard entry '{key}' has not been written yet") from None

    def set(self, key: str, value: Any) -> None:
        """Write the entry (where ``key`` means in this scope: here, the parent or the root);
        text to an entry a port typed is converted to its type (BlackboardError if it cannot
        be)."""
        full = self.storage_key(key)
        if value.__class__ is str and full in self._typed:
            cpp_type, convert = self._typed[full]
            try:
                value = convert(value)
            except ValueError as exc:  # PortValueError is one: its own why (a range, a form)
                raise BlackboardError(
                    f"entry '{key}' is typed {cpp_type} by a port that reads it: {value!r}: {exc}"
                ) from None
        Blackboard.storage[full] = value

    def __contains__(self, key: str) -> bool:
        """Whether the entry has a value."""
        return self.storage_key(key) in Blackboard.storage

    def declare(self, key: str, typed: tuple[str, Callable[[Any], Any]] | None = None) -> None:
        """Create the entry without a value (a port refers to it), as BT.CPP does at build time;
        ``typed``: the port's (C++ type, conversion), the first to type it standing."""
        full = self.storage_key(key)
        self._declared.add(full)
        if typed is not None:
            self._typed.setdefault(full, typed)

    def exists(self, key: str) -> bool:
        """Whether the entry was written or declared (what BT.CPP's ``getEntry`` finds)."""
        full = self.storage_key(key)
        return full in Blackboard.storage or full in self._declared

    def entries(self) -> dict[str, Any]:
        """This scope's own entries (not those of subtrees inside it), sorted by key."""
        n = len(self.prefix)
        return {
            k[n:]: v
            for k, v in sorted(Blackboard.storage.items())
            if k.startswith(self.prefix) and "/" not in k[n:]
        }

    def clear(self) -> None:
        """Remove this scope's entries and those of every subtree inside it."""
        for k in [k for k in Blackboard.storage if k.startswith(self.prefix)]:
            del Blackboard.storage[k]
        self._declared.difference_update([k for k in self._declared if k.startswith(self.prefix)])
