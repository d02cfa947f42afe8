"""BehaviorTree.CPP 4's script language: a tokenizer, a precedence-climbing parser to an AST and
an evaluator working on a node's blackboard :class:`~icedock.behaviors.blackboard.Scope`.

Scripts appear in ``Script``/``ScriptCondition`` (``code``), ``Precondition`` (``if``) and in the
pre/post conditions every node takes (``_skipIf``, ``_onSuccess``...).  They are compiled once, at
validation, so a syntax error is bad input with its column; what only shows while running (an
entry that does not exist, text where a number is needed) raises :class:`ScriptRuntimeError`,
which the node turns into FAILURE with the message.

The grammar and the evaluation rules follow BT.CPP's ``include/behaviortree_cpp/scripting/
operators.hpp`` and ``any_types.hpp`` (the lexy grammar, ``ExprBinaryArithmetic``,
``ExprComparison``, ``ExprAssignment``), from the lowest binding power up:

=================  ============================================  ===============================
level              operators                                     associativity
=================  ============================================  ===============================
assignment         ``:=`` ``=`` ``+=`` ``-=`` ``*=`` ``/=``      none (``a = b = c`` is an error)
conditional        ``c ? a : b``                                 none
logical            ``&&`` ``||`` (one level, as BT.CPP)          left
comparison         ``==`` ``!=`` ``<`` ``>`` ``<=`` ``>=``       chained: ``a < b < c``
operand group      arithmetic: ``+ -`` < ``* /`` < unary ``-``; or bitwise: ``| ^`` < ``&`` <
                   unary ``~ !``; or concatenation ``..`` (mixing groups needs parentheses, as in
                   BT.CPP: ``'x' .. (1 + 2)``)
=================  ============================================  ===============================

Binary operators inside a group are left associative, as the grammar declares (``infix_op_left``):
``10 - 4 - 3`` is 3.  BT.CPP up to 4.8.2 evaluates it right to left (9), a bug of its lexy
operation list fixed upstream (BehaviorTree.CPP issue #1029, PR #1069).

Values are what BT.CPP's ``Any`` holds, as Python values: integer literals are ``int``, every
arithmetic result is a ``float`` (BT.CPP computes in double: ``5 / 2`` is 2.5, ``1 + 2`` is 3.0),
strings are ``str``; ``true``/``false`` are the integers 1 and 0, and comparisons, logic and
``!`` give the reals 1.0 and 0.0, as BT.CPP stores them (so ``'x' .. (1 < 2)`` is
"x1.000000" there and here).  Assignment keeps an existing entry's type, as BT.CPP's
``Any::copyInto``: an integer entry stays an integer, and cannot take 2.5.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NoReturn, cast

from icedock.behaviors.ports import PortType, PortValueError, expect

if TYPE_CHECKING:
    from icedock.behaviors.blackboard import Scope

FLOAT_EPSILON = 1.1920928955078125e-07  # std::numeric_limits<float>::epsilon(): BT.CPP's IsSame
NO_ENUMS: Mapping[str, int] = {}


class ScriptError(PortValueError):
    """A syntax error; ``column`` (1-based) is where in the script text it is."""

    def __init__(self, message: str, column: int):
        super().__init__(f"script error at column {column}: {message}")
        self.reason = message
        self.column = column


class ScriptRuntimeError(Exception):
    """A script fault only visible while running; the node fails with this message."""


# --------------------------------------------------------------------------- tokens
_TOKEN = re.compile(
    r"""
    (?P<space>\s+)
  | (?P<real>[0-9]+(?:\.[0-9]+(?:[eE][-+]?[0-9]+)?|[eE][-+]?[0-9]+))
  | (?P<hex>0[xX][0-9a-fA-F]+)
  | (?P<int>[0-9]+)
  | (?P<name>@?[A-Za-z_][A-Za-z0-9_]*)
  | (?P<string>'[^']*'|"[^"]*")
  | (?P<op>:=|\+=|-=|\*=|/=|==|!=|<=|>=|&&|\|\||\.\.|[-+*/<>!~&|^?:();=])
