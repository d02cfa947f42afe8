"""The canonical YAML form of a mission (``icedock fmt``), used to compare missions.

One spelling per meaning, so two files that mean the same mission format to the same text:
a node without parameters is its bare type; parameters come as a flow mapping in the order the
node declares its ports (``name`` first, SubTree remappings after, sorted, then the pre/post
conditions in BT.CPP's order), or as a block mapping, one parameter a line, when the flow
mapping would be longer than FLOW_WIDTH or a parameter is a list of lists (a path's rows, each
a flow list on its own line); a control's children
are a list (``Type: [...]``, or ``children:`` after its parameters); a decorator's child is
``child:``; blackboard references are quoted strings, and so are output ports' entries (``x`` is
written ``"{x}"``).  :func:`dump` keeps no comments: it is for comparing and round-tripping
(YAML and XML).  :func:`formatted` is the same text with the source's comments put back, for
``icedock fmt`` to rewrite files in place: a comment on its own line travels with the node,
tree or top-level key on the next line of the source, an end-of-line comment with the node on
its line (or the node before it).  :func:`attached` says which node, tree or the file's head
each comment travels with, for ``export-xml`` to write it there as an XML comment; read back
(``import-xml``, ``fmt`` of an XML file), an XML comment is placed by the same rule, so a
mission's comments survive YAML → XML → YAML where they sit on nodes, trees and the head.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass, field
from typing import Any

from icedock.behaviors.node import CONDITIONS, NodeKind
from icedock.behaviors.registry import REGISTRY, Registry
from icedock.missions.model import Mission, NodeSpec
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.error import YAMLError
from ruamel.yaml.scalarstring import SingleQuotedScalarString
from ruamel.yaml.tokens import CommentToken

# a leaf on one line fits the 100-column width below 12 columns of indentation
FLOW_WIDTH = 88


def _flow(values: list[Any] | dict[str, Any]) -> CommentedSeq | CommentedMap:
    out = CommentedSeq(values) if isinstance(values, list) else CommentedMap(values)
    out.fa.set_flow_style()
    return out


def _one_line(data: Any) -> str:
    yaml = YAML(typ="rt")
    yaml.width = 1 << 16
    out = io.StringIO()
    yaml.dump(data, out)
    return out.getvalue().strip()


def _leaf(node_type: str, params: dict[str, Any]) -> CommentedMap:
    """A leaf with parameters: on one line if it fits, else one parameter a line."""
    rows = any(isinstance(v, list) and any(isinstance(x, list) for x in v) for v in params.values())
    flow = CommentedMap({node_type: _flow(params)})
    if not rows and len(_one_line(flow)) <= FLOW_WIDTH:
        return flow
    block = CommentedMap(
        (k, CommentedSeq(_flow(list(x)) for x in v) if isinstance(v, list) and rows else v)
        for k, v in params.items()
    )
    return CommentedMap({node_type: block})


def _quoted(value: Any) -> Any:
    """A string ruamel would write plain where its own parser then fails (a flow mapping's
    ``?a`` or ``: x``): quoted.  Lists item by item."""
    if isinstance(value, list):
        return [_quoted(v) for v in value]
    if isinstance(value, str) and value[:1] in ("?", ":"):
        return SingleQuotedScalarString(value)
    return value


def _ordered_params(spec: NodeSpec, registry: Registry) -> dict[str, Any]:
    ports = registry[spec.type].ports
    keys = [k for k in ports if k in spec.params] + sorted(k for k in spec.params if k not in ports)
    params: dict[str, Any] = {"name": _quoted(spec.name)} if spec.name else {}
    for k in keys:
        v = spec.params[k].value
        if k in ports:
            v = ports[k].spelled(v)  # x and "{x}" name the same entry: one spelling
        v = _quoted(v)
        params[k] = _flow(list(v)) if isinstance(v, list) else v
    params.update(
        (k, _quoted(spec.conditions[k].value)) for k in CONDITIONS if k in spec.conditions
    )
    return params


def node_data(spec: NodeSpec, registry: Registry = REGISTRY) -> Any:
    """The canonical YAML data of one (validated) node."""
    params = _ordered_params(spec, registry)
    kind = registry[spec.type].kind
    children = [node_data(c, registry) for c in spec.children]
    if kind is NodeKind.DECORATOR:
        body = CommentedMap(params)
        body["child"] = children[0]
        return CommentedMap({spec.type: body})
    if children:
        if not params:
            return CommentedMap({spec.type: CommentedSeq(children)})
        body = CommentedMap(params)
        body["children"] = CommentedSeq(children)
        return CommentedMap({spec.type: body})
    if not params:
        return spec.type
    return _leaf(spec.type, params)


def dump(mission: Mission, registry: Registry = REGISTRY) -> str:
    """The canonical text of the mission's own file (its includes stay references)."""
    data = CommentedMap()
    if mission.scenario is not None:
        data["scenario"] = mission.scenario
    if mission.main is not None:
        data["main"] = mission.main
    if mission.includes:
        data["include"] = CommentedSeq(i.path for i in mission.includes)
    data["trees"] = CommentedMap(
        (t.id, node_data(t.valid_root, registry)) for t in mission.own_trees()
    )
    yaml = YAML(typ="rt")
    yaml.width = 100
    yaml.indent(mapping=2, sequence=4, offset=2)
    out = io.StringIO()
    yaml.dump(data, out)
    return out.getvalue()


