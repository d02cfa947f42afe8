"""Typed ports: what a node reads and writes, declared once and used everywhere.

A port's declaration drives four consumers, so none of them keeps its own list: validation of
mission files (type, range, required), the JSON Schema editors use, ``icedock nodes`` and the
XML export's ``<TreeNodesModel>``.  A port's value in a mission is either a literal, checked against
the port's :class:`PortType` before anything runs, or a blackboard reference ``"{key}"`` (BT.CPP's
syntax; ``{=}`` means "the key named like the port", ``{@key}`` the run's root blackboard), read
and converted when the node is ticked.  In XML a literal is text: :meth:`PortType.from_text` reads
it as the type (and an untyped port as YAML reads a plain scalar), :func:`value_text` writes it.

Ranges live in the type (``Int(min=-1)``) because a range is a property of the values a port
accepts; the unit and description live on the port because they document it.
"""

from __future__ import annotations

import enum
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

from icedock.config import ValueTypeError, check_scalar, did_you_mean, range_text, shown

_KEY = r"@?[A-Za-z_][A-Za-z0-9_]*"
# YAML 1.2 plain scalars (what ruamel reads unquoted): XML attributes are read the same way
_YAML_BOOL = {
    "true": True,
    "True": True,
    "TRUE": True,
    "false": False,
    "False": False,
    "FALSE": False,
}
# numbers as BT.CPP 4 reads an attribute whole (std::from_chars): decimal, a sign only for "-".
# YAML's other forms are refused, not read: BT.CPP reads msec="0x10" as 0 and "1_000" as 1,
# and refuses "+5", so icedock's 16, 1000 and 5 would fly another mission
_BTCPP_INT = re.compile(r"-?[0-9]+")
_BTCPP_FLOAT = re.compile(r"-?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?")
_YAML_SPECIAL_FLOAT = re.compile(r"[-+]?\.(inf|Inf|INF)|\.(nan|NaN|NAN)")  # refused by checks
_REF = re.compile(r"\{(" + _KEY + r"|=)\}")
_BARE_KEY = re.compile(_KEY)
_Real = TypeVar("_Real", int, float)
_T = TypeVar("_T")


class PortValueError(ValueError):
    """A value a port does not accept; the message reads after "parameter 'x': "."""


@dataclass(frozen=True)
class Ref:
    """A blackboard reference ``{key}`` in a port value (``key`` may start with ``@``: root)."""

    key: str

    def __str__(self) -> str:
        return "{" + self.key + "}"


def parse_ref(value: Any, port_name: str) -> Ref | None:
    """``Ref`` if ``value`` is a blackboard reference, else None.

    Raises :class:`PortValueError` for strings that look like a reference but are not one
    (``"{dock id}"``), because silently treating them as literals hides typos.
    """
    if not isinstance(value, str) or not value.startswith("{"):
        return None
    m = _REF.fullmatch(value)
    if m is None:
        if value.endswith("}"):
            raise PortValueError(
                f"invalid blackboard reference {value!r} (expected {{name}}, letters, digits and _)"
            )
        return None
    key = m.group(1)
    return Ref(port_name if key == "=" else key)


def from_text(text: str, port_type: PortType) -> Any:
    """An XML attribute's text as a port's value: braces stay text (a reference, or a broken
    one that :meth:`Port.meaning` will report), anything else is read as ``port_type`` reads
    text (YAML 1.2 plain scalars where the type does not say)."""
    return text if text.startswith("{") and text.endswith("}") else port_type.from_text(text)


def is_key(text: str) -> bool:
    """Whether ``text`` is a blackboard key (``@`` for the root's), as ``{key}`` names one."""
    return _BARE_KEY.fullmatch(text) is not None


def parse_output_key(value: Any, port_name: str) -> Ref:
    """The key an output port writes: ``{key}``, ``{=}`` or, as BT.CPP 4 allows, a bare name."""
    ref = parse_ref(value, port_name)
    if ref is not None:
        return ref
    if isinstance(value, str) and is_key(value):
        return Ref(value)
    raise PortValueError(
        f"an output port takes a blackboard key such as '{{{port_name}}}', got {shown(value)}"
    )


