"""BehaviorTree.CPP 4 XML (Groot2's format) into the mission model, and the model back out.

Reading builds the same :class:`~icedock.missions.model.Mission` the YAML loader builds, with
the line and column of every element and attribute, so validation, the executive and the
canonical form do not know which format a mission came from.  The XML side follows BT.CPP's
``src/xml_parsing.cpp`` (``loadDocImpl``, ``VerifyXML``, ``createNodeFromXML``,
``recursivelyCreateSubtree``, ``addNodeModelToXML``):

* ``<root BTCPP_format="4" main_tree_to_execute="...">`` with ``<include path>``,
  ``<BehaviorTree ID>`` (several) and one ``<TreeNodesModel>``;
* a node is ``<Type attr=...>`` or the explicit ``<Action|Condition|Control|Decorator ID=Type>``;
  ``<SubTree ID=Tree>`` runs another tree; ``name`` names a node; the attributes in
  :data:`~icedock.behaviors.node.CONDITIONS` are its pre/post-condition scripts;
* ``<TreeNodesModel>``'s ``<SubTree>`` entries are read as BT.CPP reads them: a port the call
  does not remap takes the model's default, and one without default must be remapped
  (unless ``_autoremap``).  The file's models of other nodes are not used: icedock's registry
  is the authority on its nodes.

Attribute values are text.  A value for a typed port is read as its type; an untyped one
(``SetBlackboard.value``, a SubTree literal, Switch cases) as YAML reads a plain scalar, so
``value="3"`` is the number 3 as ``value: 3`` is in YAML; a number only in decimal, as BT.CPP
reads it (``msec="0x10"`` is refused: BT.CPP reads 0 there, YAML 16).  A YAML *string* that reads as
something else (``value: '2.0'``) cannot be said in BT.CPP XML, which has no types: the
writer lists such attributes in ``_icedock_text="value"``, which BT.CPP ignores (an attribute
starting with ``_`` is not a port) and the reader honours.

Writing produces BT.CPP 4's format: ``<root BTCPP_format="4" main_tree_to_execute>``, one
``<BehaviorTree ID>`` per tree of the file, ports as attributes in declaration order
(SetBlackboard's ``output_key`` as the bare entry name, see :data:`KEY_NAME_PORTS`), and a
``<TreeNodesModel>`` of every registered node BT.CPP does not have built in, with port types,
defaults and descriptions, so Groot2 (and BT.CPP's parser, given nodes registered from that
model) accepts the file, and of every subtree the file calls, with the ports its calls remap,
so Groot2 shows a subtree's ports.
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.parsers import expat
from xml.sax.saxutils import escape

from icedock.behaviors.node import CONDITIONS, NodeKind
from icedock.behaviors.ports import (
    ANY,
    Direction,
    List,
    PortType,
    PortValueError,
    from_text,
    parse_output_key,
    parse_ref,
    value_text,
)
from icedock.behaviors.registry import REGISTRY, Registry
from icedock.config import Diagnostic, InputError
from icedock.missions.canonical import Attached
from icedock.missions.frontend import MAX_DEPTH, FrontEnd
from icedock.missions.model import Include, Mission, NodeSpec, Param, Pos, TreeDef, tree_path

TEXT_HINT = "_icedock_text"  # attributes whose value is text although it reads as a number
BTCPP_METADATA = ("_uid", "_fullpath")  # BT.CPP writes these on exported trees; not ports
EXPLICIT = ("Action", "Condition", "Control", "Decorator")  # <Action ID="Type">
# BT.CPP 4 registers these itself (bt_factory.cpp) and Groot2 knows them: no model is written
BUILTIN_NODES = frozenset(
    {
        "AlwaysFailure",
        "AlwaysSuccess",
        "Delay",
        "Fallback",
        "ForceFailure",
        "ForceSuccess",
        "IfThenElse",
        "Inverter",
        "KeepRunningUntilFailure",
        "Parallel",
        "ParallelAll",
        "Precondition",
        "ReactiveFallback",
        "ReactiveSequence",
        "Repeat",
        "RetryUntilSuccessful",
        "RunOnce",
        "Script",
        "ScriptCondition",
        "Sequence",
        "SequenceWithMemory",
        "SetBlackboard",
        "Sleep",
        "SubTree",
        "Switch2",
        "Switch3",
        "Switch4",
        "Switch5",
        "Switch6",
        "Timeout",
        "WhileDoElse",
    }
)
_PORT_TAGS = {
    Direction.IN: "input_port",
    Direction.OUT: "output_port",
    Direction.INOUT: "inout_port",
}
# BT.CPP 4's SetBlackboard reads output_key with getInput (set_blackboard_node.h): the attribute is
# the *name* of the entry written, and output_key="{x}" would write the entry named by x's value
# (and throw "missing port [output_key]" while x is unset).  Exported as the bare name.
KEY_NAME_PORTS = frozenset({("SetBlackboard", "output_key")})


# --------------------------------------------------------------------------- reading
@dataclass
class _Element:
    tag: str
    attrs: dict[str, str]
    pos: Pos
    offset: int  # of the '<' in the text, to find the attributes' positions
    children: list[_Element] = field(default_factory=list)


class _Source:
    """The XML text with line starts, to turn offsets into positions."""

    def __init__(self, file: str, text: str):
        self.file = file
        self.text = text
        self.data = text.encode("utf-8")
        self.line_starts = [0] + [m.end() for m in re.finditer(rb"\n", self.data)]
        # where each character of several bytes ends (in bytes), with the bytes beyond one a
        # character that the text holds up to there: a byte offset to a character offset
        # without decoding the text before it (which took 109 s for one line of 200 000 nodes)
        self._wide_ends: list[int] = []
        self._extra: list[int] = []
        extra = 0
        for m in re.finditer(r"[^\x00-\x7f]", text):
            extra += len(m.group().encode("utf-8")) - 1
            self._wide_ends.append(m.end() + extra)
            self._extra.append(extra)

    def char_of_byte(self, index: int) -> int:
        """The character offset of byte ``index`` (a character's first byte)."""
        k = bisect.bisect_right(self._wide_ends, index)
        return index - (self._extra[k - 1] if k else 0)

    def pos_of_byte(self, index: int) -> tuple[Pos, int]:
        """The position of byte ``index`` and its offset in characters."""
        line = bisect.bisect_right(self.line_starts, index) - 1
        offset = self.char_of_byte(index)
        column = offset - self.char_of_byte(self.line_starts[line])
        return Pos(self.file, line + 1, column + 1), offset

    def pos_of_char(self, offset: int) -> Pos:
        line = self.text.count("\n", 0, offset)
        start = self.text.rfind("\n", 0, offset) + 1
        return Pos(self.file, line + 1, offset - start + 1)

    def attribute(self, element: _Element, name: str) -> Param:
        """The attribute as a parameter (its text value) with the positions of name and value."""
        value = element.attrs[name]
        m = re.compile(r"(?<![\w:.-])" + re.escape(name) + r"\s*=\s*([\"'])").search(
            self.text, element.offset
        )
        if m is None:  # cannot happen for a parsed attribute; keep the element's position
            return Param(value, element.pos, element.pos)
        key_pos, value_pos = self.pos_of_char(m.start()), self.pos_of_char(m.end())
        verbatim = self.text[m.end() : m.end() + len(value)] == value and "\n" not in value
        return Param(value, key_pos, value_pos, value_pos if verbatim else None)


def _parse_elements(source: _Source) -> _Element:
    """The element tree of the document, each element with its position (expat reports where
    each start tag begins)."""
    parser = expat.ParserCreate(
        encoding="utf-8"
    )  # the text is decoded already; ignore the declaration
    parser.ordered_attributes = True
    stack: list[_Element] = []
    root: list[_Element] = []

    def start(tag: str, attributes: list[str]) -> None:
        pos, offset = source.pos_of_byte(parser.CurrentByteIndex)
        element = _Element(tag, dict(zip(attributes[::2], attributes[1::2])), pos, offset)
        (stack[-1].children if stack else root).append(element)
        stack.append(element)

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda tag: stack.pop()
    parser.Parse(source.data, True)
    return root[0]


# The mission's scenario (YAML's top-level ``scenario:``) as an attribute of <root>: BT.CPP's
# parser reads only the attributes it knows, so the file stays a valid BT.CPP 4 / Groot2 file.
SCENARIO_ATTRIBUTE = "icedock_scenario"


@dataclass
class XmlFile:
    """What one XML file says: its main tree, includes and trees (all positioned)."""

    main: str | None = None
    main_pos: Pos | None = None
    scenario: str | None = None  # icedock's own root attribute (BT.CPP ignores it)
    scenario_pos: Pos | None = None
    includes: list[Include] = field(default_factory=list)
    trees: list[TreeDef] = field(default_factory=list)
    diagnostics: list[Diagnostic] = field(default_factory=list)


@dataclass
class _SubtreeModel:
    defaults: dict[str, str | None]  # port -> default text (None: the call must remap it)
    pos: Pos


class _Reader(FrontEnd):
    def __init__(self, source: _Source, registry: Registry):
        self.source = source
        self.registry = registry
        self.out = XmlFile()
        super().__init__(self.out.diagnostics)
        self.subtree_models: dict[str, _SubtreeModel] = {}

    def document(self, root: _Element) -> XmlFile:
        if root.tag != "root":
            self.error(root.pos, f"the document element must be <root>, got <{root.tag}>")
            return self.out
        version = root.attrs.get("BTCPP_format")
        if version is not None and version != "4":
            self.error(
                self.source.attribute(root, "BTCPP_format").value_pos,
                f'BTCPP_format="{version}": only BehaviorTree.CPP 4\'s format is supported',
            )
        if "main_tree_to_execute" in root.attrs:
            main = self.source.attribute(root, "main_tree_to_execute")
            self.out.main, self.out.main_pos = main.value, main.value_pos
        if SCENARIO_ATTRIBUTE in root.attrs:
            scenario = self.source.attribute(root, SCENARIO_ATTRIBUTE)
            self.out.scenario, self.out.scenario_pos = scenario.value, scenario.value_pos
        models = [e for e in root.children if e.tag == "TreeNodesModel"]
        for extra in models[1:]:
            self.error(extra.pos, "only one <TreeNodesModel> is allowed")
        for model in models[:1]:
            self.read_models(model)
        trees = [e for e in root.children if e.tag == "BehaviorTree"]
        if not trees:  # as YAML's 'trees:' is required (BT.CPP would find no tree to run)
            self.error(
                root.pos, "<root> has no <BehaviorTree>: a mission file needs at least one tree"
            )
        for element in root.children:
            if element.tag == "include":
                self.include(element)
            elif element.tag == "BehaviorTree":
                self.tree(element, len(trees))
            elif element.tag != "TreeNodesModel":
                self.error(
                    element.pos,
                    f"unexpected <{element.tag}> in <root> (expected <BehaviorTree>,"
                    " <include> or <TreeNodesModel>)",
                )
        return self.out

    def include(self, element: _Element) -> None:
        if "ros_pkg" in element.attrs:
            self.error(
                element.pos, "<include ros_pkg=...> needs ROS; give a path relative to this file"
            )
        elif "path" not in element.attrs:
            self.error(element.pos, "<include> needs a path attribute")
        else:
            path = self.source.attribute(element, "path")
            self.out.includes.append(Include(path.value, path.value_pos))

    def read_models(self, models: _Element) -> None:
        for model in models.children:
            if model.tag == "SubTree" and "ID" in model.attrs:
                defaults = {
                    p.attrs["name"]: p.attrs.get("default")
                    for p in model.children
                    if p.tag in _PORT_TAGS.values() and "name" in p.attrs
                }
                self.subtree_models[model.attrs["ID"]] = _SubtreeModel(defaults, model.pos)

    def tree(self, element: _Element, count: int) -> None:
        if "ID" in element.attrs:
            tree_id = element.attrs["ID"]
        elif count == 1:
            tree_id = "BehaviorTree_0"  # BT.CPP's name for an unnamed tree
        else:
            self.error(element.pos, "<BehaviorTree> needs an ID when the file has several trees")
            return
        if len(element.children) != 1:
            self.error(
                element.pos,
                f"{tree_path(tree_id)}: <BehaviorTree> must have exactly 1 child,"
                f" got {len(element.children)}",
            )
            root = None
        else:
            root = self.node(element.children[0], tree_path(tree_id), 0)
        self.out.trees.append(TreeDef(tree_id, root, element.pos))

    def node(self, element: _Element, path: str, depth: int) -> NodeSpec:
        if depth > MAX_DEPTH:
            return self.too_deep(element.pos, path)
        over = self.over_count(element.pos, path)
        if over is not None:
            return over
        node_type = element.tag
        attrs = dict(element.attrs)
        if element.tag in EXPLICIT or element.tag == "SubTree":
            if "ID" not in attrs:
                return self.broken(
                    element.pos, f"{path}/{element.tag}: <{element.tag}> needs an ID attribute"
                )
            if element.tag in EXPLICIT:
                node_type = attrs.pop("ID")
        elif "ID" in attrs:
            self.error(
                self.source.attribute(element, "ID").key_pos,
                f"{path}/{node_type}: attribute ID is not allowed in <{node_type}>",
            )
            attrs.pop("ID")
        spec = NodeSpec(node_type, element.pos, name=attrs.pop("name", None))
        here = f"{path}/{node_type}"
        text = set(attrs.pop(TEXT_HINT, "").split())
        model = self.registry.get(node_type)
        for key in attrs:
            if key in BTCPP_METADATA:
                continue
            param = self.source.attribute(element, key)
            if key in CONDITIONS:
                spec.conditions[key] = param
                continue
            if node_type == "SubTree" and key == "ID":
                key = "id"
            port = model.ports.get(key) if model is not None else None
            if key not in text:
                param.value = _read_value(param.value, port.type if port is not None else ANY)
            spec.params[key] = param
        if node_type == "SubTree":
            self.subtree_defaults(spec, here)
        indexed = model is None or model.kind is not NodeKind.DECORATOR  # as model.walk's paths
        spec.children = [
            self.node(child, f"{here}[{i}]" if indexed else here, depth + 1)
            for i, child in enumerate(element.children)
        ]
        return spec

    def subtree_defaults(self, spec: NodeSpec, path: str) -> None:
        """BT.CPP's SubTree models: unremapped ports take the default, or must be remapped."""
        tree_id = spec.params["id"].value
        model = self.subtree_models.get(tree_id)
        autoremap = "_autoremap" in spec.params and spec.params["_autoremap"].value is True
        if model is None or autoremap:
            return
        for port, default in model.defaults.items():
            if port in spec.params:
                continue
            if default is None:
                self.error(
                    spec.pos,
                    f"{path}: the <TreeNodesModel> of subtree '{tree_id}' (line {model.pos.line})"
                    f" declares port '{port}' without default, and this call does not remap it",
                )
            else:
                spec.params[port] = Param(
                    from_text(default, ANY), model.pos, model.pos, implied=True
                )


def _why_unspelt(value: Any) -> str:
    """Why an untyped port's value cannot be XML text that reads back as itself."""
    if isinstance(value, (list, tuple, dict)):
        return "an untyped port takes text, not a list"
    return (
        "its text would read back as another value (BT.CPP reads inf and nan, YAML .inf and"
        " .nan); give it as a string"
    )


def _read_value(text: str, port_type: PortType) -> Any:
    """An attribute's text as a value of ``port_type``.  Text the type refuses is read as YAML
    reads it unquoted (by item, for a list), so validation says what is wrong with the value
    as it says it for YAML (out of range, too few items), not that text is not a number."""
    value = from_text(text, port_type)
    try:
        port_type.check(value)
    except PortValueError:
        return from_text(text, _shape(port_type))
    return value


def _shape(port_type: PortType) -> PortType:
    """The type's nesting of lists, with any items: reads text as written, by item."""
    return List(_shape(port_type.item)) if isinstance(port_type, List) else ANY


def read(path: str | Path, text: str | None = None, registry: Registry = REGISTRY) -> XmlFile:
    """Parse one XML mission file (not its includes); problems are in ``diagnostics``."""
    name = str(path)
    if text is None:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            return XmlFile(diagnostics=[Diagnostic(name, 1, 1, f"cannot read file: {exc}")])
    source = _Source(name, text)
    try:
        root = _parse_elements(source)
    except expat.ExpatError as exc:
        message = expat.errors.messages.get(exc.code, str(exc))
        return XmlFile(
            diagnostics=[
                Diagnostic(name, exc.lineno, exc.offset + 1, f"XML syntax error: {message}")
            ]
        )
    return _Reader(source, registry).document(root)


# --------------------------------------------------------------------------- writing
# the characters XML 1.0 refuses anywhere in a document (it allows tab, newline and return)
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff]")


