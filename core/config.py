"""Typed configuration: YAML files read into dataclasses, errors naming file, line and field.

Every user-facing file (vehicle parameters, scenarios, fault specs, run settings) is a
dataclass tree.  :func:`load` reads the YAML with ruamel (which keeps line and column of every
key), converts each mapping into its dataclass and collects *all* problems — unknown field
(with a "did you mean"), missing field, wrong type, value out of range — before raising one
:class:`InputError`.  Ranges and units live in the field's metadata::

    depth: float = field(default=2.0, metadata={"min": 0.0, "unit": "m"})
"""

from __future__ import annotations

import dataclasses
import datetime
import difflib
import enum
import math
import re
import types
import typing
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq, TaggedScalar
from ruamel.yaml.composer import Composer
from ruamel.yaml.error import MarkedYAMLError


@dataclass(frozen=True)
class Diagnostic:
    """One problem in a user's file; prints as ``file:line:column: message``, the form editors
    jump to."""

    file: str
    line: int  # 1-based
    column: int  # 1-based
    message: str

    def __str__(self) -> str:
        if self.line == 0:  # not in a file: a command-line option, a name
            return f"{self.file}: {self.message}"
        return f"{self.file}:{self.line}:{self.column}: {self.message}"


class InputError(Exception):
    """Bad user input: one or more diagnostics, each with file, line and column."""

    def __init__(self, diagnostics: list[Diagnostic]):
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(str(d) for d in self.diagnostics))


def did_you_mean(word: str, choices) -> str:
    """The " (did you mean 'x'?)" tail of an unknown-name message: the one of ``choices`` that
    differs only in case, else the closest (difflib ratio ≥ 0.6), or "" when none is that
    close."""
    choices = [str(c) for c in choices]
    same = [c for c in choices if c.lower() == str(word).lower() and c != word]
    close = same or difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def range_text(lo: float | None, hi: float | None) -> str:
    """``[0, 5]``, ``[0, inf)``: an open end where there is no bound (inf itself is refused)."""
    return f"{'(-inf' if lo is None else f'[{lo}'}, {'inf)' if hi is None else f'{hi}]'}"