""",
    re.VERBOSE,
)
_SUFFIX = re.compile(r"[.A-Za-z_]")  # BT.CPP: "invalid suffix on integer/double literal"


@dataclass(frozen=True)
class _Token:
    kind: str  # real, int, name, string, op, end
    text: str
    start: int  # 0-based offset in the script


def _tokenize(text: str) -> list[_Token]:
    tokens: list[_Token] = []
    i = 0
    while i < len(text):
        m = _TOKEN.match(text, i)
        if m is None:
            what = (
                "an unterminated string"
                if text[i] in "'\""
                else f"unexpected character {text[i]!r}"
            )
            raise ScriptError(what, i + 1)
        # every alternative of _TOKEN is a named group, so a match always has one
        kind = cast(str, m.lastgroup)
        if kind in ("real", "int", "hex") and _SUFFIX.match(text, m.end()):
            raise ScriptError(
                f"invalid suffix on number literal {text[m.start() : m.end() + 1]!r}", m.end() + 1
            )
        if kind == "real" and math.isinf(float(m.group())):  # BT.CPP's stod refuses it
            raise ScriptError(f"number literal {m.group()!r} is beyond a double's range", i + 1)
        if kind != "space":
            tokens.append(_Token(kind, m.group(), m.start()))
        i = m.end()
    tokens.append(_Token("end", "", len(text)))
    return tokens


# --------------------------------------------------------------------------- AST
class _Node:
    """An expression; ``evaluate`` returns its value in the environment."""

    def evaluate(self, env: _Env) -> Any:
        raise NotImplementedError

    def names(self) -> tuple[set[str], set[str]]:
        """(entries read, entries written) by the expression."""
        return set(), set()


@dataclass
class _Literal(_Node):
    value: Any

    def evaluate(self, env: _Env) -> Any:
        return self.value


@dataclass
class _Name(_Node):
    name: str

    def evaluate(self, env: _Env) -> Any:
        return env.read(self.name)

    def names(self) -> tuple[set[str], set[str]]:
        return {self.name}, set()


def _merge(*nodes: _Node) -> tuple[set[str], set[str]]:
    reads: set[str] = set()
    writes: set[str] = set()
    for node in nodes:
        r, w = node.names()
        reads |= r
        writes |= w
    return reads, writes


@dataclass
class _Unary(_Node):
    op: str
    operand: _Node

    def evaluate(self, env: _Env) -> Any:
        value = _number(self.operand.evaluate(env), self.op)
        if self.op == "-":
            return -float(value)
        if self.op == "!":
            return float(not value)
        return float(~_integer(value, "~"))

    def names(self) -> tuple[set[str], set[str]]:
        return self.operand.names()


def _kind(value: Any) -> str:
    if isinstance(value, (bool, int, float)):
        return "number"
    if isinstance(value, str):
        return "text"
    return type(value).__name__


def _number(value: Any, op: str) -> float | int | bool:
    if _kind(value) != "number":
        raise ScriptRuntimeError(f"operator '{op}' needs numbers, got {_describe(value)}")
    number: float | int | bool = value  # what _kind calls a number
    return number


def _integral(value: float) -> bool:
    return math.isfinite(value) and value == math.floor(value)


def _integer(value: float, op: str) -> int:
    if not _integral(value):
        raise ScriptRuntimeError(f"operator '{op}' needs integers, got {value!r}")
    return int(value)


def _describe(value: Any) -> str:
    return f"the text {value!r}" if isinstance(value, str) else f"{_kind(value)} {value!r}"


def _text(value: Any) -> str:
    """A value as BT.CPP's ``Any::cast<std::string>`` writes it (std::to_string for doubles)."""
    if isinstance(value, str):
        return value
    if isinstance(value, (bool, int)):
        return str(int(value))
    return f"{value:f}"


def _divide(a: float, b: float) -> float:
    """IEEE division, as C++ doubles: x/0 is ±inf (nan for 0/0), not an exception."""
    if b == 0.0:
        return (
            math.nan
            if a == 0.0 or math.isnan(a)
            else math.copysign(math.inf, a) * math.copysign(1.0, b)
        )
    return a / b


_ARITHMETIC: dict[str, Callable[[float, float], float]] = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
    "/": _divide,
}
_BITWISE: dict[str, Callable[[int, int], int]] = {
    "&": lambda a, b: a & b,
    "|": lambda a, b: a | b,
    "^": lambda a, b: a ^ b,
}


