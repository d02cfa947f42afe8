"""Mission files into the mission model (see ``docs/missions.md`` for the language).

YAML is read here; a file whose name ends in ``.xml`` is BehaviorTree.CPP XML, read by
:mod:`icedock.missions.xml` into the same model.  Includes, tree IDs defined twice and the
choice of the main tree are handled here for both, so a YAML file may include an XML one and
the other way round.

The parser only checks shape — what is a node, a parameter, a child — and records where each
came from; what the nodes mean (types, ports, subtrees, blackboard) is checked by
:mod:`icedock.missions.validate` on the model, so the XML front end shares it.  Problems are
collected, never raised one at a time: a node that cannot be read becomes a ``BROKEN``
placeholder so the rest of the file is still checked without follow-up errors.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from icedock.behaviors.node import CONDITIONS
from icedock.behaviors.ports import Port
from icedock.behaviors.registry import REGISTRY, Registry
from icedock.config import Diagnostic, InputError, did_you_mean, parse_yaml, read_text, shown
from icedock.missions import xml
from icedock.missions.frontend import MAX_DEPTH, FrontEnd
from icedock.missions.model import Include, Mission, NodeSpec, Param, Pos, TreeDef, tree_path
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.composer import Composer
from ruamel.yaml.events import CollectionEndEvent, CollectionStartEvent
from ruamel.yaml.nodes import ScalarNode

TOP_KEYS = ("main", "include", "trees", "scenario")
# The deepest collection of a mission: the file's and 'trees:' mappings, three per node level
# (the node, its parameters, its children or a parameter's list) and a point in that list.
_MAX_NESTING = 2 + 3 * (MAX_DEPTH + 1) + 1
_TREE_ID = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*")
_SCALARS = (str, bool, int, float)


def _plain(value: Any) -> Any:
    """ruamel's round-trip scalars (ScalarFloat, ScalarInt, ...) as plain Python values."""
    if isinstance(value, bool):
        return bool(value)
    for t in _SCALARS:
        if isinstance(value, t):
            return t(value)
    return value


def _pos(file: str, container: Any, key: Any, what: str = "key") -> Pos:
    """Position of ``container[key]`` (its key, or its value) — falling back to the container's."""
    lc = getattr(container, "lc", None)
    if lc is None:  # not a ruamel container: nothing to point at but the file
        return Pos(file, 1, 1)
    try:
        if isinstance(container, CommentedSeq):
            line, col = lc.item(key)
        elif what == "key":
            line, col = lc.key(key)
        else:
            line, col = lc.value(key)
        return Pos(file, line + 1, col + 1)
    except (AttributeError, KeyError, IndexError, TypeError):
        if lc.line is not None:
            return Pos(file, lc.line + 1, lc.col + 1)
        return Pos(file, 1, 1)