# --------------------------------------------------------------------------- comments kept
_TOP_KEY = re.compile(r"^(scenario|main|include|trees)\s*:")


def _is_xml(mission: Mission) -> bool:
    return str(mission.file).lower().endswith(".xml")


def formatted(mission: Mission, source: str, registry: Registry = REGISTRY) -> str:
    """The canonical text (:func:`dump`) with the comments of ``source``, the mission file's
    text (YAML, or XML with its ``<!-- -->`` comments), put back (module docstring).  The
    result reads as the same YAML data as the canonical text; if placing the comments ever
    changed that, they are left out."""
    from icedock.missions import xml  # xml.py writes with this module's attached()

    text = dump(mission, registry)
    comments = xml.comments(source) if _is_xml(mission) else _comments(source)
    if not comments:
        return text
    out = text.splitlines()
    anchors = sorted(_anchors(mission, source.splitlines(), text))  # (source line, output line)
    before: dict[int, list[str]] = {}  # output line -> comment lines to insert above it
    after: dict[int, list[str]] = {}  # output line -> end-of-line comments
    tail: list[str] = []
    for line, comment, eol in comments:
        if eol:
            at = [o for s, o in anchors if s <= line]
            after.setdefault(at[-1] if at else 0, []).append(comment)
            continue
        following = [a for a in anchors if a[0] > line]  # sorted: the first is the next line's
        if following:
            before.setdefault(following[0][1], []).append(comment)
        else:
            tail.append(comment)
    lines: list[str] = []
    for i, code in enumerate(out):
        indent = " " * (len(code) - len(code.lstrip(" ")))
        lines += [indent + c for c in before.get(i, [])]
        lines.append("  ".join([code, *after.get(i, [])]))
    lines += tail
    result = "\n".join(lines) + "\n"
    yaml = YAML(typ="rt")
    try:
        return result if yaml.load(result) == yaml.load(text) else text
    except YAMLError:  # a comment that broke the text (none should): the text without them
        return text


def _comments(source: str) -> list[tuple[int, str, bool]]:
    """(0-based line, text, end-of-line?) of every comment of a YAML text.  ruamel's scanner
    tells which ``#`` start comments (not those in strings); the lines are found in the text,
    as ruamel's marks for comment tokens are not reliable."""
    tokens: list[str] = []

    def gather(x: Any) -> None:
        if isinstance(x, CommentToken):
            tokens.extend(seg.strip() for seg in x.value.split("\n") if seg.strip())
        elif isinstance(x, list | tuple):
            for y in x:
                gather(y)
        elif isinstance(x, dict):
            for y in x.values():
                gather(y)

    # from the scanner's tokens, not the loaded data: ruamel attaches none of a flow
    # mapping's inner comments ({msec: 10, # why) to the data, and fmt -i dropped them
    for token in YAML(typ="rt").scan(source):
        gather(getattr(token, "comment", None))
    known = set(tokens)
    found = []
    for i, line in enumerate(source.splitlines()):
        for m in re.finditer(r"(?:^|\s)(#.*)$", line):
            if m.group(1).strip() in known:
                found.append((i, m.group(1).strip(), bool(line[: m.start(1)].strip())))
                break
    return found