@dataclass
class _Binary(_Node):
    """Arithmetic, bitwise, logic and ``..``: BT.CPP's ``ExprBinaryArithmetic`` (both operands
    are always evaluated: BT.CPP's ``&&`` and ``||`` do not short-circuit)."""

    left: _Node
    op: str
    right: _Node

    def evaluate(self, env: _Env) -> Any:
        a, b = self.left.evaluate(env), self.right.evaluate(env)
        ka, kb = _kind(a), _kind(b)
        if self.op == "..":
            if "text" in (ka, kb) and {ka, kb} <= {"text", "number"}:
                return _text(a) + _text(b)
            raise ScriptRuntimeError(
                f"operator '..' joins text, got {_describe(a)} and {_describe(b)}"
            )
        if ka == kb == "number":
            if self.op in _ARITHMETIC:
                return _ARITHMETIC[self.op](float(a), float(b))
            if self.op in _BITWISE:
                return float(_BITWISE[self.op](_integer(a, self.op), _integer(b, self.op)))
            return float(bool(a) and bool(b) if self.op == "&&" else bool(a) or bool(b))
        if ka == kb == "text" and self.op == "+":
            return a + b
        raise ScriptRuntimeError(
            f"operator '{self.op}' cannot take {_describe(a)} and {_describe(b)}"
        )

    def names(self) -> tuple[set[str], set[str]]:
        return _merge(self.left, self.right)


def _as_number(value: Any, env: _Env) -> float:
    """BT.CPP's ``StringToDouble``: text compared with a number is read as true/false, an enum
    name or a number."""
    if not isinstance(value, str):
        number: float = value  # a number (the callers checked its kind)
        return number
    if value in ("true", "false"):
        return float(value == "true")
    if value in env.enums:
        return float(env.enums[value])
    try:
        return float(value)
    except ValueError:
        raise ScriptRuntimeError(f"cannot use the text {value!r} as a number") from None


_COMPARE: dict[str, Callable[[Any, Any], bool]] = {
    "<": lambda a, b: a < b,
    ">": lambda a, b: a > b,
    "<=": lambda a, b: a <= b,
    ">=": lambda a, b: a >= b,
}


def _compare(op: str, a: Any, b: Any, env: _Env) -> bool:
    ka, kb = _kind(a), _kind(b)
    same: bool
    if ka == kb == "text":
        same = a == b
    elif {ka, kb} <= {"text", "number"}:
        a, b = _as_number(a, env), _as_number(b, env)
        same = abs(a - b) <= FLOAT_EPSILON
    else:
        raise ScriptRuntimeError(f"cannot compare {_describe(a)} with {_describe(b)}")
    if op == "==":
        return same
    if op == "!=":
        return not same
    return _COMPARE[op](a, b)


@dataclass
class _Comparison(_Node):
    operands: list[_Node]
    ops: list[str]

    def evaluate(self, env: _Env) -> float:
        left = self.operands[0].evaluate(env)
        for op, operand in zip(self.ops, self.operands[1:]):
            right = operand.evaluate(env)
            if not _compare(op, left, right, env):
                return 0.0
            left = right
        return 1.0

    def names(self) -> tuple[set[str], set[str]]:
        return _merge(*self.operands)


def truth(value: Any, env: _Env | None = None) -> bool:
    """A script's result as a condition (BT.CPP ``Any::cast<bool>``): numbers are true unless 0."""
    if _kind(value) == "number":
        return bool(value)
    if isinstance(value, str) and env is not None:  # the ternary reads text as a number
        return _as_number(value, env) != 0
    raise ScriptRuntimeError(f"a condition must be a number or a boolean, got {_describe(value)}")


@dataclass
class _Conditional(_Node):
    condition: _Node
    then: _Node
    otherwise: _Node

    def evaluate(self, env: _Env) -> Any:
        branch = self.then if truth(self.condition.evaluate(env), env) else self.otherwise
        return branch.evaluate(env)

    def names(self) -> tuple[set[str], set[str]]:
        return _merge(self.condition, self.then, self.otherwise)


