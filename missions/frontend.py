"""What the two front ends, YAML (:mod:`~icedock.missions.loader`) and BehaviorTree.CPP XML
(:mod:`~icedock.missions.xml`), share in how they report problems.

Problems are collected, never raised one at a time: a node that cannot be read becomes a
``BROKEN`` placeholder (which validation skips), so the rest of the file is still checked
without follow-up errors.
"""

from __future__ import annotations

from icedock.config import Diagnostic
from icedock.missions.model import BROKEN, NodeSpec, Pos

MAX_DEPTH = 64  # deeper is a mistake (or an alias loop), not a mission
# more nodes in one file is a mistake too: YAML aliases nested eight wide twelve deep in a
# 400-byte file expand to 8^12 nodes, which took validation minutes
MAX_NODES = 20_000


class FrontEnd:
    """Base of the parsers: collects their diagnostics into ``diagnostics`` (a list the caller
    may hand in, to share it with what it returns)."""

    def __init__(self, diagnostics: list[Diagnostic] | None = None):
        self.diagnostics: list[Diagnostic] = [] if diagnostics is None else diagnostics
        self.nodes = 0  # read so far

    # why a file may hold more nodes than it seems to (the YAML front end's aliases)
    MANY_NODES_HINT = ""

    def over_count(self, pos: Pos, path: str) -> NodeSpec | None:
        """Count a node about to be read: past :data:`MAX_NODES`, the placeholder that stops
        the reading there (reported once), else None."""
        self.nodes += 1
        if self.nodes <= MAX_NODES:
            return None
        if self.nodes == MAX_NODES + 1:
            return self.broken(
                pos, f"{path}: the file holds more than {MAX_NODES} nodes{self.MANY_NODES_HINT}"
            )
        return NodeSpec(BROKEN, pos)

    def error(self, pos: Pos, message: str) -> None:
        """Report a problem at ``pos`` and carry on."""
        self.diagnostics.append(Diagnostic(pos.file, pos.line, pos.column, message))

    def broken(self, pos: Pos, message: str, at: Pos | None = None) -> NodeSpec:
        """Report why the node at ``pos`` cannot be read (at ``at`` if the culprit is
        elsewhere, e.g. its body); returns the placeholder that stands in for it."""
        self.error(pos if at is None else at, message)
        return NodeSpec(BROKEN, pos)

    def too_deep(self, pos: Pos, path: str) -> NodeSpec:
        """The placeholder for a node at ``path`` nested deeper than :data:`MAX_DEPTH`,
        reported, so a runaway nesting stops there."""
        return self.broken(pos, f"{path}: nodes nested deeper than {MAX_DEPTH} levels")