def _attr(value: str) -> str:
    return '"' + escape(value, {'"': "&quot;", "\n": "&#10;", "\r": "&#13;", "\t": "&#9;"}) + '"'


def _same(a: Any, b: Any) -> bool:
    """Equal with the same types (True is not 1, 2.0 is not 2)."""
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


class ExportError(InputError):
    """A mission that BT.CPP XML cannot express (bad input for ``export-xml``)."""


def comments(text: str) -> list[tuple[int, str, bool]]:
    """(0-based line, ``#`` text, end-of-line?) of every ``<!-- -->`` comment of an XML text,
    as :func:`icedock.missions.canonical.formatted` places YAML's (an unreadable text has
    none: reading it reports why)."""
    source = _Source("", text)
    parser = expat.ParserCreate(encoding="utf-8")
    found: list[tuple[int, str, bool]] = []

    def comment(data: str) -> None:
        pos, offset = source.pos_of_byte(parser.CurrentByteIndex)
        start = text.rfind("\n", 0, offset) + 1
        body = data[:-1] if data.endswith(" ") else data  # the space before "-->" is the writer's
        eol = bool(text[start:offset].strip())
        # a comment of several lines is several YAML comments, on those lines
        for i, line in enumerate(body.replace(_DASHES_WRITTEN, _DASHES).split("\n")):
            if line.strip() or i == 0:
                text_i = line if i == 0 else " " + line.strip()
                found.append((pos.line - 1 + i, "#" + text_i, eol))

    parser.CommentHandler = comment
    try:
        parser.Parse(source.data, True)
    except expat.ExpatError:
        return []
    return found