def _convert_into(current: Any, value: Any, key: str) -> Any:
    """``value`` as the type of the entry's ``current`` value (BT.CPP ``Any::copyInto``)."""
    kc, kv = _kind(current), _kind(value)
    if kc == kv == "text":
        return value
    if kc == kv == "number":
        if isinstance(current, float):
            return float(value)
        if isinstance(current, bool) and isinstance(value, bool):
            return value
        if not _integral(value):
            raise ScriptRuntimeError(f"entry '{key}' holds an integer and cannot take {value!r}")
        return int(value)
    raise ScriptRuntimeError(
        f"entry '{key}' holds {_describe(current)} and cannot take {_describe(value)}"
    )


@dataclass
class _Assignment(_Node):
    """``:=`` creates the entry if needed; ``=`` and the compound operators need it to exist."""

    key: str
    op: str
    value: _Node

    def evaluate(self, env: _Env) -> Any:
        if not env.exists(self.key):
            if self.op != ":=":
                raise ScriptRuntimeError(
                    f"'{self.key} {self.op} ...': blackboard entry '{self.key}' does not exist"
                    f" (create it with '{self.key} := ...')"
                )
        value = self.value.evaluate(env)
        current = env.value_or_none(self.key)
        if self.op in (":=", "="):
            if current is None:
                result = value
            elif isinstance(value, str) and _kind(current) == "number":
                result = _as_number(value, env)  # BT.CPP: the entry becomes a double
            else:
                result = _convert_into(current, value, self.key)
        else:
            if current is None:
                raise ScriptRuntimeError(
                    f"'{self.key} {self.op} ...': blackboard entry '{self.key}' has no value yet"
                )
            op = self.op[0]
            if isinstance(value, str) and isinstance(current, str) and op == "+":
                result = current + value
            elif _kind(value) == "number" and _kind(current) == "number":
                result = _convert_into(
                    current, _ARITHMETIC[op](float(current), float(value)), self.key
                )
            else:
                raise ScriptRuntimeError(
                    f"operator '{self.op}' cannot take {_describe(current)} and {_describe(value)}"
                )
        env.write(self.key, result)
        return result

    def names(self) -> tuple[set[str], set[str]]:
        """(entries read, entries created): only ``:=`` creates; the compound operators read
        the entry too; ``=`` writes an entry that must exist (see Program.assigns)."""
        reads, writes = self.value.names()
        if self.op == ":=":
            return reads, writes | {self.key}
        if self.op == "=":
            return reads, writes
        return reads | {self.key}, writes  # updates an entry that must already have a value


# --------------------------------------------------------------------------- parser
_ASSIGN = (":=", "=", "+=", "-=", "*=", "/=")
_COMPARISONS = ("==", "!=", "<", ">", "<=", ">=")
_ARITH_GROUP, _BIT_GROUP, _CONCAT_GROUP = "arithmetic", "bitwise", "'..'"
# '..' is a group of its own (dsl::groups<math_sum, bit_or, string_concat>): BT.CPP 4.8.2 rejects
# `1 + 2 .. 'x'`, `'x' .. 1 + 2` and `'x' .. -1` ("operator cannot be mixed with previous
# operators")
_GROUP_OF = {
    "..": _CONCAT_GROUP,
    "+": _ARITH_GROUP,
    "-": _ARITH_GROUP,
    "*": _ARITH_GROUP,
    "/": _ARITH_GROUP,
    "|": _BIT_GROUP,
    "^": _BIT_GROUP,
    "&": _BIT_GROUP,
}
# binding power of the binary operators inside an operand group (higher binds tighter)
_POWER = {"..": 1, "+": 2, "-": 2, "*": 3, "/": 3, "|": 1, "^": 1, "&": 2}