def read_text(path: str | Path) -> str:
    """A user's text file as UTF-8; unreadable or binary content is an :class:`InputError` at
    1:1."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(
            [Diagnostic(str(path), 1, 1, f"cannot read file: {exc.strerror}")]
        ) from None
    except UnicodeDecodeError as exc:
        raise InputError(
            [
                Diagnostic(
                    str(path),
                    1,
                    1,
                    f"cannot read file: not UTF-8 text (byte 0x{exc.object[exc.start]:02x}"
                    f" at offset {exc.start})",
                )
            ]
        ) from None


def shown(value: Any, limit: int = 60) -> str:
    """``repr(value)`` for a message, cut to ``limit`` characters: a value written wrong may be
    a whole subtree of the file, and the message points to its line anyway.  Built to the
    limit, never whole: YAML aliases nest a 700-byte file into 10⁹ items (or into itself)."""
    text = _bounded(value, limit + 1)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _bounded(value: Any, budget: int) -> str:
    """repr(value), or its first ``budget`` characters or more (each container level costs one
    character, so a list holding itself ends)."""
    if isinstance(value, datetime.date):  # YAML reads 2024-01-01 as a date: say it as written
        return f"{value.isoformat()} (a date)"
    if isinstance(value, (dict, list, tuple)):
        is_map = isinstance(value, dict)
        opening, closing = (
            ("{", "}") if is_map else ("[", "]") if isinstance(value, list) else ("(", ")")
        )
        text = opening
        items = value.items() if isinstance(value, dict) else ((None, v) for v in value)
        for i, (key, item) in enumerate(items):
            if len(text) >= budget:
                return text
            text += ", " if i else ""
            if is_map:
                text += _bounded(key, budget - len(text)) + ": "
            text += _bounded(item, budget - len(text))
        return text + closing
    text = repr(value)
    return text[: max(budget, 1)]


def read_yaml(path: str | Path) -> Any:
    """Parse a YAML file keeping positions; syntax errors become an :class:`InputError`."""
    return parse_yaml(read_text(path), str(path))


# ruamel's scanner takes time in the square of the nesting of flow collections (a 6 KB file
# of 3000 [ took 21 s to refuse); a mission's deepest tree (64 nodes, missions.frontend's
# MAX_DEPTH) written all in flow style, {Inverter: {child: ...}}, nests 128 deep
MAX_FLOW_DEPTH = 200
_FLOW = re.compile(r"""[\[\]{}\n#"']""")


def _too_deep(text: str) -> tuple[int, int] | None:
    """(line, column) where ``text`` nests flow collections beyond :data:`MAX_FLOW_DEPTH`,
    else None.  Brackets in quoted text and comments do not count: a quote opens only where a
    scalar may start (after a blank, a bracket, ``,`` or ``:``), so "the vehicle's" opens none."""
    depth, line, line_start, i = 0, 1, 0, 0
    while (m := _FLOW.search(text, i)) is not None:
        c, i = m.group(), m.end()
        if c == "\n":
            line, line_start = line + 1, i
        elif c == "#" and (i == 1 or text[i - 2] in " \t\n"):  # a comment: to its line's end
            end = text.find("\n", i)
            i = len(text) if end < 0 else end
        elif c in "\"'":
            if i > 1 and text[i - 2] not in " \t\n[{,:":
                continue
            end = text.find(c, i)
            while c == '"' and end > 0 and text[end - 1] == "\\":  # an escaped quote
                end = text.find(c, end + 1)
            i = len(text) if end < 0 else end + 1
            line += text.count("\n", m.start(), i)
            line_start = text.rfind("\n", 0, i) + 1
        elif c in "[{":
            depth += 1
            if depth > MAX_FLOW_DEPTH:
                return line, m.start() - line_start + 1
        else:
            depth = max(depth - 1, 0)
    return None


def parse_yaml(text: str, name: str, composer: type[Composer] | None = None) -> Any:
    """Parse YAML text keeping positions (with ruamel's ``composer`` class if given); syntax
    errors become an :class:`InputError` at ``name``."""
    deep = _too_deep(text)
    if deep is not None:
        line, col = deep
        message = f"YAML error: nested deeper than {MAX_FLOW_DEPTH} [ or {{ here"
        message += ": not a file icedock reads"
        raise InputError([Diagnostic(name, line, col, message)])
    yaml = YAML(typ="rt")
    if composer is not None:
        yaml.Composer = composer
    try:
        document = yaml.load(text)
    except MarkedYAMLError as exc:
        mark, message = exc.problem_mark or exc.context_mark, exc.problem or str(exc)
        at_end = exc.problem_mark is not None and exc.problem_mark.index >= len(text.rstrip())
        if at_end and exc.context_mark is not None and exc.context:
            # the file ended inside something (a { or " never closed): point where it opened,
            # not past the last line
            mark, message = exc.context_mark, f"{message} {exc.context} that starts here"
        line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
        raise InputError([Diagnostic(name, line, col, f"YAML syntax error: {message}")]) from None
    except RecursionError:  # ruamel composes nested nodes recursively
        raise InputError(
            [Diagnostic(name, 1, 1, "YAML error: nested too deeply to read (hundreds of levels)")]
        ) from None
    except Exception as exc:  # ruamel raises a few unmarked errors (duplicate keys)
        raise InputError([Diagnostic(name, 1, 1, f"YAML error: {exc}")]) from None
    return _untagged(document, name)


_STR_TAG = "tag:yaml.org,2002:str"


def _untagged(document: Any, name: str) -> Any:
    """``document`` with each ``!!str`` value a plain string; any other explicit tag (``!x``)
    is an error at it: icedock's files hold plain values, and ruamel kept a tagged one as an
    object no field takes (or, on a mapping, dropped the tag unsaid).  Each node is visited
    once, as an alias names the same one again (a file of nested aliases is not expanded)."""
    src, seen = Source(name), set()
    nodes: list[tuple[Any, Any]] = [(None, None)]
    while nodes:
        parent, key = nodes.pop()
        node = document if parent is None else parent[key]
        tag = getattr(getattr(node, "tag", None), "value", None)
        if isinstance(node, TaggedScalar) and tag == _STR_TAG:
            if parent is None:
                return str(node.value)
            parent[key] = str(node.value)
        elif tag is not None:
            shown_tag = tag.replace("tag:yaml.org,2002:", "!!")
            src.error(parent, key, f"YAML tag '{shown_tag}' is not read: write the value plainly")
        if isinstance(node, (CommentedMap, CommentedSeq)) and id(node) not in seen:
            seen.add(id(node))
            keys = list(node) if isinstance(node, dict) else range(len(node))
            nodes += [(node, k) for k in reversed(keys)]  # in the file's order
    src.raise_if_any()
    return document


class Source:
    """Where a YAML node came from, for diagnostics."""

    def __init__(self, file: str):
        self.file = file
        self.diagnostics: list[Diagnostic] = []

    def position(self, node: Any, key: Any = None) -> tuple[int, int]:
        """1-based (line, column) of ``node[key]``, else of ``node``; (1, 1) if ruamel kept none."""
        lc = getattr(node, "lc", None)
        if lc is None:
            return (1, 1)
        try:
            if key is not None and isinstance(node, CommentedMap):
                line, col = lc.key(key)
            elif key is not None and isinstance(node, CommentedSeq):
                line, col = lc.item(key)
            else:
                line, col = lc.line, lc.col
        except (KeyError, IndexError, TypeError):
            line, col = lc.line, lc.col
        if line is None or col is None:  # a node ruamel made, not read (an empty document)
            return (1, 1)
        return (line + 1, col + 1)

    def error(self, node: Any, key: Any, message: str) -> None:
        """Note a problem at ``node[key]``; collected, not raised, so one load reports them all."""
        line, col = self.position(node, key)
        self.diagnostics.append(Diagnostic(self.file, line, col, message))

    def raise_if_any(self) -> None:
        """Raise every problem noted so far as one :class:`InputError`; nothing if there is none."""
        if self.diagnostics:
            raise InputError(self.diagnostics)


_MISSING = object()


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in typing.get_args(tp))
    if isinstance(tp, type):
        if issubclass(tp, enum.Enum):
            return " | ".join(repr(m.value) for m in tp)
        return {float: "number", int: "integer", str: "string", bool: "boolean"}.get(
            tp, tp.__name__
        )
    return str(tp).replace("typing.", "")