# An XML comment cannot hold "--" (a YAML one may: a command's options); written as "-&#45;"
# (a comment's text is not parsed, so the reader turns it back)
_DASHES, _DASHES_WRITTEN = "--", "-&#45;"


def _comment(text: str) -> str:
    """A YAML comment's text (without its ``#``) as an XML comment."""
    return "<!--" + text.replace(_DASHES, _DASHES_WRITTEN) + " -->"


class _Writer:
    def __init__(self, registry: Registry, notes: Attached | None = None):
        self.registry = registry
        self.notes = notes or Attached()
        self.lines: list[str] = []

    def noted(self, key: Any, indent: str, line: str) -> None:
        """``line``, with the comments that travel with ``key`` above it and at its end."""
        self.lines += [indent + _comment(c) for c in self.notes.before.get(key, [])]
        self.lines.append(" ".join([line, *map(_comment, self.notes.eol.get(key, []))]))

    def node(self, spec: NodeSpec, indent: str) -> None:
        model = self.registry[spec.type]
        subtree = model.kind is NodeKind.SUBTREE
        attrs: list[tuple[str, str]] = [("ID", spec.params["id"].value)] if subtree else []
        if spec.name:
            attrs.append(("name", spec.name))
        declared = [k for k in model.ports if k in spec.params and not (subtree and k == "id")]
        text_valued = []
        for key in declared + sorted(k for k in spec.params if k not in model.ports):
            value = spec.params[key].value
            if (spec.type, key) in KEY_NAME_PORTS:
                attrs.append((key, parse_output_key(value, key).key))
                continue
            port_type = model.ports[key].type if key in model.ports else ANY
            text = value_text(value)
            bad = _NOT_XML.search(text)
            if bad is not None:  # XML 1.0 has no spelling of it, not even as &#1;
                pos = spec.params[key].value_pos
                message = (
                    f"{spec.type}: parameter '{key}': control character U+{ord(bad.group()):04X}"
                    " has no XML spelling"
                )
                raise ExportError([Diagnostic(pos.file, pos.line, pos.column, message)])
            if not _same(_read_value(text, port_type), value):  # as _Reader reads it back
                if not isinstance(value, str):
                    pos = spec.params[key].value_pos
                    raise ExportError(
                        [
                            Diagnostic(
                                pos.file,
                                pos.line,
                                pos.column,
                                f"{spec.type}: parameter '{key}': {value!r} has no BT.CPP XML"
                                f" spelling: {_why_unspelt(value)}",
                            )
                        ]
                    )
                text_valued.append(key)
            attrs.append((key, text))
        attrs += [(k, spec.conditions[k].value) for k in CONDITIONS if k in spec.conditions]
        if text_valued:
            attrs.append((TEXT_HINT, " ".join(text_valued)))
        head = f"{indent}<{spec.type}" + "".join(f" {k}={_attr(v)}" for k, v in attrs)
        if not spec.children:
            self.noted(id(spec), indent, head + "/>")
            return
        self.noted(id(spec), indent, head + ">")
        for child in spec.children:
            self.node(child, indent + "  ")
        self.lines.append(f"{indent}</{spec.type}>")

    def models(self, mission: Mission) -> None:
        self.lines.append("  <TreeNodesModel>")
        for tree_id, ports in _subtree_ports(mission).items():
            if not ports:
                self.lines.append(f"    <SubTree ID={_attr(tree_id)}/>")
                continue
            self.lines.append(f"    <SubTree ID={_attr(tree_id)}>")
            self.lines += [f"      <{tag} name={_attr(name)}/>" for name, tag in ports]
            self.lines.append("    </SubTree>")
        for model in self.registry.models():
            if model.id in BUILTIN_NODES or model.kind is NodeKind.SUBTREE:
                continue
            self.lines.append(f"    <{model.kind.value} ID={_attr(model.id)}>")
            for port in model.ports.values():
                attrs = f"name={_attr(port.name)}"
                if port.type.cpp_type:
                    attrs += f" type={_attr(port.type.cpp_type)}"
                if not port.required and port.default is not None:
                    attrs += f" default={_attr(value_text(port.default))}"
                text = port.description + (f" [{port.unit}]" if port.unit else "")
                self.lines.append(
                    f"      <{_PORT_TAGS[port.direction]} {attrs}>{escape(text)}"
                    f"</{_PORT_TAGS[port.direction]}>"
                )
            if model.description:
                self.lines.append(f"      <description>{escape(model.description)}</description>")
            self.lines.append(f"    </{model.kind.value}>")
        self.lines.append("  </TreeNodesModel>")