class _Parser:
    def __init__(self, text: str):
        self.tokens = _tokenize(text)
        self.i = 0

    @property
    def token(self) -> _Token:
        return self.tokens[self.i]

    def at(self, *ops: str) -> bool:
        return self.token.kind == "op" and self.token.text in ops

    def take(self) -> _Token:
        token = self.token
        self.i += 1
        return token

    def fail(self, message: str, token: _Token | None = None) -> NoReturn:
        token = token or self.token
        found = "the end of the script" if token.kind == "end" else repr(token.text)
        raise ScriptError(f"{message}, found {found}", token.start + 1)

    def statements(self) -> list[_Node]:
        if self.token.kind == "end":
            raise ScriptError("empty script", 1)
        out = [self.expression()]
        while self.at(";"):
            self.take()
            out.append(self.expression())  # BT.CPP: no trailing ';'
        if self.token.kind != "end":
            self.fail("expected ';' or the end of the script")
        return out

    def expression(self) -> _Node:
        start = self.token
        left = self.conditional()
        if not self.at(*_ASSIGN):
            return left
        op = self.take().text
        if not isinstance(left, _Name):
            raise ScriptError(
                f"the left side of '{op}' must be a blackboard entry", start.start + 1
            )
        value = self.conditional()
        if self.at(*_ASSIGN):
            self.fail("assignments do not chain: use ';' between them")
        return _Assignment(left.name, op, value)

    def conditional(self) -> _Node:
        condition = self.logical()
        if not self.at("?"):
            return condition
        self.take()
        then = self.expression()
        if not self.at(":"):
            self.fail("expected ':' of the '?' operator")
        self.take()
        otherwise = self.logical()
        if self.at("?"):
            self.fail("nested '?' operators need parentheses")
        return _Conditional(condition, then, otherwise)

    def logical(self) -> _Node:
        left = self.comparison()
        while self.at("&&", "||"):
            op = self.take().text
            left = _Binary(left, op, self.comparison())
        return left

    def comparison(self) -> _Node:
        operands, ops = [self.group()], []
        while self.at(*_COMPARISONS):
            ops.append(self.take().text)
            operands.append(self.group())
        return operands[0] if not ops else _Comparison(operands, ops)

    def group(self) -> _Node:
        """One comparison operand: arithmetic or bitwise operators, never both (BT.CPP's
        ``dsl::groups<math_sum, bit_or, string_concat>``)."""
        left, _ = self.binary(0, None)
        return left

    def binary(self, power: int, group: str | None) -> tuple[_Node, str | None]:
        left, group = self.unary(group)
        while (
            self.token.kind == "op"
            and self.token.text in _GROUP_OF
            and _POWER[self.token.text] > power
        ):
            token = self.take()
            if group is not None and _GROUP_OF[token.text] != group:
                raise ScriptError(
                    f"'{token.text}' mixes {_GROUP_OF[token.text]} and {group} operators:"
                    " add parentheses",
                    token.start + 1,
                )
            group = _GROUP_OF[token.text]
            right, group = self.binary(_POWER[token.text], group)
            left = _Binary(left, token.text, right)
        return left, group

    def unary(self, group: str | None) -> tuple[_Node, str | None]:
        if self.at("-", "!", "~"):
            token = self.take()
            mine = _ARITH_GROUP if token.text == "-" else _BIT_GROUP
            if group is not None and group != mine:
                raise ScriptError(
                    f"'{token.text}' mixes {mine} and {group} operators: add parentheses",
                    token.start + 1,
                )
            operand, group = self.unary(mine)
            return _Unary(token.text, operand), group
        return self.atom(), group

    def atom(self) -> _Node:
        token = self.token
        if token.kind == "int":
            self.take()
            return _Literal(int(token.text))
        if token.kind == "hex":
            self.take()
            return _Literal(int(token.text, 16))
        if token.kind == "real":
            self.take()
            return _Literal(float(token.text))
        if token.kind == "string":
            self.take()
            return _Literal(token.text[1:-1])
        if token.kind == "name":
            self.take()
            if token.text in ("true", "false"):
                return _Literal(int(token.text == "true"))
            return _Name(token.text)
        if self.at("("):
            self.take()
            inner = self.expression()
            if not self.at(")"):
                self.fail("expected ')'")
            self.take()
            return inner
        self.fail("expected a value, a blackboard entry or '('")