class ValueTypeError(ValueError):
    """A value of the wrong kind; the message reads "expected …, got …"."""


def check_scalar(tp: type, value: Any) -> Any:
    """The one check of a scalar written in a user's file, for configuration fields and
    mission ports alike: ``bool`` takes a bool only; ``int`` an int but not a bool; ``float``
    a finite int or float but not a bool (returned as float); ``str`` a string.  Anything else
    raises :class:`ValueTypeError`."""
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise ValueTypeError(f"expected true or false, got {shown(value)}")
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            if not -(2**63) <= value < 2**63:  # what numpy, MuJoCo and the logs carry
                raise ValueTypeError(f"expected an integer within ±2^63, got {shown(value)}")
            return int(value)
        raise ValueTypeError(f"expected an integer, got {shown(value)}")
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueTypeError(f"expected a number, got {shown(value)}")
        try:  # an integer of 400 digits is no float (math.isfinite overflows on it)
            number = float(value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            raise ValueTypeError(f"expected a finite number, got {shown(value)}")
        return number
    if tp is str:
        if isinstance(value, str):
            return str(value)
        raise ValueTypeError(f"expected a string, got {shown(value)}")
    raise TypeError(f"not a scalar type: {tp!r}")


SCALARS = (bool, int, float, str)


def convert(tp: Any, value: Any, src: Source, parent: Any, key: Any, where: str) -> Any:
    """Convert ``value`` (at ``parent[key]``) to type ``tp``, recording problems in ``src``.

    Returns ``_MISSING`` when the value could not be converted.
    """
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)

    def bad(msg: str):
        src.error(parent, key, f"{where}: {msg}")
        return _MISSING

    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        non_none = [a for a in args if a is not type(None)]
        if len(non_none) == 1:
            return convert(non_none[0], value, src, parent, key, where)
        return bad(f"unsupported union type {tp}")
    if tp is Any:
        return value
    if origin is typing.Literal:
        if value in args:
            return value
        return bad(
            f"expected one of {_type_name(tp)}, got {shown(value)}"
            + did_you_mean(str(value), map(str, args))
        )
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        for member in tp:
            if member.value == value:
                return member
        return bad(
            f"expected one of {_type_name(tp)}, got {shown(value)}"
            + did_you_mean(str(value), [str(m.value) for m in tp])
        )
    if tp in SCALARS:
        try:
            return check_scalar(tp, value)
        except ValueTypeError as exc:
            return bad(str(exc))
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            return bad(f"expected a list, got {shown(value)}")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                return bad(f"expected a list of {len(args)} items, got {len(value)}")
            item_types = list(args)
        else:
            item_types = [args[0] if args else Any] * len(value)
        out = [
            convert(t, v, src, value, i, f"{where}[{i}]")
            for i, (t, v) in enumerate(zip(item_types, value))
        ]
        if any(o is _MISSING for o in out):
            return _MISSING
        return tuple(out) if origin is tuple else out
    if origin is dict:
        if not isinstance(value, dict):
            return bad(f"expected a mapping, got {shown(value)}")
        vt = args[1] if args else Any
        entries = {str(k): convert(vt, v, src, value, k, f"{where}.{k}") for k, v in value.items()}
        return _MISSING if any(o is _MISSING for o in entries.values()) else entries
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):  # a hint is a class, not an instance
        return build(tp, value, src, where, parent, key)
    return bad(f"unsupported type {tp}")


def known_fields(node: Mapping[Any, Any], fields: Collection[str], src: Source, label: str) -> bool:
    """Report each key of ``node`` not among ``fields`` ("unknown field", with the closest name);
    whether all were known."""
    unknown = [k for k in node if k not in fields]
    for k in unknown:
        src.error(node, k, f"{label}: unknown field '{k}'" + did_you_mean(str(k), fields))
    return not unknown