def plain_scalar(text: str) -> Any:
    """``text`` as YAML reads it unquoted: a boolean, an integer, a real, or the text itself;
    a number only in the decimal form BT.CPP reads too (``0x10`` stays text).

    XML attributes are untyped; reading them like YAML plain scalars makes ``value="3"`` in XML
    and ``value: 3`` in YAML the same mission."""
    if text in _YAML_BOOL:
        return _YAML_BOOL[text]
    if _BTCPP_INT.fullmatch(text):
        return int(text)
    if _BTCPP_FLOAT.fullmatch(text):
        return float(text)
    if _YAML_SPECIAL_FLOAT.fullmatch(text):
        return float(text.lower().replace(".inf", "inf").replace(".nan", "nan"))
    return text


def value_text(value: Any) -> str:
    """A literal as text, the inverse of :meth:`PortType.from_text` (XML export)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        # BT.CPP's vector convention "1;2;3"; a list of lists (points) nests with ",": "1,2;3,4"
        return ";".join(
            ",".join(map(value_text, v)) if isinstance(v, (list, tuple)) else value_text(v)
            for v in value
        )
    return repr(value) if isinstance(value, float) else str(value)


def scalar(tp: type[_T], value: Any) -> _T:
    """``config.check_scalar`` for a port: the one scalar check icedock has, its refusal
    as a :class:`PortValueError`."""
    try:
        checked: _T = check_scalar(tp, value)
    except ValueTypeError as exc:
        raise PortValueError(str(exc)) from None
    return checked


def expect(value: Any, kind: type[_T] | tuple[type[_T], ...], expected: str) -> _T:
    """``value`` if it is a ``kind``, else :class:`PortValueError` "expected <expected>, got
    <value>": the test the non-scalar :meth:`PortType.check`\\ s begin with (the scalars go
    through :func:`scalar`)."""
    if not isinstance(value, kind):
        raise PortValueError(f"expected {expected}, got {shown(value)}")
    return value


# --------------------------------------------------------------------------- types
class PortType:
    """The values a port accepts.  ``check`` validates a literal from a mission file;
    ``coerce`` converts what a node finds on the blackboard at tick time (BT.CPP stores strings
    there, e.g. from ``SetBlackboard``, and converts on read: so do we)."""

    if TYPE_CHECKING:
        # Read-only to the type checker: most types set them as class attributes, but Choice
        # and List compute them from their fields (properties), which a plain attribute here
        # would forbid.

        @property
        def name(self) -> str:
            """The type as ``icedock nodes`` and error messages name it."""

        @property
        def cpp_type(self) -> str:
            """The C++ type BT.CPP's <TreeNodesModel> names ("" for untyped ports)."""

    else:
        name = "any"
        cpp_type = ""  # the C++ type BT.CPP's <TreeNodesModel> names ("" for untyped ports)

    def check(self, value: Any) -> Any:
        """``value`` if this type accepts it (possibly normalised), else :class:`PortValueError`."""
        return value

    def coerce(self, value: Any) -> Any:
        """What a node reads from the blackboard, converted: text is parsed, then checked."""
        if isinstance(value, str):
            value = self.from_string(value)
        return self.check(value)

    def from_string(self, text: str) -> Any:
        """A value of this type from text (BT.CPP's ``convertFromString``)."""
        return text

    def schema(self) -> dict[str, Any]:
        """The JSON Schema of a literal of this type ({} for any value)."""
        return {}

    def from_text(self, text: str) -> Any:
        """The literal a text (an XML attribute) stands for: as YAML would read it if this type
        accepts that, else converted by the type (``"1"`` for a bool), else the text itself,
        left for validation to report."""
        plain = plain_scalar(text)
        try:
            self.check(plain)
            return plain
        except PortValueError:
            pass
        try:
            return self.coerce(text)
        except PortValueError:
            return text

    def reads(self, value: Any) -> list[str]:
        """Blackboard entries a literal of this type reads when used (a script's variables)."""
        return []

    def writes(self, value: Any) -> list[str]:
        """Blackboard entries a literal of this type creates when used (a script's ``:=``)."""
        return []

    def assigns(self, value: Any) -> list[str]:
        """Entries a literal of this type sets, which must exist already (a script's ``=``)."""
        return []

    def describe(self) -> str:
        """The type for people: its name and range (``icedock nodes``, the reference)."""
        return self.name


@dataclass(frozen=True)
class _Number(PortType):
    min: float | None = None
    max: float | None = None
    json_type: ClassVar[str]  # the JSON Schema type of the subclass's values

    def _range(self, v: _Real) -> _Real:
        if (self.min is not None and v < self.min) or (self.max is not None and v > self.max):
            raise PortValueError(f"value {v} out of range {range_text(self.min, self.max)}")
        return v

    def schema(self) -> dict[str, Any]:
        s: dict[str, Any] = {"type": self.json_type}
        if self.min is not None:
            s["minimum"] = self.min
        if self.max is not None:
            s["maximum"] = self.max
        return s

    def describe(self) -> str:
        if self.min is None and self.max is None:
            return self.name
        return f"{self.name} in {range_text(self.min, self.max)}"


