"""BT.CPP 4's script language and the pre/post conditions every node takes."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from bt_scripted import TEST_REGISTRY
from icedock.behaviors.blackboard import Scope
from icedock.behaviors.node import Status
from icedock.behaviors.script import MAX_DEPTH, ScriptError, ScriptRuntimeError, compile_script
from icedock.config import InputError
from icedock.missions import load
from icedock.missions.executive import Executive


@pytest.fixture
def scope():
    s = Scope.for_run()
    yield s
    s.clear()


def run(scope, text, enums=None):
    return compile_script(text)(scope, enums or {})


@pytest.mark.parametrize(
    "text, value",
    [
        ("2 + 3 * 4", 14.0),
        ("(2 + 3) * 4", 20.0),
        ("10 - 4 - 3", 3.0),  # left associative
        ("12 / 3 / 2", 2.0),
        ("-2 * 3", -6.0),
        ("7 / 2", 3.5),  # BT.CPP computes in double
        ("1 / 0", float("inf")),  # as C++ doubles, not an exception
        ("3", 3),  # an integer literal stays an integer
        ("0x1F", 31),
        ("1e3", 1000.0),
        ("'a' + 'b'", "ab"),
        ("'n=' .. 3", "n=3"),
        ("'x' .. 2.5", "x2.500000"),  # std::to_string
        ("(1 + 2) .. 'x'", "3.000000x"),  # '..' and arithmetic only mix with parentheses
        ("1 < 2 < 3", 1.0),  # chained; BT.CPP stores a comparison as 1.0 or 0.0
        ("3 > 2 > 1", 1.0),
        ("0.1 + 0.2 == 0.3", 1.0),  # float epsilon
        ("'abc' < 'abd'", 1.0),
        ("'3' == 3", 1.0),  # text read as a number against a number
        ("true || true && false", 0.0),  # one precedence level, left to right
        ("!false && true", 1.0),
        ("6 & 3 | 8", 10.0),
        ("~0", -1.0),
        ("2 > 1 ? 'yes' : 'no'", "yes"),
        ("0 ? 1 : 2", 2),
        ("true", 1),  # BT.CPP's true and false are the integers 1 and 0
        ("'x' .. (1 < 2)", "x1.000000"),
        ("'x' .. true", "x1"),
    ],
)
def test_expressions(scope, text, value):
    result = run(scope, text)
    assert result == value and type(result) is type(value)


def test_assignment_rules(scope):
    run(scope, "x := 3; x += 1")
    assert scope.get("x") == 4 and type(scope.get("x")) is int  # the entry keeps its integer type
    run(scope, "y := 7.0; y /= 2; s := 'a'; s += 'b'; x = 10")
    assert (scope.get("y"), scope.get("s"), scope.get("x")) == (3.5, "ab", 10)
    with pytest.raises(ScriptRuntimeError, match="blackboard entry 'missing' does not exist.*:="):
        run(scope, "missing = 1")
    with pytest.raises(ScriptRuntimeError, match="entry 'x' holds an integer and cannot take 2.5"):
        run(scope, "x = 2.5")
    with pytest.raises(ScriptRuntimeError, match="entry 's' holds the text"):
        run(scope, "s = 1")
    with pytest.raises(ScriptRuntimeError, match="does not exist"):
        run(scope, "z + 1")
    with pytest.raises(ScriptRuntimeError, match="'-' cannot take the text"):
        run(scope, "s - 1")
    assert (
        run(scope, "x = '12'") == 12.0
    )  # BT.CPP reads the text as a number (the entry becomes real)


def test_enums_come_before_entries(scope):
    enums = {"DOCKING": 2}
    scope.set("DOCKING", "shadowed")
    assert run(scope, "mode := DOCKING; mode == 2 && 'DOCKING' == 2", enums) == 1.0
    assert scope.get("mode") == 2.0


def test_declared_entries_exist_for_assignment(scope):
    scope.declare("ms")  # what a port {ms} does when the tree is built
    assert run(scope, "ms = 5") == 5
    with pytest.raises(ScriptRuntimeError, match="'later' has no value yet"):
        scope.declare("later")
        run(scope, "later + 1")


@pytest.mark.parametrize(
    "text, column, message",
    [
        ("", 1, "empty script"),
        ("x :=", 5, "expected a value"),
        ("x := 3;", 8, "expected a value"),  # BT.CPP: no trailing ';'
        ("1 := 2", 1, "left side of ':=' must be a blackboard entry"),
        ("a = b = c", 7, "assignments do not chain"),
        ("a + 1 & 2", 7, "mixes bitwise and arithmetic"),
        ("!a + 1", 4, "mixes arithmetic and bitwise"),
        ("1 + 2 .. 'x'", 7, "mixes '..' and arithmetic"),  # as BT.CPP 4.8.2's parser
        ("'x' .. -1", 8, "mixes arithmetic and '..'"),
        ("a ? b : c ? d : e", 11, "nested '?'"),
        ("3abc", 2, "invalid suffix"),
        ("x := 1e400", 6, "beyond a double's range"),  # BT.CPP's stod refuses it (an audit)
        ("x := 'abc", 6, "unterminated string"),
        ("x := 2 $ 3", 8, "unexpected character '$'"),
        ("(1 + 2", 7, "expected ')'"),
        ("x == 1 y", 8, "expected ';' or the end"),
    ],
)
def test_syntax_errors_give_the_column(text, column, message):
    with pytest.raises(ScriptError) as exc:
        compile_script(text)
    assert exc.value.column == column and message in exc.value.reason


def test_reads_and_writes_for_validation():
    program = compile_script("a := b + 1; c += 2; d = e")
    assert program.reads == {"b", "c", "e"} and program.writes == {"a"}
    assert program.assigns == {"d"}  # '=' needs 'd' to exist: created elsewhere, or a port's


def write(tmp_path: Path, text: str, name: str = "m.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def problems(path: Path) -> list[tuple[int, int, str]]:
    with pytest.raises(InputError) as exc:
        load(path, TEST_REGISTRY)
    return [(d.line, d.column, d.message) for d in exc.value.diagnostics]


def test_syntax_errors_are_found_at_validation_at_their_character(tmp_path):
    path = write(
        tmp_path,
        """\
        trees:
          Main:
            Sequence:
              - Script: {code: "x := 1 +"}
              - AlwaysSuccess: {_skipIf: 'x == = 2'}
              - Precondition: {if: "x >", child: AlwaysSuccess}
              - ScriptCondition:
                  code: >-
                    x ==
        """,
    )
    assert problems(path) == [
        (
            4,
            33,
            "trees.Main/Sequence[0]/Script: parameter 'code': script error at column 9: "
            "expected a value, a blackboard entry or '(', found the end of the script",
        ),
        (
            5,
            40,
            "trees.Main/Sequence[1]/AlwaysSuccess: _skipIf: script error at column 6: "
            "expected a value, a blackboard entry or '(', found '='",
        ),
        (
            6,
            32,
            "trees.Main/Sequence[2]/Precondition: parameter 'if': script error at column 4: "
            "expected a value, a blackboard entry or '(', found the end of the script",
        ),
        # a folded scalar is not the text verbatim: the value's position, the column in the message
        (
            8,
            17,
            "trees.Main/Sequence[3]/ScriptCondition: parameter 'code': script error at column 5: "
            "expected a value, a blackboard entry or '(', found the end of the script",
        ),
    ]


def test_script_entries_are_checked_like_references(tmp_path):
    path = write(
        tmp_path,
        """\
        trees:
          Main:
            Sequence:
              - Script: {code: "total := 0"}
              - Script: {code: "totl += 1; y := count"}
              - AlwaysSuccess: {_onSuccess: "done := total"}
        """,
    )
    assert [m for _, _, m in problems(path)] == [
        "trees.Main/Sequence[1]/Script: parameter 'code': "
        "blackboard entry 'count' is never written",
        "trees.Main/Sequence[1]/Script: parameter 'code': "
        "blackboard entry 'totl' is never written"
        " (did you mean 'total'?)",
    ]


def test_condition_attributes_are_checked(tmp_path):
    path = write(tmp_path, "trees:\n  Main: {AlwaysSuccess: {_skipif: 'true', _while: 3}}\n")
    assert problems(path) == [
        (2, 26, "trees.Main/AlwaysSuccess: unknown parameter '_skipif' (did you mean '_skipIf'?)"),
        (2, 51, "trees.Main/AlwaysSuccess: '_while' takes a script (a string), got 3"),
    ]


def tick_all(tmp_path, text, ticks, **kwargs):
    mission = load(write(tmp_path, text), TEST_REGISTRY)
    trace: list[str] = []
    with Executive(mission, registry=TEST_REGISTRY, trace=trace, **kwargs) as ex:
        statuses = [ex.tick().value for _ in range(ticks)]
        return statuses, list(trace), ex.blackboard(), [d.message for d in ex.faults]


def test_skip_if_is_checked_only_when_starting_while_every_tick(tmp_path):
    """BT.CPP checkPreConditions: _skipIf is evaluated when the node starts (IDLE), _while also
    while it runs; a false _while halts the running node, which is then SKIPPED."""
    statuses, trace, board, _ = tick_all(
        tmp_path,
        """\
        trees:
          Main:
            Sequence:
              - Script: {code: "stop := false"}
              - Parallel:
                  - Scripted: {id: Skip, script: [RUNNING], _skipIf: "stop"}
                  - Scripted: {id: While, script: [RUNNING], _while: "!stop", \
_onHalted: "halted := true"}
                  - Sequence:
                      - Scripted: {id: Wait, script: [RUNNING, SUCCESS]}
                      - Script: {code: "stop := true"}
                      - Scripted: {id: Hold, script: [RUNNING]}
        """,
        3,
    )
    assert statuses == ["RUNNING", "RUNNING", "RUNNING"]
    assert trace == [
        "Skip",
        "While",
        "Wait",
        "Skip",
        "While",
        "Wait",
        "Hold",
        "Skip",
        "While.halt",
        "Hold",
    ]
    assert board == {"stop": True, "halted": True}


def test_runtime_script_error_fails_the_node_with_the_key(tmp_path):
    statuses, _, board, faults = tick_all(
        tmp_path,
        """\
        trees:
          Main:
            Fallback:
              - Script: {code: "count = 1"}
              - Script: {code: "count := 0"}
        """,
        1,
    )
    assert statuses == ["SUCCESS"] and board == {"count": 0}
    assert faults == [
        "trees.Main/Fallback[0]/Script: parameter 'code': 'count = ...': blackboard entry 'count'"
        " does not exist (create it with 'count := ...')"
    ]


def test_a_fault_s_reason_goes_once_the_node_succeeds(tmp_path):
    """The feedback message says why a node last failed; an audit found a score abort's reason
    beside the checker in the recording's tree after the retry had docked."""
    mission = load(
        write(
            tmp_path,
            """\
            trees:
              Main:
                RetryUntilSuccessful:
                  num_attempts: 2
                  child:
                    Fallback:
                      - Script: {name: Count, code: "count = 1"}
                      - Sequence: [{Script: {code: "count := 0"}}, AlwaysFailure]
            """,
        ),
        TEST_REGISTRY,
    )
    with Executive(mission, registry=TEST_REGISTRY) as ex:
        (count,) = [n for n in ex.root.iterate() if n.name == "Count"]
        assert ex.run(0.1, max_ticks=10) is Status.SUCCESS
        assert len(ex.faults) == 1 and count.feedback_message == ""