def _anchors(mission: Mission, source_lines: list[str], text: str) -> list[tuple[int, int]]:
    """(source line, output line), 0-based, of every top-level key, tree and node."""
    out_lines = text.splitlines()
    pairs = []
    tops_out = {m.group(1): i for i, s in enumerate(out_lines) if (m := _TOP_KEY.match(s))}
    if _is_xml(mission):  # <root> carries the top-level keys: it stands for the first
        root = next((i for i, s in enumerate(source_lines) if s.lstrip().startswith("<root")), None)
        if root is not None and tops_out:
            pairs.append((root, min(tops_out.values())))
    else:
        tops_src = {m.group(1): i for i, s in enumerate(source_lines) if (m := _TOP_KEY.match(s))}
        pairs += [(tops_src[k], tops_out[k]) for k in tops_src if k in tops_out]
    data = YAML(typ="rt").load(text)
    trees = data["trees"]
    for tree in mission.own_trees():
        pairs.append((tree.pos.line - 1, trees.lc.key(tree.id)[0]))
        root = trees[tree.id]
        line = root.lc.line if isinstance(root, CommentedMap) else trees.lc.value(tree.id)[0]
        _node_anchors(tree.valid_root, root, line, pairs)
    return pairs


def _node_anchors(spec: NodeSpec, value: Any, line: int, pairs: list[tuple[int, int]]) -> None:
    """``spec``'s anchor, written at output ``line`` as ``value``, then its children's."""
    pairs.append((spec.pos.line - 1, line))
    if not isinstance(value, CommentedMap):
        return
    body = value[spec.type]
    if not spec.children:  # a leaf written one parameter a line: each parameter is an anchor
        # written on one line, its parameters all stand for it: a comment between them in the
        # source goes above the node
        flow = body.fa.flow_style()
        keys = {k: p.key_pos for k, p in (spec.params | spec.conditions).items()}
        if spec.name_pos is not None:
            keys["name"] = spec.name_pos
        for k, pos in keys.items():
            if k in body:
                pairs.append((pos.line - 1, line if flow else body.lc.key(k)[0]))
        return
    if isinstance(body, CommentedSeq):
        items = body
    elif "child" in body:
        child = body["child"]
        at = child.lc.line if isinstance(child, CommentedMap) else body.lc.value("child")[0]
        _node_anchors(spec.children[0], child, at, pairs)
        return
    else:
        items = body["children"]
    for i, (child_spec, child) in enumerate(zip(spec.children, items)):
        _node_anchors(child_spec, child, items.lc.item(i)[0], pairs)


@dataclass
class Attached:
    """A YAML mission's comments by what they travel with: the file's head (its top-level
    keys), a tree, a node (by ``id()`` of its spec); each own-line (``before``) or at the end of
    its line (``eol``); ``tail`` after everything.  Texts without their ``#``."""

    before: dict[Any, list[str]] = field(default_factory=dict)
    eol: dict[Any, list[str]] = field(default_factory=dict)
    tail: list[str] = field(default_factory=list)

    HEAD = "head"


def attached(mission: Mission, source: str) -> Attached:
    """Which head, tree or node each comment of the YAML ``source`` travels with, by the rule
    :func:`formatted` places them by (the next line's anchor; at a line's end, that line's
    last)."""
    lines = source.splitlines()
    anchors: list[tuple[int, int, Any]] = [
        (i, -1, Attached.HEAD) for i, s in enumerate(lines) if _TOP_KEY.match(s)
    ]

    def visit(spec: NodeSpec) -> None:
        # a node's parameters stand for it: a comment between them goes above the node
        for at in [spec.pos, *(p.key_pos for p in spec.params.values())]:
            anchors.append((at.line - 1, len(anchors), id(spec)))
        for child in spec.children:
            visit(child)

    for tree in mission.own_trees():
        anchors.append((tree.pos.line - 1, len(anchors), ("tree", tree.id)))
        visit(tree.valid_root)
    anchors.sort(key=lambda a: a[:2])
    out = Attached()
    for line, comment, eol in _comments(source):
        text = comment[1:]
        if eol:
            on = [a[2] for a in anchors if a[0] <= line]
            out.eol.setdefault(on[-1] if on else Attached.HEAD, []).append(text)
            continue
        nxt = next((a[2] for a in anchors if a[0] > line), None)
        if nxt is None:
            out.tail.append(text)
        else:
            out.before.setdefault(nxt, []).append(text)
    return out