@dataclass(frozen=True)
class Float(_Number):
    """A real number (C++ ``double``), optionally within ``min``..``max``."""

    name = "float"
    json_type = "number"
    cpp_type = "double"

    def check(self, value: Any) -> float:
        """A finite int or float in range, as a float; a bool is refused, though Python counts it as
        an int."""
        return self._range(scalar(float, value))

    def from_string(self, text: str) -> float:
        """Text as ``float()`` reads it; "nan" and "inf" are then refused by :meth:`check`, and
        "1_0.5" here (``float()``'s 10.5 is BT.CPP's ``std::stod`` 1.0)."""
        if "_" in text:
            raise PortValueError(f"expected a number, got {text!r}")
        try:
            return float(text)
        except ValueError:
            raise PortValueError(f"expected a number, got {text!r}") from None


@dataclass(frozen=True)
class Int(_Number):
    """An integer (C++ ``int``), optionally within ``min``..``max``."""

    name = "int"
    json_type = "integer"
    cpp_type = "int"

    def check(self, value: Any) -> int:
        """An int in range; a bool, or a float even if whole (3.0), is refused."""
        return self._range(scalar(int, value))

    def coerce(self, value: Any) -> Any:
        """As BT.CPP's ``Any::convert`` reads an entry as an int: a whole real (a script's
        arithmetic, ``n := 2 + 1`` is 3.0) is that integer; 2.5 is still refused."""
        if isinstance(value, float) and math.isfinite(value) and value == int(value):
            value = int(value)
        return super().coerce(value)

    def from_string(self, text: str) -> int:
        """Decimal text as BT.CPP's ``convertFromString<int>`` reads it: "3", not "3.0", "0x10"
        or " 3 "."""
        if text != text.strip():
            raise PortValueError(f"expected an integer, got {text!r} (blanks around it)")
        if not _BTCPP_INT.fullmatch(text):  # Python's int() takes "+5" and "1_000"
            raise PortValueError(f"expected an integer, got {text!r}")
        return int(text)


@dataclass(frozen=True)
class Bool(PortType):
    """true or false (C++ ``bool``)."""

    name = "bool"
    cpp_type = "bool"

    def check(self, value: Any) -> bool:
        """A bool only: a number or a string is refused (XML text and blackboard values are
        converted before, by :meth:`from_text` and :meth:`coerce`)."""
        return scalar(bool, value)

    def coerce(self, value: Any) -> Any:
        """As BT.CPP converts an entry to bool: a number is true unless 0, text is parsed."""
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return value != 0  # BT.CPP casts numbers to bool (a script's 1 or 0)
        return super().coerce(value)

    def from_string(self, text: str) -> bool:
        """Text "true" or "1", "false" or "0", in any case and with blanks around."""
        lowered = text.strip().lower()
        if lowered in ("true", "1"):
            return True
        if lowered in ("false", "0"):
            return False
        raise PortValueError(f"expected true or false, got {text!r}")

    def schema(self) -> dict[str, Any]:
        """A JSON boolean."""
        return {"type": "boolean"}


@dataclass(frozen=True)
class Str(PortType):
    """Text (C++ ``std::string``)."""

    name = "str"
    cpp_type = "std::string"

    def check(self, value: Any) -> str:
        """A string, as a plain ``str``."""
        return scalar(str, value)

    def schema(self) -> dict[str, Any]:
        """A JSON string."""
        return {"type": "string"}


# what Scalar accepts, typed so that expect() returns their union (not ``object``)
_SCALARS: tuple[type[str | int | float | bool], ...] = (str, int, float, bool)


@dataclass(frozen=True)
class Scalar(PortType):
    """A string, number or boolean, compared loosely (BT.CPP's Switch compares as text or
    number)."""

    name = "scalar"

    def check(self, value: Any) -> str | int | float | bool:
        """A string, number or bool, unchanged: Switch compares it loosely at tick time."""
        return expect(value, _SCALARS, "a string, number or boolean")

    def schema(self) -> dict[str, Any]:
        """A JSON string, number or boolean."""
        return {"type": ["string", "number", "boolean"]}