_SUBTREE_OWN = ("id", "name", "_autoremap")  # a SubTree call's attributes that are not ports


def _subtree_ports(mission: Mission) -> dict[str, list[tuple[str, str]]]:
    """Groot2's models of the subtrees this file calls: the ports every call remaps (a port in
    the model that some call left out would have to take a default there, as BT.CPP reads
    models), as ``inout_port`` when every call passes an entry, else ``input_port``."""
    calls: dict[str, list[NodeSpec]] = {}

    def visit(spec: NodeSpec) -> None:
        if spec.type == "SubTree" and isinstance(spec.params.get("id"), Param):
            calls.setdefault(str(spec.params["id"].value), []).append(spec)
        for child in spec.children:
            visit(child)

    for tree in mission.own_trees():
        visit(tree.valid_root)
    models = {}
    for tree_id, specs in sorted(calls.items()):
        names = set.intersection(*(set(c.params) - set(_SUBTREE_OWN) for c in specs))
        models[tree_id] = [
            (
                name,
                "inout_port"
                if all(parse_ref(c.params[name].value, name) for c in specs)
                else "input_port",
            )
            for name in sorted(names)
        ]
    return models


def include_path(path: str) -> str:
    """BT.CPP includes XML: a YAML include becomes the XML file exported next to it."""
    p = Path(path)
    return str(p.with_suffix(".xml")) if p.suffix.lower() in (".yaml", ".yml") else path