class _ShallowComposer(Composer):
    """ruamel's composer, which composes a collection nested deeper than any mission's as null.
    ruamel builds values with one recursive call per level, so a runaway nesting would exhaust
    Python's stack before the parser could report it; what is left out lies inside a node
    nested deeper than MAX_DEPTH, which the parser reports without reading it."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.depth < _MAX_NESTING or not self.parser.check_event(CollectionStartEvent):
            return super().compose_node(parent, index)
        start = end = self.parser.get_event()
        unclosed = 1
        while unclosed:
            end = self.parser.get_event()
            unclosed += isinstance(end, CollectionStartEvent) - isinstance(end, CollectionEndEvent)
        null = self.resolver.resolve(ScalarNode, "", (True, False))
        return ScalarNode(null, "", start.start_mark, end.end_mark)


def _read_yaml(text: str, name: str) -> Any:
    """The YAML document of a mission file, however deep it nests (see _ShallowComposer)."""
    return parse_yaml(text, name, _ShallowComposer)


def text_pos(line: str, pos: Pos, text: str) -> Pos | None:
    """Where ``text`` starts if it stands verbatim in ``line`` at ``pos`` (after an opening
    quote), else None (escapes, folded or multi-line scalars)."""
    start = pos.column - 1
    if line[start : start + 1] in ("'", '"'):
        start += 1
    return Pos(pos.file, pos.line, start + 1) if line[start : start + len(text)] == text else None


@dataclass
class _Header:
    """What a file says besides its trees."""

    main: str | None
    main_pos: Pos
    has_main: bool  # given (even if wrong): then no "missing main" error
    includes: list[Include]
    scenario: str | None = None  # the scenario the mission is written for
    scenario_pos: Pos | None = None


class _Parser(FrontEnd):
    MANY_NODES_HINT = " (a YAML alias repeats all it names each time it is used)"

    def __init__(self, registry: Registry):
        super().__init__()
        self.registry = registry
        self.trees: dict[str, TreeDef] = {}
        self.loaded: set[Path] = set()
        self.lines: dict[str, list[str]] = {}  # each file's text, for positions inside values

    # ------------------------------------------------------------------ files
    def file(self, path: Path, text: str | None, stack: tuple[Path, ...]) -> _Header | None:
        """Parse one file (and, recursively, its includes); None if it could not be read."""
        self.loaded.add(path.resolve())
        if path.suffix.lower() == ".xml":
            return self.xml_file(path, text, stack)
        name = str(path)
        try:
            text = read_text(path) if text is None else text
            data = _read_yaml(text, name)
        except InputError as exc:
            self.diagnostics.extend(exc.diagnostics)
            return None
        self.lines[name] = text.splitlines()
        if not isinstance(data, CommentedMap):
            self.error(
                Pos(name, 1, 1),
                "a mission file is a mapping with 'trees:' (and optionally 'main:'"
                " and 'include:')" + ("; this one is empty" if data is None else ""),
            )
            return None
        for key in data:
            if key not in TOP_KEYS:
                self.error(
                    _pos(name, data, key),
                    f"unknown top-level key '{key}'" + did_you_mean(str(key), TOP_KEYS),
                )
        includes = self.follow(self.includes(name, data), path, stack)
        if "trees" not in data:
            self.error(Pos(name, 1, 1), "missing top-level key 'trees'")
        elif not isinstance(data["trees"], CommentedMap) or not data["trees"]:
            self.error(_pos(name, data, "trees"), "'trees' must map tree IDs to trees")
        else:
            self.tree_defs(name, data["trees"])
        main, main_pos = None, Pos(name, 1, 1)
        if "main" in data:
            main_pos = _pos(name, data, "main", "value")
            if isinstance(data["main"], str):
                main = str(data["main"])
            else:
                self.error(main_pos, f"'main' names a tree, got {data['main']!r}")
        scenario, scenario_pos = data.get("scenario"), _pos(name, data, "scenario", "value")
        if scenario is not None and not isinstance(scenario, str):
            self.error(
                scenario_pos, f"'scenario' names a scenario (e.g. basin:docked), got {scenario!r}"
            )
            scenario = None
        return _Header(main, main_pos, "main" in data, includes, scenario, scenario_pos)

    def xml_file(self, path: Path, text: str | None, stack: tuple[Path, ...]) -> _Header:
        found = xml.read(path, text, self.registry)
        self.diagnostics.extend(found.diagnostics)
        includes = self.follow(found.includes, path, stack)
        for tree in found.trees:
            problem = self.tree_id_problem(tree.id)
            if problem is not None:
                self.error(tree.pos, problem)
            else:
                self.add_tree(tree)
        main_pos = found.main_pos or Pos(str(path), 1, 1)
        return _Header(
            found.main,
            main_pos,
            found.main is not None,
            includes,
            found.scenario,
            found.scenario_pos,
        )

    def includes(self, name: str, data: CommentedMap) -> list[Include]:
        if "include" not in data:
            return []
        value = data["include"]
        items, container = ([value], data) if isinstance(value, str) else (value, value)
        if not isinstance(value, (str, CommentedSeq)) or not all(isinstance(v, str) for v in items):
            self.error(
                _pos(name, data, "include", "value"),
                "'include' takes a file name or a list of file names",
            )
            return []
        return [
            Include(
                rel,
                _pos(name, data, "include", "value")
                if container is data
                else _pos(name, container, i),
            )
            for i, rel in enumerate(items)
        ]

    def follow(self, includes: list[Include], path: Path, stack: tuple[Path, ...]) -> list[Include]:
        """Parse the included files (once each, whatever their format); returns ``includes``."""
        for include in includes:
            try:
                target = (path.parent / include.path).resolve()
            except (ValueError, OSError) as exc:  # a NUL byte in it, a loop of symbolic links
                self.error(include.pos, f"included file {include.path!r}: not a file name ({exc})")
                continue
            chain = [*stack, target]
            if target in stack:
                self.error(include.pos, "include cycle: " + " -> ".join(p.name for p in chain))
            elif not target.is_file():
                self.error(include.pos, f"included file not found: {include.path}")
            elif target not in self.loaded:
                self.file(path.parent / include.path, None, tuple(chain))
        return includes

    def tree_id_problem(self, tree_id: Any) -> str | None:
        """Why ``tree_id`` cannot name a tree, or None: a name, and no node type's (BT.CPP's
        parser refuses ``<SubTree ID="Timeout">``, so the export would not load there)."""
        if not isinstance(tree_id, str) or not _TREE_ID.fullmatch(tree_id):
            return f"tree ID {tree_id!r} must be a name: a letter or _, then letters, digits, _.-"
        if tree_id in self.registry:
            return (
                f"tree ID '{tree_id}' is the name of a node type, which BT.CPP refuses for a"
                f" tree: call it something else (e.g. {tree_id}Tree)"
            )
        return None

    def add_tree(self, tree: TreeDef) -> None:
        if tree.id in self.trees:
            first = self.trees[tree.id].pos
            self.error(
                tree.pos, f"tree '{tree.id}' is already defined at {first.file}:{first.line}"
            )
        else:
            self.trees[tree.id] = tree

    def tree_defs(self, name: str, trees: CommentedMap) -> None:
        for tree_id in trees:
            pos = _pos(name, trees, tree_id)
            problem = self.tree_id_problem(tree_id)
            if problem is not None:
                self.error(pos, problem)
                continue
            root = None
            if tree_id not in self.trees:  # a second definition is reported, not parsed
                root = (
                    self.node(name, trees, tree_id, tree_path(tree_id), 0)
                    if trees[tree_id] is not None
                    else None
                )
                if root is None:
                    self.error(pos, f"{tree_path(tree_id)}: a tree needs a root node")
            self.add_tree(TreeDef(tree_id, root, pos))

    # ------------------------------------------------------------------ nodes
    def node(self, name: str, container: Any, key: Any, path: str, depth: int) -> NodeSpec:
        value = container[key]
        here = _pos(name, container, key, "value")
        if depth > MAX_DEPTH:
            return self.too_deep(here, path)
        over = self.over_count(here, path)
        if over is not None:
            return over
        if isinstance(value, str):
            return NodeSpec(str(value), here)
        if not isinstance(value, CommentedMap) or len(value) != 1:
            return self.broken(here, f"{path}: {self.not_a_node(value)}")
        (node_type,) = value
        return self.typed_node(name, value, node_type, path, depth)

    def _ports(self, node_type: str) -> dict[str, Port]:
        model = self.registry.get(node_type)
        return model.ports if model is not None else {}

    def typed_node(
        self, name: str, value: CommentedMap, node_type: Any, path: str, depth: int
    ) -> NodeSpec:
        """The node ``node_type`` whose body is ``value[node_type]``."""
        pos = _pos(name, value, node_type)
        if not isinstance(node_type, str):
            return self.broken(pos, f"{path}: a node type is a name, got {node_type!r}")
        spec = NodeSpec(node_type, pos)
        here_path = f"{path}/{node_type}"
        body = value[node_type]
        if isinstance(body, CommentedSeq):
            spec.children = self.children(name, body, here_path, depth)
        elif isinstance(body, CommentedMap):
            self.params(name, spec, body, here_path, depth)
        elif body is not None:
            return self.broken(
                pos,
                f"{here_path}: expected parameters (a mapping), children (a list) or nothing,"
                f" got {body!r}",
                at=_pos(name, value, node_type, "value"),
            )
        return spec

    @staticmethod
    def not_a_node(value: Any) -> str:
        if isinstance(value, CommentedMap) and value:
            keys = ", ".join(repr(k) for k in value)
            hint = ""
            if any(k in ("name", "children", "child") for k in value):
                hint = "; 'name', 'children' and 'child' go inside the node: {Type: {name: ...}}"
            return (
                f"a node is written Type or {{Type: ...}} with a single key, got keys {keys}{hint}"
            )
        return f"expected a node (Type or {{Type: ...}}), got {shown(value)}"

    def children(self, name: str, seq: CommentedSeq, path: str, depth: int) -> list[NodeSpec]:
        return [self.node(name, seq, i, f"{path}[{i}]", depth + 1) for i in range(len(seq))]

    def params(self, name: str, spec: NodeSpec, body: CommentedMap, path: str, depth: int) -> None:
        for key in body:
            key_pos = _pos(name, body, key)
            if not isinstance(key, str):
                self.error(key_pos, f"{path}: a parameter name is a name, got {key!r}")
                continue
            value = body[key]
            if key == "name":
                if isinstance(value, str):
                    spec.name, spec.name_pos = str(value), key_pos
                else:
                    self.error(
                        _pos(name, body, key, "value"),
                        f"{path}: 'name' must be a string, got {shown(value)}",
                    )
            elif key == "children":
                if isinstance(value, CommentedSeq):
                    spec.children.extend(self.children(name, value, path, depth))
                else:
                    self.error(
                        _pos(name, body, key, "value"),
                        f"{path}: 'children' must be a list of nodes",
                    )
            elif key == "child":
                spec.children.append(self.node(name, body, key, path, depth + 1))
            elif (
                key in self.registry
                and key not in self._ports(spec.type)
                and isinstance(value, (CommentedMap, type(None)))
            ):
                # "Sequence:" then "Sleep: {msec: 1}" on the next line, without the dash: a child
                # written as a parameter.  Say so, and read it as the child it was meant to be.
                self.error(
                    key_pos,
                    f"{path}: '{key}' is a node, written here as a parameter of {spec.type}:"
                    " children go in a list, one '- ' per child"
                    f' ("- {key}: ..." under {spec.type}:)',
                )
                spec.children.append(self.typed_node(name, body, key, path, depth + 1))
            else:
                value_pos = _pos(name, body, key, "value")
                ok, plain = self.value(value)
                if not ok:
                    self.error(value_pos, f"{path}: parameter '{key}': {plain}")
                    spec.refused.add(key)
                    continue
                param = Param(plain, key_pos, value_pos)
                lines = self.lines[name]
                if isinstance(plain, str) and value_pos.line <= len(lines):
                    param.text_pos = text_pos(lines[value_pos.line - 1], value_pos, plain)
                if key not in CONDITIONS:
                    spec.params[key] = param
                elif isinstance(plain, str):
                    spec.conditions[key] = param
                else:
                    self.error(
                        value_pos, f"{path}: '{key}' takes a script (a string), got {plain!r}"
                    )
        if "child" in body and "children" in body:
            self.error(spec.pos, f"{path}: give either 'child' or 'children', not both")

    @staticmethod
    def value(value: Any) -> tuple[bool, Any]:
        """A parameter value as plain Python, or (False, why not)."""
        if isinstance(value, _SCALARS):
            return True, _plain(value)
        if isinstance(value, CommentedSeq):
            if all(isinstance(v, _SCALARS) for v in value):
                return True, [_plain(v) for v in value]
            # one level of nesting, for lists of points (FollowPath's waypoints)
            if all(
                isinstance(v, CommentedSeq) and all(isinstance(x, _SCALARS) for x in v)
                for v in value
            ):
                return True, [[_plain(x) for x in v] for v in value]
            return False, "list items must be numbers, strings, booleans or lists of them"
        if isinstance(value, CommentedMap) and len(value) == 1:
            (key,) = value
            if isinstance(key, str) and value[key] is None:  # {key} unquoted is a YAML mapping
                return True, "{" + key + "}"
        if value is None:
            return False, "no value (empty, or ~: YAML's null)"
        return False, f"expected a number, string, boolean, list or {{key}}, got {shown(value)}"


def parse(
    path: str | Path,
    text: str | None = None,
    registry: Registry = REGISTRY,
    library: bool = False,
) -> tuple[Mission, list[Diagnostic]]:
    """Parse ``path`` (or ``text``, named ``path``) and its includes; returns the model and the
    shape problems found (the model is partial if there are any).  The registry types XML
    attribute values (YAML values carry their own types).  ``library``: several trees and no
    main is a file of trees for others to include (main None), not an error."""
    path = Path(path)
    parser = _Parser(registry)
    header = parser.file(path, text, (path.resolve(),))
    name = str(path)
    if header is None:
        return (
            Mission(name, None, Pos(name, 1, 1), parser.trees, files=sorted(parser.loaded)),
            parser.diagnostics,
        )
    main = header.main
    if not header.has_main:
        own = [t for t in parser.trees.values() if t.pos.file == name]
        if len(own) == 1:  # as BT.CPP: a single tree is the main tree
            main = own[0].id
        elif own and not library:
            key = "main_tree_to_execute" if path.suffix.lower() == ".xml" else "main"
            parser.error(
                header.main_pos,
                f"missing '{key}': which of the {len(own)} trees runs? "
                + ", ".join(t.id for t in own)
                + " (a file of trees for others to include needs none: icedock validate,"
                " fmt, export-xml and import-xml take it as it is)",
            )
    mission = Mission(
        name,
        main,
        header.main_pos,
        parser.trees,
        header.includes,
        header.scenario,
        header.scenario_pos,
        sorted(parser.loaded),
    )
    return mission, parser.diagnostics