@dataclass(frozen=True)
class Choice(PortType):
    """One of a fixed set of strings (an enum)."""

    choices: tuple[str, ...] = ()
    cpp_type = "std::string"

    @property
    def name(self) -> str:
        """The choices joined by "|", as ``icedock nodes`` and messages show the type."""
        return "|".join(self.choices)

    def check(self, value: Any) -> Any:
        """One of the choices exactly (case matters); the error suggests the closest."""
        if value not in self.choices:
            raise PortValueError(
                f"expected one of {', '.join(self.choices)}, got {shown(value)}"
                + did_you_mean(str(value), self.choices)
            )
        return value

    def schema(self) -> dict[str, Any]:
        """A JSON Schema ``enum`` of the choices."""
        return {"enum": list(self.choices)}


@dataclass(frozen=True)
class List(PortType):
    """A list of ``item`` values, optionally of a fixed ``length`` (e.g. a 3-vector of floats)."""

    item: PortType = Float()
    length: int | None = None

    @property
    def cpp_type(self) -> str:
        """``std::vector`` of the item's C++ type, of strings for an untyped item."""
        return f"std::vector<{self.item.cpp_type or 'std::string'}>"

    @property
    def name(self) -> str:
        """``list[<item>]``, with ``*<length>`` when the length is fixed: ``list[float]*4``."""
        n = "" if self.length is None else str(self.length)
        return f"list[{self.item.name}]{n and f'*{n}'}"

    def check(self, value: Any) -> list[Any]:
        """A list or tuple, of ``length`` items if fixed, each checked by the item type (the error
        names the item); returned as a new list."""
        value = expect(value, (list, tuple), "a list")
        if self.length is not None and len(value) != self.length:
            raise PortValueError(f"expected a list of {self.length} items, got {len(value)}")
        out = []
        for i, v in enumerate(value):
            try:
                out.append(self.item.check(v))
            except PortValueError as exc:
                raise PortValueError(f"item {i}: {exc}") from None
        return out

    def from_string(self, text: str, sep: str = ";") -> list[Any]:
        """BT.CPP's vector text, "1;2;3"; in a list of lists the inner ones split on ","
        ("1,2;3,4").  ``sep`` is this level's separator."""
        parts = text.split(sep) if text else []
        if isinstance(self.item, List):
            return [self.item.from_string(part, ",") for part in parts]
        return [self.item.coerce(part) for part in parts]

    def from_text(self, text: str) -> Any:
        """As :meth:`PortType.from_text`, by item: the parts as YAML reads them if the list accepts
        them, else the text converted, else the text itself."""
        parts = text.split(";") if text else []
        items: list[Any]
        if isinstance(self.item, List):
            items = [[plain_scalar(x) for x in part.split(",")] for part in parts]
        else:
            items = [plain_scalar(part) for part in parts]
        try:
            self.check(items)
            return items
        except PortValueError:
            pass
        try:
            return self.from_string(text)
        except PortValueError:
            return text

    def schema(self) -> dict[str, Any]:
        """A JSON array of the item's schema, of exactly ``length`` items if fixed."""
        s: dict[str, Any] = {"type": "array", "items": self.item.schema()}
        if self.length is not None:
            s["minItems"] = s["maxItems"] = self.length
        return s