# --------------------------------------------------------------------------- running
class _Env:
    """What a script sees: the node's blackboard scope and the registered enums."""

    def __init__(self, scope: Scope, enums: Mapping[str, int]):
        self.scope = scope
        self.enums = enums

    def read(self, name: str) -> Any:
        if name in self.enums:  # BT.CPP looks enums up first, as doubles
            return float(self.enums[name])
        value = self.value_or_none(name)
        if value is None:
            what = "has no value yet" if self.exists(name) else "does not exist"
            raise ScriptRuntimeError(f"blackboard entry '{name}' {what}")
        return value

    def exists(self, name: str) -> bool:
        return self.scope.exists(name)

    def value_or_none(self, name: str) -> Any:
        return self.scope.get(name) if name in self.scope else None

    def write(self, name: str, value: Any) -> None:
        self.scope.set(name, value)


class Program:
    """A compiled script: call it with a scope (and enums) to run it; returns the last
    statement's value.  For the validator's blackboard check: ``reads`` are the entries it
    needs to exist with a value, ``writes`` those it creates (``:=``), ``assigns`` those it
    sets with ``=``, which must exist already (BT.CPP creates an entry only with ``:=`` or
    for a port that names it)."""

    def __init__(self, text: str, statements: list[_Node]):
        self.text = text
        self._statements = statements
        self.reads, self.writes = _merge(*statements)
        self.assigns = {a.key for a in _assignments(statements) if a.op == "="}

    def __call__(self, scope: Scope, enums: Mapping[str, int] = NO_ENUMS) -> Any:
        env = _Env(scope, enums)
        result = None
        for statement in self._statements:
            result = statement.evaluate(env)
        return result


def _assignments(nodes: Any) -> list[_Assignment]:
    """Every assignment in a syntax tree (statements, or a node and its operands)."""
    if isinstance(nodes, list):
        return [a for n in nodes for a in _assignments(n)]
    if not isinstance(nodes, _Node):
        return []
    found: list[_Assignment] = [nodes] if isinstance(nodes, _Assignment) else []
    if dataclasses.is_dataclass(nodes):
        for f in dataclasses.fields(nodes):
            found += _assignments(getattr(nodes, f.name))
    return found


_CACHE: dict[str, Program] = {}


def compile_script(text: str) -> Program:
    """Compile a script; :class:`ScriptError` says what is wrong and at which column.

    Programs are immutable, so one compilation per distinct text is shared."""
    program = _CACHE.get(text)
    if program is None:
        try:
            statements = _Parser(text).statements()
        except RecursionError:  # the parser descends once per parenthesis and operator level
            statements = None
        if statements is None or _depth(statements) > MAX_DEPTH:
            raise ScriptError(
                f"the script nests too deeply: at most {MAX_DEPTH} operations inside each other"
                " (a long chain such as 1 + 1 + ... counts each one)",
                1,
            )
        program = _CACHE[text] = Program(text, statements)
    return program


# Evaluation recurses once per level of the syntax tree, beside the tree's own nesting of
# nodes: far below Python's recursion limit, far above any mission's script.
MAX_DEPTH = 100


def _depth(statements: list[_Node]) -> int:
    """The deepest nesting of operations in the statements (counted without recursing)."""
    deepest, stack = 0, [(s, 1) for s in statements]
    while stack:
        node, depth = stack.pop()
        deepest = max(deepest, depth)
        for f in dataclasses.fields(node):  # type: ignore[arg-type]  # every _Node is one
            value = getattr(node, f.name)
            for child in value if isinstance(value, list) else [value]:
                if isinstance(child, _Node):
                    stack.append((child, depth + 1))
    return deepest


class Script(PortType):
    """A port holding a script; checked by compiling it."""

    name = "script"
    cpp_type = "std::string"

    def check(self, value: Any) -> str:
        """A string that compiles: a syntax error is bad input, with its column, before anything
        runs."""
        text = expect(value, str, "a script (a string)")
        compile_script(text)
        return text

    def reads(self, value: Any) -> list[str]:
        """The entries the script needs to exist with a value (the validator's blackboard check)."""
        return sorted(compile_script(value).reads)

    def writes(self, value: Any) -> list[str]:
        """The entries the script creates with ``:=`` (the validator's blackboard check)."""
        return sorted(compile_script(value).writes)

    def assigns(self, value: Any) -> list[str]:
        """The entries the script sets with ``=``, which must exist already."""
        return sorted(compile_script(value).assigns)

    def schema(self) -> dict[str, Any]:
        """A JSON string; the syntax is checked by :meth:`check`, not the schema."""
        return {"type": "string"}
