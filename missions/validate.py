"""Check a mission model against the node registry before anything runs.

Reports, each at its file, line and column with the node's path: unknown node types and
parameters (with "did you mean"), missing parameters, wrong types, out-of-range values, script
syntax errors (at the character, when the file holds the script verbatim), wrong child counts,
node-specific impossibilities (a Parallel that can never succeed), an undefined
main tree, undefined or recursive subtrees, subtree remappings of entries the subtree never
uses, and blackboard references nobody writes.

A reference ``{key}`` read in a tree resolves if the tree (or a subtree remapped or
auto-remapped back into it) writes ``key`` somewhere, if the SubTree call that runs the tree
provides it, or if the runtime does (``provided``).  This is checked for every instance of a
tree reachable from the main tree, so a tree called twice with different remappings is checked
twice; the order of reads and writes is a runtime matter.  Scripts count too: the entries a
script reads (or updates with ``+=``...) must be written somewhere, and what it assigns is
written; registered enums are not entries.  Private entries (``_key``) are not shared by
``_autoremap``, as in BT.CPP 4.  ``@key`` is the root blackboard, which is the main tree's own:
``@key`` written in any tree that runs is ``key`` of the main tree, and the other way round.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from icedock.behaviors.node import CONDITIONS, NodeKind
from icedock.behaviors.ports import (
    PortType,
    PortValueError,
    Ref,
    parse_ref,
)
from icedock.behaviors.registry import REGISTRY, Registry
from icedock.behaviors.script import Script, ScriptError
from icedock.config import Diagnostic, did_you_mean
from icedock.missions.frontend import MAX_DEPTH, MAX_NODES
from icedock.missions.model import BROKEN, Mission, NodeSpec, Param, Pos, tree_path, walk

SUBTREE = "SubTree"
_CONDITION = Script()


def _shared(key: str) -> bool:
    """Whether ``_autoremap`` shares the entry (BT.CPP keeps private ``_keys`` in the subtree)."""
    return not key.startswith("_")


@dataclass
class _Read:
    key: str
    pos: Pos
    where: str  # "path: parameter 'x'"
    # not written by the user (a node's NEEDS): a similar name of theirs is no typo of it
    suggest: bool = True
    port_type: PortType | None = None  # the port that reads it (None: a script, a NEEDS)


@dataclass
class _Call:
    """A SubTree node: the tree it runs and how the tree's entries map to the caller's."""

    node: NodeSpec
    path: str
    tree: str
    remaps: dict[str, Any]  # subtree key -> Ref (caller's entry) or literal
    autoremap: bool


@dataclass
class _TreeFacts:
    reads: list[_Read] = field(default_factory=list)
    writes: set[str] = field(default_factory=set)  # created: output ports, scripts' ':='
    calls: list[_Call] = field(default_factory=list)
    # scripts' '=': they need the entry to exist (created, or named by a port of the tree,
    # which BT.CPP creates for the port), and then they write it
    assigns: list[_Read] = field(default_factory=list)
    named: set[str] = field(default_factory=set)  # entries the tree's ports name
    # read by ports that take an unwritten entry as a value of their own (given, or their
    # default, as WaitForDockingCommand's "{dock_command}")
    optional: list[_Read] = field(default_factory=list)


class _Validator:
    def __init__(self, mission: Mission, registry: Registry, provided: Iterable[str]):
        self.mission = mission
        self.registry = registry
        self.provided = set(provided)
        self.diagnostics: list[Diagnostic] = []
        self.facts: dict[str, _TreeFacts] = {}
        self._writes: dict[str, set[str]] = {}
        self._interface: dict[str, set[str]] = {}
        self.recursive: set[int] = set()  # id() of SubTree nodes closing a cycle
        self.root_keys: set[str] = set()  # entries of the run's root blackboard ({@key})
        self.root_existing: set[str] = set()  # and those the main tree's ports name: '@k =' sets

    def error(self, pos: Pos, message: str) -> None:
        d = Diagnostic(pos.file, pos.line, pos.column, message)
        if d not in self.diagnostics:  # a tree checked once per instance reports once
            self.diagnostics.append(d)

    def is_decorator(self, node_type: str) -> bool:
        model = self.registry.get(node_type)
        return model is not None and model.kind is NodeKind.DECORATOR

    # ------------------------------------------------------------------ nodes
    def run(self) -> list[Diagnostic]:
        for tree in self.mission.trees.values():
            facts = self.facts[tree.id] = _TreeFacts()
            if tree.root is not None:
                for node, path in walk(tree.root, tree_path(tree.id), self.is_decorator):
                    self.node(node, path, facts)
        self.check_main()
        if not self.check_depth():  # the checks below recurse through the subtree calls
            return self.diagnostics
        self.find_cycles()
        for main in self.mains():
            self.root_keys = self.root_entries(main)
            if self.mission.main is None:  # a tree to include: its caller gives what it reads
                self.root_keys |= self.interface(main)
                self.root_keys |= {r.key.lstrip("@") for r in self.facts[main].reads}
            self.root_existing = self.root_keys | self.facts[main].named
            self.instance(main, frozenset(self.root_keys), set())
        return self.diagnostics

    def mains(self) -> list[str]:
        """The trees whose references are checked as the run's main tree: the main, or — in a
        file of trees to include, or with the main misnamed (reported) — every tree that no
        other calls, so that their problems are all found at once too (a tree to include is
        given every entry it reads: its callers provide them)."""
        trees = self.mission.trees
        if self.mission.main in trees:
            candidates = [self.mission.main]
        else:
            called = {c.tree for t in trees for c in self.calls(t)}
            candidates = [t for t in trees if t not in called]
        return [t for t in candidates if trees[t].root is not None]

    def node(self, node: NodeSpec, path: str, facts: _TreeFacts) -> None:
        if node.type == BROKEN:
            return
        model = self.registry.get(node.type)
        if model is None:
            hint = did_you_mean(node.type, self.registry.ids())
            if node.type in self.mission.trees:
                hint = f" (to run tree '{node.type}' write {{SubTree: {{id: {node.type}}}}})"
            self.error(node.pos, f"{path}: unknown node type '{node.type}'{hint}")
            return
        facts.writes |= model.cls.published(node.name or node.type)
        for key, writer in model.cls.NEEDS:
            where = f"{path}: it needs {writer} to run first"
            facts.reads.append(_Read(key, node.pos, where, suggest=False))
        n = len(node.children)
        if not model.accepts_children(n):
            self.error(node.pos, f"{path}: {node.type} takes {model.children_text()}, got {n}")
        for i, child in enumerate(node.children):
            child_model = self.registry.get(child.type)
            problem = child_model and model.cls.child_problem(child_model.cls)
            if problem:
                where = path if self.is_decorator(node.type) else f"{path}[{i}]"
                _, child_path = next(walk(child, where))  # as the walk names it
                self.error(child.pos, f"{child_path}: {problem}")
        literals: dict[str, Any] = {}
        for key, param in node.params.items():
            port = model.ports.get(key)
            if port is None:
                if not model.open_ports or key.startswith("_"):
                    choices = [*model.ports, "name", *CONDITIONS]
                    self.error(
                        param.key_pos,
                        f"{path}: unknown parameter '{key}'" + did_you_mean(key, choices),
                    )
                continue
            where = f"{path}: parameter '{key}'"
            try:
                meaning = port.meaning(param.value)
            except PortValueError as exc:
                self.error(param.value_pos, f"{where}: {exc}")
                continue
            if meaning.reads is not None and model.kind is NodeKind.SUBTREE and key == "id":
                # the tree is chosen when the tree is built, before any entry has a value
                self.error(
                    param.value_pos,
                    f"{where}: a SubTree's id names a tree, not a blackboard entry"
                    + did_you_mean(meaning.reads, self.mission.trees),
                )
                continue
            if meaning.writes is not None:
                facts.writes.add(meaning.writes)
                facts.named.add(meaning.writes)
            if meaning.reads is not None:
                read = _Read(meaning.reads, param.value_pos, where, port_type=port.type)
                (facts.optional if port.unwritten_ok else facts.reads).append(read)
                facts.named.add(meaning.reads)
            elif meaning.is_literal:
                value = self.literal(port.type, param, where, facts)
                if value is not None:
                    literals[key] = value
        for port in model.ports.values():  # a port not given: its default, for check_static
            given = port.name in node.params or port.name in node.refused
            if not (given or port.required or port.default is None):
                default = port.meaning(port.default, given=False)
                if default.is_literal:
                    literals[port.name] = port.default
                elif default.reads is not None and port.unwritten_ok:
                    where = f"{path}: parameter '{port.name}' (its default, {port.default})"
                    facts.optional.append(_Read(default.reads, node.pos, where))
        for key, param in node.conditions.items():
            self.literal(_CONDITION, param, f"{path}: {key}", facts)
        for port in model.ports.values():
            if port.required and port.name not in node.params and port.name not in node.refused:
                # 'ID' for 'id': a SubTree takes any key as a remapping, so it was no typo there
                near = [k for k in node.params if k.lower() == port.name.lower()]
                hint = (
                    f" ('{near[0]}' is another parameter: names are case-sensitive)" if near else ""
                )
                self.error(node.pos, f"{path}: missing required parameter '{port.name}'{hint}")
        for problem in model.cls.check_given(node.params.keys() | node.refused):
            self.error(node.pos, f"{path}: {problem}")
        for problem in model.cls.check_static(literals, n):
            self.error(node.pos, f"{path}: {problem}")
        if model.kind is NodeKind.SUBTREE and isinstance(literals.get("id"), str):
            facts.calls.append(self.call(node, path, literals))

    def literal(self, port_type: PortType, param: Param, where: str, facts: _TreeFacts) -> Any:
        """Check a literal (a script is compiled), record the entries it reads and writes, and
        return it checked; None, reported, if it is wrong."""
        try:
            value = port_type.check(param.value)
        except ScriptError as exc:
            self.error(param.pos_in_text(exc.column), f"{where}: {exc}")
            return None
        except PortValueError as exc:
            self.error(param.value_pos, f"{where}: {exc}")
            return None
        facts.reads.extend(
            _Read(k, param.value_pos, where)
            for k in port_type.reads(value)
            if k not in self.registry.enums
        )
        facts.writes.update(port_type.writes(value))
        facts.assigns.extend(_Read(k, param.value_pos, where) for k in port_type.assigns(value))
        return value

    def call(self, node: NodeSpec, path: str, literals: dict[str, Any]) -> _Call:
        remaps: dict[str, Any] = {}
        for key, param in node.params.items():
            if key.startswith("_") or key == "id":  # _autoremap, or reported as unknown
                continue
            try:
                ref = parse_ref(param.value, key)
            except PortValueError as exc:
                self.error(param.value_pos, f"{path}: parameter '{key}': {exc}")
                continue
            remaps[key] = ref if ref is not None else param.value
        return _Call(node, path, literals["id"], remaps, bool(literals.get("_autoremap", False)))

    # ------------------------------------------------------------------ trees
    def check_main(self) -> None:
        m = self.mission
        if m.main is not None and m.main not in m.trees:
            self.error(
                m.main_pos, f"main: tree '{m.main}' is not defined" + did_you_mean(m.main, m.trees)
            )

    def check_depth(self) -> bool:
        """Whether each main tree nests at most MAX_DEPTH levels, and builds at most MAX_NODES
        nodes, with its subtrees' counted (each tree alone is held to both when it is read):
        deeper, the executive and these checks would run out of Python's stack; larger (ten
        calls to a tree of ten calls, eight levels down, is 10^8 nodes), the build would fill
        the memory.  Iterative, as a chain of a thousand subtrees must be reported, not crash
        the check; a cycle is find_cycles' to report."""
        trees = self.mission.trees
        own: dict[str, int] = {}  # a tree's own depth
        count: dict[str, int] = {}  # and its own nodes
        at: dict[int, int] = {}  # id() of a SubTree node: its depth in its tree
        for tree_id, tree in trees.items():
            own[tree_id] = count[tree_id] = 0
            nodes = [] if tree.root is None else [(tree.root, 1)]
            while nodes:
                node, depth = nodes.pop()
                own[tree_id] = max(own[tree_id], depth)
                count[tree_id] += node.type != BROKEN  # past the file's limit: reported
                at[id(node)] = depth
                nodes += [(child, depth + 1) for child in node.children]
        calls = {t: [c for c in self.facts[t].calls if c.tree in trees] for t in self.facts}
        total: dict[str, int] = {}  # depth with the subtrees', and the call it goes through
        via: dict[str, _Call | None] = {}
        built: dict[str, int] = {}  # nodes with the subtrees' (every call builds its tree)
        for start in calls:
            stack, entered = [start], set()
            while stack:
                t = stack[-1]
                if t in total:
                    stack.pop()
                elif t not in entered:
                    entered.add(t)
                    stack += [
                        c.tree for c in calls[t] if c.tree not in total and c.tree not in entered
                    ]
                else:  # its callees are done (one still entered closes a cycle: left out)
                    total[t], via[t], built[t] = own[t], None, count[t]
                    for c in calls[t]:
                        if c.tree in total:
                            built[t] += built[c.tree]
                            if at[id(c.node)] + total[c.tree] > total[t]:
                                total[t], via[t] = at[id(c.node)] + total[c.tree], c
                    stack.pop()
        for main in self.mains():
            # (a tree too deep alone was cut at MAX_DEPTH + 1 and reported as it was read)
            first = via.get(main)
            if total.get(main, 0) > MAX_DEPTH and first is not None:
                chain, t = [main], main
                while (step := via[t]) is not None:
                    chain.append(t := step.tree)
                shown = chain if len(chain) <= 6 else [*chain[:3], "...", *chain[-2:]]
                self.error(
                    first.node.pos,
                    f"{first.path}: nodes nested {total[main]} levels deep with the subtrees'"
                    f" levels ({' -> '.join(shown)}); the limit is {MAX_DEPTH}",
                )
                return False
            if built.get(main, 0) > MAX_NODES:
                size = built[main]
                many = f"{size}" if size < 10**9 else f"about 10^{len(str(size)) - 1}"
                self.error(
                    trees[main].pos,
                    f"{tree_path(main)}: the tree builds {many} nodes with its subtrees' (each"
                    f" SubTree builds the whole tree it names, at every call); the limit is"
                    f" {MAX_NODES}",
                )
                return False
        return True

    def calls(self, tree_id: str) -> list[_Call]:
        """The tree's SubTree calls to defined trees, without those closing a cycle."""
        facts = self.facts.get(tree_id)
        if facts is None:
            return []
        return [
            c
            for c in facts.calls
            if c.tree in self.mission.trees and id(c.node) not in self.recursive
        ]

    def find_cycles(self) -> None:
        for tree_id, facts in self.facts.items():
            for c in facts.calls:
                if c.tree not in self.mission.trees:
                    self.error(
                        c.node.params["id"].value_pos,
                        f"{c.path}: tree '{c.tree}' is not defined"
                        + did_you_mean(c.tree, self.mission.trees),
                    )
        done: set[str] = set()

        def visit(tree_id: str, stack: list[str]) -> None:
            stack.append(tree_id)
            for c in self.facts[tree_id].calls:
                if c.tree in stack:
                    self.recursive.add(id(c.node))
                    cycle = " -> ".join(stack[stack.index(c.tree) :] + [c.tree])
                    self.error(c.node.pos, f"{c.path}: recursive subtree: {cycle}")
                elif c.tree in self.mission.trees and c.tree not in done:
                    visit(c.tree, stack)
            stack.pop()
            done.add(tree_id)

        for tree_id in self.facts:
            if tree_id not in done:
                visit(tree_id, [])

    def writes(self, tree_id: str) -> set[str]:
        """Entries (in the tree's own blackboard, or ``@root``) that running the tree may write."""
        if tree_id not in self._writes:
            out = set(self.facts[tree_id].writes)
            for c in self.calls(tree_id):
                for key in self.writes(c.tree):
                    target = c.remaps.get(key)
                    if key.startswith("@"):
                        out.add(key)
                    elif isinstance(target, Ref):
                        out.add(target.key)
                    elif target is None and c.autoremap and _shared(key):
                        out.add(key)
            self._writes[tree_id] = out
        return self._writes[tree_id]

    def trees_run(self, main: str) -> set[str]:
        """The trees a run of ``main`` runs, ``main`` included."""
        found, todo = set(), [main]
        while todo:
            tree_id = todo.pop()
            if tree_id not in found:
                found.add(tree_id)
                todo += [c.tree for c in self.calls(tree_id)]
        return found

    def root_entries(self, main: str) -> set[str]:
        """The entries of the root blackboard, which is the main tree's own (BT.CPP 4), that the
        run writes: the main tree's and every ``@key`` written by a tree it runs (one entry, read
        as ``key`` in the main tree and ``@key`` anywhere), the runtime's, and those a script
        sets with ``=`` (``key`` in the main tree, ``@key`` anywhere) once they exist."""
        written = {k.lstrip("@") for k in self.writes(main)} | self.provided
        existing = written | self.facts[main].named
        for tree_id in self.trees_run(main):
            for a in self.facts[tree_id].assigns:
                key = a.key.lstrip("@")
                if (a.key.startswith("@") or tree_id == main) and key in existing:
                    written.add(key)
        return written

    def interface(self, tree_id: str) -> set[str]:
        """The entries a tree uses: what a SubTree call may remap."""
        if tree_id not in self._interface:
            facts = self.facts[tree_id]
            out = {r.key for r in [*facts.reads, *facts.optional]} | facts.writes
            out |= {a.key for a in facts.assigns}
            for c in self.calls(tree_id):
                out |= {v.key for v in c.remaps.values() if isinstance(v, Ref)}
                if c.autoremap:
                    out |= {k for k in self.interface(c.tree) - set(c.remaps) if _shared(k)}
            self._interface[tree_id] = {k for k in out if not k.startswith("@")}
        return self._interface[tree_id]

    def instance(
        self,
        tree_id: str,
        available: frozenset[str],
        seen: set[tuple[str, frozenset[str], frozenset[str]]],
        caller: frozenset[str] = frozenset(),
    ) -> None:
        """Check the references of one instance of a tree, given the entries available to it
        (and to the tree that calls it, ``caller``)."""
        if (tree_id, available, caller) in seen:
            return
        seen.add((tree_id, available, caller))
        facts = self.facts[tree_id]
        existing = available | facts.named  # what an '=' may set
        assigned = {a.key for a in facts.assigns if a.key.lstrip("@") in existing}
        for r in facts.optional:  # unwritten means a value of its own: a scoping slip is silent
            key = r.key.lstrip("@")
            if not r.key.startswith("@") and key not in available | assigned and key in caller:
                self.error(
                    r.pos,
                    f"{r.where}: entry '{key}' is written by the tree that calls this one, which"
                    f' keeps its own: pass it in the call ({key}: "{{{key}}}", or _autoremap:'
                    f" true) or name the root's ({{@{key}}}); unpassed, it reads as never written",
                )
        for a in facts.assigns:
            key = a.key.lstrip("@")
            pool = self.root_existing if a.key.startswith("@") else existing
            if key not in pool:
                self.error(
                    a.pos,
                    f"{a.where}: '{key} = ...' sets an entry nothing creates (create it with"
                    f" '{key} := ...', or name it in a port)" + did_you_mean(key, pool),
                )
        for r in facts.reads:
            pool = self.root_keys if r.key.startswith("@") else available | assigned
            key = r.key.lstrip("@")
            if key not in pool:
                self.error(
                    r.pos,
                    f"{r.where}: blackboard entry '{key}' is never written"
                    + (did_you_mean(key, pool) if r.suggest else ""),
                )
        for c in self.calls(tree_id):
            interface, inner = self.interface(c.tree), self.writes(c.tree)
            given = {k for k in available if _shared(k)} if c.autoremap else set()
            for key, value in list(c.remaps.items()):
                param: Param = c.node.params[key]
                if key not in interface and param.implied:
                    # a <TreeNodesModel> default for an entry the tree does not use: BT.CPP
                    # sets it unread; dropped, so the call reads (and exports) as it runs
                    del c.node.params[key], c.remaps[key]
                    continue
                if key not in interface:
                    self.error(
                        param.key_pos,
                        f"{c.path}: unknown parameter '{key}': tree '{c.tree}' uses no entry"
                        f" '{key}'" + did_you_mean(key, interface),
                    )
                    continue
                if not isinstance(value, Ref):
                    self.literal_feeds(c, key, value, param)
                if (
                    isinstance(value, Ref)
                    and value.key.lstrip("@")
                    not in (self.root_keys if value.key.startswith("@") else available)
                    and key not in inner
                ):
                    self.error(
                        param.value_pos,
                        f"{c.path}: parameter '{key}': blackboard entry '{value.key}' is"
                        " never written" + did_you_mean(value.key, available),
                    )
                    continue
                given.add(key)
            self.instance(c.tree, frozenset(inner | given), seen, available | assigned)

    def literal_feeds(self, c: _Call, key: str, value: Any, param: Param) -> None:
        """A literal a SubTree call passes as ``key``, against the type of each port of the
        tree that reads it (as it will at run time: the entry holds the literal)."""
        for r in self.facts[c.tree].reads:
            if r.key == key and r.port_type is not None:
                try:
                    r.port_type.coerce(value)
                except PortValueError as exc:
                    self.error(
                        param.value_pos,
                        f"{c.path}: parameter '{key}': {exc} (for {r.where} in tree '{c.tree}')",
                    )
                    return


def validate(
    mission: Mission, registry: Registry = REGISTRY, provided: Iterable[str] = ()
) -> list[Diagnostic]:
    """All problems of ``mission``; ``provided`` names root entries the runtime writes."""
    return _Validator(mission, registry, provided).run()