def build(
    cls: type, node: Any, src: Source, where: str = "", parent: Any = None, key: Any = None
) -> Any:
    """Build dataclass ``cls`` from mapping ``node``; problems go to ``src``."""
    label = where or cls.__name__
    if node is None:
        node = CommentedMap()
    if not isinstance(node, dict):
        src.error(
            parent if parent is not None else node,
            key,
            f"{label}: expected a mapping, got {shown(node)}",
        )
        return _MISSING
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    kwargs: dict[str, Any] = {}
    ok = known_fields(node, fields, src, label)
    for name, f in fields.items():
        path = f"{label}.{name}" if label else name
        if name not in node:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                src.error(node, None, f"{label}: missing required field '{name}'")
                ok = False
            continue
        value = convert(hints[name], node[name], src, node, name, path)
        if value is _MISSING:
            ok = False
            continue
        bad = out_of_range(f, value, path)
        for message in bad:
            src.error(node, name, message)
        if bad:
            ok = False
            continue
        kwargs[name] = value
    if not ok:
        return _MISSING
    try:
        obj = cls(**kwargs)
    except (ValueError, TypeError) as exc:  # __post_init__ cross-field checks
        for message in exc.messages if isinstance(exc, Problems) else [str(exc)]:
            src.error(*_named_by(message, node, fields), f"{label}: {message}")
        return _MISSING
    return obj


class Problems(ValueError):
    """Several problems a ``__post_init__`` found, each ``"field: why"``: all reported, each at
    its field, rather than the first alone."""

    def __init__(self, messages: list[str]):
        self.messages = list(messages)
        super().__init__("; ".join(self.messages))


def _named_by(message: str, node: Any, fields: Any) -> tuple[Any, Any]:
    """(node, key) where a cross-field check's ``"field: why"`` points: that field's line;
    ``field[i]: why`` an item of the list, ``field.name: why`` an entry of the mapping (a tag,
    a named start); the node's own line for anything else."""
    named = message.split(":", 1)[0]
    match = re.fullmatch(r"(\w+)(?:\[(\d+)\]|\.([\w.-]+))?", named)
    if match is None or match[1] not in fields or match[1] not in node:
        return node, None
    field, index, key = match.groups()
    inner = node[field]
    if index is not None and isinstance(inner, list) and int(index) < len(inner):
        return inner, int(index)
    if key is not None and isinstance(inner, dict) and key in inner:
        return inner, key
    return node, field


def out_of_range(f: dataclasses.Field, value: Any, path: str) -> list[str]:
    """A message for each number of ``value`` (a number, or each of a vector's) outside the
    ``min``/``max`` of field ``f``'s metadata; NaN is outside any range."""
    lo, hi = f.metadata.get("min"), f.metadata.get("max")
    if lo is None and hi is None:
        return []
    items = [(path, value)] if _is_number(value) else []
    if isinstance(value, (tuple, list)) and all(_is_number(v) for v in value):
        items = [(f"{path}[{i}]", v) for i, v in enumerate(value)]
    unit = f" {f.metadata['unit']}" if "unit" in f.metadata else ""
    return [
        f"{p}: value {v}{unit} out of range {range_text(lo, hi)}"
        for p, v in items
        if (lo is not None and not v >= lo) or (hi is not None and not v <= hi)
    ]


class Ranged:
    """Base of a configuration dataclass whose fields' ``min``/``max`` metadata hold however it
    is made: loaded from YAML (:func:`build` says each bad field with its line first) or built
    in Python, where the first value out of range raises ValueError naming its field (a
    damping mismatch of 1.5 gave negative damping; a control rate of 0 a ZeroDivisionError).
    A subclass with its own ``__post_init__`` calls this one first."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]  # on dataclasses only
            bad = out_of_range(f, getattr(self, f.name), f.name)
            if bad:
                raise ValueError(f"{type(self).__name__}.{bad[0]}")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def load(cls: type, path: str | Path, section: str | None = None) -> Any:
    """Read ``path`` (optionally one top-level ``section`` of it) into dataclass ``cls``."""
    src = Source(str(path))
    node = read_yaml(path)
    parent = None
    if section is not None:
        if not isinstance(node, dict) or section not in node:
            raise InputError(
                [Diagnostic(str(path), 1, 1, f"missing top-level section '{section}'")]
            )
        parent, node = node, node[section]  # a section that is no mapping: the error is at it
    obj = build(cls, node, src, parent=parent, key=section)
    src.raise_if_any()
    return obj


def load_text(cls: type, text: str, name: str = "<string>") -> Any:
    """As :func:`load`, from a string (tests, inline configs)."""
    src = Source(name)
    obj = build(cls, parse_yaml(text, name), src)
    src.raise_if_any()
    return obj