def dump(mission: Mission, registry: Registry = REGISTRY, notes: Attached | None = None) -> str:
    """The mission's own file as BT.CPP 4 XML (includes stay references, as ``.xml`` files),
    with ``notes``, its YAML comments (:func:`~icedock.missions.canonical.attached`), as XML
    comments where they travel."""
    writer = _Writer(registry, notes)
    main = f" main_tree_to_execute={_attr(mission.main)}" if mission.main else ""
    if mission.scenario is not None:
        main += f" {SCENARIO_ATTRIBUTE}={_attr(mission.scenario)}"
    writer.lines.append('<?xml version="1.0" encoding="UTF-8"?>')
    writer.noted(Attached.HEAD, "", f'<root BTCPP_format="4"{main}>')
    writer.lines += [f"  <include path={_attr(include_path(i.path))}/>" for i in mission.includes]
    for tree in mission.own_trees():
        writer.noted(("tree", tree.id), "  ", f"  <BehaviorTree ID={_attr(tree.id)}>")
        writer.node(tree.valid_root, "    ")
        writer.lines.append("  </BehaviorTree>")
    writer.lines += ["  " + _comment(c) for c in writer.notes.tail]
    writer.models(mission)
    writer.lines.append("</root>")
    return "\n".join(writer.lines) + "\n"