def test_post_condition_error_fails_the_node(tmp_path):
    statuses, _, _, faults = tick_all(
        tmp_path,
        """\
        trees:
          Main: {Script: {code: "s := 'text'", _post: "s -= 1"}}
        """,
        1,
    )
    assert statuses == ["FAILURE"] and faults == [
        "trees.Main/Script: post-condition: operator '-=' cannot take the text 'text' and number 1"
    ]


def test_enums_from_the_registry(tmp_path):
    registry = TEST_REGISTRY.extend()
    registry.register_enums({"IDLE_MODE": 0, "DOCKING": 2})
    mission = load(
        write(
            tmp_path, "trees:\n  Main: {ScriptCondition: {code: 'mode := DOCKING; mode == 2'}}\n"
        ),
        registry,
    )
    with Executive(mission, registry=registry) as ex:
        assert ex.tick() is Status.SUCCESS and ex.blackboard() == {"mode": 2.0}
    with pytest.raises(ValueError, match="already registered"):
        registry.register_enums({"DOCKING": 3})


@pytest.mark.parametrize(
    "text",
    [
        "a := " + "(" * 150 + "1" + ")" * 150,
        "a := " + " + ".join(["1"] * 600),
        "a := " + "-" * 5000 + "1",
        "a := " + " .. ".join(["'x'"] * 700),
    ],
)
def test_a_script_nested_too_deeply_is_a_syntax_error_not_a_crash(text):
    """Parsing and evaluating recurse per level: past MAX_DEPTH the script is refused with a
    reason (it was a RecursionError, an internal error), and 100 levels still compile."""
    with pytest.raises(ScriptError, match="nests too deeply: at most 100"):
        compile_script(text)


def test_a_script_as_deep_as_the_limit_runs(scope):
    depth = MAX_DEPTH - 2  # the assignment and the literal are levels too
    assert run(scope, "a := " + "(" * depth + "1" + " + 1)" * depth) == depth + 1