@dataclass(frozen=True)
class Vector(List):
    """A fixed list of named fields, each of its own type (a 6-D pose: x, y, z, roll, pitch,
    yaw with their own ranges); errors name the field.  Text is BT.CPP's vector, "1;2;3"."""

    fields: tuple[tuple[str, PortType], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", len(self.fields))

    def check(self, value: Any) -> list[Any]:
        """A list or tuple of one value per field, each checked by its field's type."""
        value = expect(value, (list, tuple), f"a list [{', '.join(n for n, _ in self.fields)}]")
        if len(value) != len(self.fields):
            raise PortValueError(f"expected a list of {len(self.fields)} items, got {len(value)}")
        return self._by_field("check", value)

    def from_string(self, text: str, sep: str = ";") -> list[Any]:
        """Each part parsed by its field's type; the count and ranges are :meth:`check`'s, whose
        errors name the field."""
        parts = text.split(sep) if text else []
        if len(parts) != len(self.fields):
            return parts
        return self._by_field("from_string", parts)

    def _by_field(self, method: str, values: Sequence[Any]) -> list[Any]:
        """Each field type's ``method`` (check, from_string) of its value, an error prefixed
        with the field's name."""
        out = []
        for (name, tp), v in zip(self.fields, values, strict=True):
            try:
                out.append(getattr(tp, method)(v))
            except PortValueError as exc:
                raise PortValueError(f"{name}: {exc}") from None
        return out

    def schema(self) -> dict[str, Any]:
        """A JSON array of exactly one item per field, each with its field's schema."""
        n = len(self.fields)
        return {
            "type": "array",
            "prefixItems": [tp.schema() for _, tp in self.fields],
            "minItems": n,
            "maxItems": n,
        }

    def describe(self) -> str:
        """The fields with their types: ``[x: float, z: float in [0, inf), ...]``."""
        return "[" + ", ".join(f"{n}: {tp.describe()}" for n, tp in self.fields) + "]"


ANY = PortType()


# --------------------------------------------------------------------------- ports
@dataclass(frozen=True)
class PortMeaning:
    """A port's value, read (:meth:`Port.meaning`)."""

    writes: str | None  # the entry an output or inout port writes
    reads: str | None  # the entry a reference reads
    is_literal: bool
    literal: Any  # the literal as written, when is_literal


class Direction(enum.Enum):
    """Which way a port's value goes: read by the node, written by it, or both."""

    IN = "input"
    OUT = "output"
    INOUT = "inout"


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


@dataclass(frozen=True)
class Port:
    """One port: BT.CPP's ``InputPort<T>(name, default, description)`` plus a unit."""

    name: str
    type: PortType = ANY
    direction: Direction = Direction.IN
    default: Any = REQUIRED
    unit: str = ""
    description: str = ""
    # the node reads an entry nobody wrote as a value of its own (Node.input_or), so the
    # validator does not ask for a writer
    unwritten_ok: bool = False

    @property
    def required(self) -> bool:
        """Whether the mission must give the port a value (it has no default)."""
        return self.default is REQUIRED

    @property
    def writes(self) -> bool:
        """Whether the node writes the entry the port names (output or inout)."""
        return self.direction is not Direction.IN

    def meaning(self, value: Any, given: bool = True) -> PortMeaning:
        """What ``value`` means for this port — the one reading the executive and the validator
        share: the entry it writes (an output or inout port, when the mission gave it), the
        entry it reads (``"{key}"``; a default may name one too), or a literal (unchecked:
        the caller checks it with ``type.check``, as it reports problems its own way).
        Raises :class:`PortValueError` for a malformed reference or output key."""
        writes = parse_output_key(value, self.name).key if self.writes and given else None
        if self.direction is Direction.OUT:
            return PortMeaning(writes, None, False, None)
        ref = parse_ref(value, self.name)
        if ref is not None:
            return PortMeaning(writes, ref.key, False, None)
        return PortMeaning(writes, None, True, value)

    def spelled(self, value: Any) -> Any:
        """The canonical spelling of a value given for this port: the entry a port writes as
        ``"{key}"`` (BT.CPP 4 also takes the bare name), anything else as given."""
        if not self.writes or parse_ref(value, self.name) is not None:
            return value
        return f"{{{parse_output_key(value, self.name).key}}}"

    def schema(self) -> dict[str, Any]:
        """JSON Schema of the port's value: a literal of its type or a blackboard reference."""
        ref = {"type": "string", "pattern": f"^{_REF.pattern}$"}
        # an unquoted {key} is a YAML mapping {key: null}, which the loader takes as the ref
        bare = {
            "type": "object",
            "minProperties": 1,
            "maxProperties": 1,
            "propertyNames": {"pattern": f"^({_KEY}|=)$"},
            "additionalProperties": {"type": "null"},
        }
        if self.direction is Direction.OUT:
            written = {"type": "string", "pattern": f"^({_REF.pattern}|{_KEY})$"}
            return {"anyOf": [written, bare], "description": self.description}
        literal = self.type.schema()
        out: dict[str, Any] = {"anyOf": [literal, ref, bare]} if literal else {}
        if self.description:
            out["description"] = self.description + (f" [{self.unit}]" if self.unit else "")
        if not self.required:
            out["default"] = self.default
        return out


def input_port(
    name: str,
    type: PortType = ANY,
    default: Any = REQUIRED,
    unit: str = "",
    description: str = "",
    unwritten_ok: bool = False,
) -> Port:
    """An input port; without ``default`` the mission must give it.  ``unwritten_ok``: the
    entry it names may be one nobody writes (the node reads that as a value)."""
    return Port(name, type, Direction.IN, default, unit, description, unwritten_ok)


def output_port(
    name: str, type: PortType = ANY, description: str = "", required: bool = True
) -> Port:
    """An output port; an optional one left unconnected is simply not written."""
    return Port(name, type, Direction.OUT, REQUIRED if required else None, "", description)
