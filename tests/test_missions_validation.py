"""Every kind of mission error is reported at its file, line and column, with the node's path."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from icedock.behaviors.node import Status
from icedock.config import InputError
from icedock.missions import load
from icedock.missions.executive import Executive

MISSIONS = Path(__file__).parent.parent / "missions"


def problems(
    tmp_path: Path, text: str, name: str = "m.yaml", **files: str
) -> list[tuple[str, int, int, str]]:
    """Write the mission (and extra files), load it, return its diagnostics (file name only)."""
    for other, body in files.items():
        (tmp_path / other.replace("__", ".")).write_text(textwrap.dedent(body))
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    with pytest.raises(InputError) as exc:
        load(path)
    return [(Path(d.file).name, d.line, d.column, d.message) for d in exc.value.diagnostics]


def test_yaml_syntax_error(tmp_path):
    [(f, line, col, msg)] = problems(
        tmp_path,
        """\
        trees:
          Main:
            Sequence: [AlwaysSuccess
        """,
    )
    assert (f, line, col) == ("m.yaml", 3, 15) and msg.startswith("YAML syntax error")  # at the [


def test_unknown_node_type_suggests(tmp_path):
    assert problems(
        tmp_path,
        """\
        trees:
          Main:
            Sequence:
              - AlwaysSucess
        """,
    ) == [
        (
            "m.yaml",
            4,
            9,
            "trees.Main/Sequence[0]/AlwaysSucess: unknown node type 'AlwaysSucess'"
            " (did you mean 'AlwaysSuccess'?)",
        )
    ]


def test_unknown_parameter_suggests(tmp_path):
    assert problems(
        tmp_path,
        """\
        main: DockMission
        trees:
          DockMission: {SubTree: {id: Dock}}
          Dock:
            Sequence:
              - AlwaysSuccess
              - RetryUntilSuccessful:
                  num_attempt: 3
                  child: AlwaysSuccess
        """,
    ) == [
        (
            "m.yaml",
            7,
            9,
            "trees.Dock/Sequence[1]/RetryUntilSuccessful: "
            "missing required parameter 'num_attempts'",
        ),
        (
            "m.yaml",
            8,
            11,
            "trees.Dock/Sequence[1]/RetryUntilSuccessful: unknown parameter 'num_attempt'"
            " (did you mean 'num_attempts'?)",
        ),
    ]


def test_wrong_type_and_out_of_range(tmp_path):
    assert problems(
        tmp_path,
        """\
        trees:
          Main:
            Sequence:
              - Repeat: {num_cycles: three, child: AlwaysSuccess}
              - Timeout: {msec: -5, child: AlwaysSuccess}
              - RunOnce: {then_skip: maybe, child: AlwaysSuccess}
        """,
    ) == [
        (
            "m.yaml",
            4,
            30,
            "trees.Main/Sequence[0]/Repeat: parameter 'num_cycles': "
            "expected an integer, got 'three'",
        ),
        (
            "m.yaml",
            5,
            25,
            "trees.Main/Sequence[1]/Timeout: parameter 'msec': value -5 out of range [0, inf)",
        ),
        (
            "m.yaml",
            6,
            30,
            "trees.Main/Sequence[2]/RunOnce: parameter 'then_skip': "
            "expected true or false, got 'maybe'",
        ),
    ]


def test_wrong_child_count(tmp_path):
    assert problems(
        tmp_path,
        """\
        trees:
          Main:
            Sequence:
              - Inverter: [AlwaysSuccess, AlwaysFailure]
              - IfThenElse: [AlwaysSuccess]
              - AlwaysSuccess: [AlwaysSuccess]
        """,
    ) == [
        ("m.yaml", 4, 9, "trees.Main/Sequence[0]/Inverter: Inverter takes exactly 1 child, got 2"),
        (
            "m.yaml",
            5,
            9,
            "trees.Main/Sequence[1]/IfThenElse: IfThenElse takes 2 to 3 children, got 1",
        ),
        (
            "m.yaml",
            6,
            9,
            "trees.Main/Sequence[2]/AlwaysSuccess: AlwaysSuccess takes no children, got 1",
        ),
    ]


def test_undefined_main_tree(tmp_path):
    assert problems(
        tmp_path,
        """\
        main: DockMision
        trees:
          DockMission: AlwaysSuccess
        """,
    ) == [("m.yaml", 1, 7, "main: tree 'DockMision' is not defined (did you mean 'DockMission'?)")]


def test_main_required_with_several_trees(tmp_path):
    [(_, line, col, msg)] = problems(tmp_path, "trees:\n  A: AlwaysSuccess\n  B: AlwaysFailure\n")
    assert (line, col) == (1, 1) and "missing 'main'" in msg


def test_undefined_and_recursive_subtrees(tmp_path):
    assert problems(
        tmp_path,
        """\
        main: A
        trees:
          A:
            Sequence:
              - SubTree: {id: Base}
              - SubTree: {id: Bsae}
          Base:
            Fallback:
              - SubTree: {id: A}
        """,
    ) == [
        (
            "m.yaml",
            6,
            23,
            "trees.A/Sequence[1]/SubTree: tree 'Bsae' is not defined (did you mean 'Base'?)",
        ),
        ("m.yaml", 9, 9, "trees.Base/Fallback[0]/SubTree: recursive subtree: A -> Base -> A"),
    ]


def test_unresolvable_blackboard_reference(tmp_path):
    assert problems(
        tmp_path,
        """\
        trees:
          Main:
            Sequence:
              - SetBlackboard: {value: 2, output_key: "{dock_id}"}
              - SetBlackboard: {value: "{dok_id}", output_key: "{copy}"}
        """,
    ) == [
        (
            "m.yaml",
            5,
            32,
            "trees.Main/Sequence[1]/SetBlackboard: parameter 'value':"
            " blackboard entry 'dok_id' is never written (did you mean 'dock_id'?)",
        )
    ]


def test_references_resolve_through_subtree_remapping(tmp_path):
    mission = tmp_path / "ok.yaml"
    mission.write_text(
        textwrap.dedent("""\
        main: Main
        trees:
          Main:
            Sequence:
              - SubTree: {id: Produce, out: "{made}"}
              - SubTree: {id: Consume, _autoremap: true}
              - SetBlackboard: {value: "{@shared}", output_key: "{copy}"}
          Produce: {SetBlackboard: {value: 1, output_key: "{out}"}}
          Consume:
            Sequence:
              - SetBlackboard: {value: "{made}", output_key: "{got}"}
              - SetBlackboard: {value: 3, output_key: "{@shared}"}
        """)
    )
    assert load(mission).main == "Main"
    # the same subtree without the remapping cannot see 'made'
    assert problems(
        tmp_path, mission.read_text().replace("_autoremap: true", "got: x"), "bad.yaml"
    ) == [
        (
            "bad.yaml",
            11,
            32,
            "trees.Consume/Sequence[0]/SetBlackboard: parameter 'value':"
            " blackboard entry 'made' is never written",
        ),
    ]


def test_an_at_entry_is_the_main_trees_own(tmp_path):
    """``@key`` is the root blackboard, which is the main tree's (BT.CPP 4): written as ``@flag``
    in a subtree, it is the main tree's ``flag``, and the other way round."""
    mission = tmp_path / "at.yaml"
    mission.write_text(
        textwrap.dedent("""\
        main: Main
        trees:
          Main:
            Sequence:
              - Script: {code: "base := 2"}
              - SubTree: {id: Write}
              - ScriptCondition: {code: "flag == 1"}
              - Sleep: {msec: "{pause}"}
          Write:
            Sequence:
              - Script: {code: "@flag := 1; @pause = 100"}
              - ScriptCondition: {code: "@base == 2"}
          Unused:
            Script: {code: "@never := 1"}
        """)
    )
    with Executive(load(mission), blackboard={"flag": 0}) as ex:
        assert ex.run(0.1, 10) is Status.SUCCESS
        assert ex.blackboard() == {"base": 2, "flag": 1, "pause": 100}
    # a tree that never runs writes nothing
    unused = mission.read_text().replace('"flag == 1"', '"never == 1"')
    assert problems(tmp_path, unused, "unused.yaml") == [
        (
            "unused.yaml",
            7,
            33,
            "trees.Main/Sequence[2]/ScriptCondition: parameter 'code':"
            " blackboard entry 'never' is never written",
        )
    ]


@pytest.mark.parametrize(
    "text, line, column, what",
    [
        (
            "      - Sleep: {msec: 100\n",
            5,
            16,
            "expected ',' or '}', but got '<stream end>' while parsing a flow mapping",
        ),
        (
            '      - Sleep: {msec: "100}\n',
            5,
            23,
            "found unexpected end of stream while scanning a quoted scalar",
        ),
    ],
)
def test_a_file_ending_inside_a_bracket_or_quote_names_where_it_opened(
    tmp_path, text, line, column, what
):
    """An audit: the error pointed at line 6 of a 5-line file, past its end."""
    head = "main: M\ntrees:\n  M:\n    Sequence:\n"
    [(_, *found)] = problems(tmp_path, head + text)
    assert found == [line, column, f"YAML syntax error: {what} that starts here"]


def test_a_misnamed_main_hides_no_other_problem(tmp_path):
    """An audit: with main undefined, no reference was checked at all."""
    found = problems(
        tmp_path,
        """\
        main: Mian
        trees:
          Main:
            Sequence:
              - ScriptCondition: {code: "x > 1"}
              - Sleep: {msec: "{undefined_key}"}
        """,
    )
    assert [(line, message.split(": ", 1)[-1]) for _, line, _, message in found] == [
        (1, "tree 'Mian' is not defined (did you mean 'Main'?)"),
        (5, "parameter 'code': blackboard entry 'x' is never written"),
        (6, "parameter 'msec': blackboard entry 'undefined_key' is never written"),
    ]


def test_nesting_deeper_than_64_levels_is_reported_where_it_passes_them(tmp_path):
    def nested(levels: int) -> str:
        """``levels`` Sequences in the widest spelling (the node, its parameters, its children),
        one part a line, over a leaf taking a list of points."""
        lines = ["trees:", "  M:"]
        for i in range(levels):
            indent = "    " + "      " * i
            lines += [f"{indent}Sequence:", f"{indent}  children:", f"{indent}    -"]
        indent = "    " + "      " * levels
        lines += [f"{indent}FollowPath: {{waypoints: [[1, 0, 2.5, 0]]}}"]
        return "\n".join(lines) + "\n"

    path = tmp_path / "deepest.yaml"
    path.write_text(nested(64))
    assert load(path).main == "M"
    [(_, line, column, message)] = problems(tmp_path, nested(65))
    assert (line, column) == (2 + 3 * 65 + 1, 5 + 6 * 65)  # the leaf, at depth 65
    assert message == "trees.M" + "/Sequence[0]" * 65 + ": nodes nested deeper than 64 levels"
    # beyond what Python's stack could build (about 250 levels of YAML), the same
    assert problems(tmp_path, nested(300)) == [("m.yaml", line, column, message)]
    # in flow style: 64 nodes nest 128 flow collections, within YAML's reading (200); 3000
    # are refused before ruamel scans them (it takes time in the square of their depth)
    flow = "trees:\n  M: " + "{Inverter: {child: " * 65 + "AlwaysSuccess" + "}}" * 65 + "\n"
    [(_, line, column, message)] = problems(tmp_path, flow)
    assert (line, column) == (2, 6 + 65 * len("{Inverter: {child: "))
    assert message == "trees.M" + "/Inverter" * 65 + ": nodes nested deeper than 64 levels"
    flow = "trees:\n  M: " + "{Inverter: {child: " * 3000 + "AlwaysSuccess" + "}}" * 3000 + "\n"
    [(_, line, column, message)] = problems(tmp_path, flow)
    assert (line, column) == (2, 6 + 100 * len("{Inverter: {child: "))  # the 201st {
    assert message.startswith("YAML error: nested deeper than 200 [ or { here")
    # a syntax error inside a nesting: the parser's own message, at the [ never closed
    unclosed = "trees:\n  M: " + "[" * 150 + "1" + "]" * 149 + "\n"
    [(_, line, column, message)] = problems(tmp_path, unclosed)
    assert (line, column, message) == (
        2,
        6,
        "YAML syntax error: expected ',' or ']', but got '<stream end>' while parsing a flow"
        " sequence that starts here",
    )
    # a value written wrong is shown cut short: the line points to the whole of it
    [(_, _, _, message)] = problems(tmp_path, "trees:\n  M: " + "[" * 150 + "]" * 150 + "\n")
    assert message.startswith("trees.M: expected a node (Type or {Type: ...}), got [[[[")
    assert message.endswith("[…") and len(message) < 120


def _decorated(node: str, levels: int) -> str:
    for k in range(levels):
        node = f"{{{'Inverter' if k % 2 else 'ForceSuccess'}: [{node}]}}"
    return node


def test_the_depth_limit_counts_the_subtrees_levels(tmp_path):
    """Each tree within 64 levels, together 427 (7 trees of 61, each calling the next) or
    1001 (a chain of a thousand calls): validation passed them, and ticking (or, for the
    chain, validation itself) ran out of Python's stack (an audit).  Reported at the main
    tree's call, with the chain; 21 levels through 20 subtrees run."""
    trees = [
        f"  T{i}: " + _decorated(f"{{SubTree: {{id: T{i + 1}}}}}" if i < 6 else "AlwaysSuccess", 60)
        for i in range(7)
    ]
    [(_, line, _, message)] = problems(tmp_path, "main: T0\ntrees:\n" + "\n".join(trees))
    assert line == 3 and message.endswith(
        ": nodes nested 427 levels deep with the subtrees' levels"
        " (T0 -> T1 -> T2 -> ... -> T5 -> T6); the limit is 64"
    )
    chain = [f"  T{i}: {{SubTree: {{id: T{i + 1}}}}}" for i in range(1000)]
    text = "main: T0\ntrees:\n" + "\n".join([*chain, "  T1000: AlwaysSuccess"])
    [(_, line, _, message)] = problems(tmp_path, text)
    assert line == 3 and "nested 1001 levels deep" in message
    path = tmp_path / "ok.yaml"
    path.write_text("main: T0\ntrees:\n" + "\n".join([*chain[:20], "  T20: AlwaysSuccess"]))
    assert Executive(load(path)).tick() is Status.SUCCESS


def test_the_node_limit_counts_every_subtree_instance(tmp_path):
    """Eight trees of ten calls to the next (91 nodes written) build 10^8 + ... nodes: they
    passed validation and the build filled 2 GB within a minute (an audit).  Refused at the
    main tree with the count; 10 × 10 calls (111 instances of the leaf) build and run."""

    def fan(levels: int) -> str:
        trees = [
            f"  T{i}: {{Sequence: [" + ", ".join([f"{{SubTree: {{id: T{i + 1}}}}}"] * 10) + "]}"
            for i in range(levels)
        ]
        return "main: T0\ntrees:\n" + "\n".join([*trees, f"  T{levels}: AlwaysSuccess"])

    [(_, line, _, message)] = problems(tmp_path, fan(8))
    assert line == 3 and message == (
        "trees.T0: the tree builds 222222221 nodes with its subtrees' (each SubTree builds the"
        " whole tree it names, at every call); the limit is 20000"
    )
    [(_, _, _, message)] = problems(tmp_path, fan(5))  # 10^5 leaves: 455 MB, 15 s to build
    assert "builds 222221 nodes" in message
    path = tmp_path / "ok.yaml"
    path.write_text(fan(2))
    assert Executive(load(path)).tick() is Status.SUCCESS


def test_a_subtree_id_is_a_tree_name_not_a_reference(tmp_path):
    """Found by the fuzz: ``id: "{x}"`` passed validation and the build raised KeyError."""
    found = problems(
        tmp_path,
        """\
        main: Main
        trees:
          Main:
            Sequence:
              - SetBlackboard: {value: 1, output_key: "{x}"}
              - SubTree: {id: "{Shared}", _autoremap: true}
          Shared: AlwaysSuccess
        """,
    )
    assert found == [
        (
            "m.yaml",
            6,
            23,
            "trees.Main/Sequence[1]/SubTree: parameter 'id': a SubTree's id names a tree, not a"
            " blackboard entry (did you mean 'Shared'?)",
        )
    ]


def test_subtree_remap_of_unknown_entry(tmp_path):
    assert problems(
        tmp_path,
        """\
        main: Main
        trees:
          Main: {SubTree: {id: Dock, dok: "3"}}
          Dock: {SetBlackboard: {value: "{dock}", output_key: "{x}"}}
        """,
    ) == [
        (
            "m.yaml",
            3,
            30,
            "trees.Main/SubTree: unknown parameter 'dok': tree 'Dock' uses no entry 'dok'"
            " (did you mean 'dock'?)",
        ),
        (
            "m.yaml",
            4,
            33,
            "trees.Dock/SetBlackboard: parameter 'value': blackboard entry 'dock' is never written",
        ),
    ]


def test_parallel_that_can_never_succeed(tmp_path):
    [(_, line, col, msg)] = problems(
        tmp_path,
        """\
        trees:
          Main:
            Parallel:
              success_count: 3
              children: [AlwaysSuccess, AlwaysSuccess]
        """,
    )
    assert (line, col) == (3, 5)
    assert msg == "trees.Main/Parallel: success_count=3 but only 2 children: it can never succeed"


def test_shape_errors(tmp_path):
    assert problems(
        tmp_path,
        """\
        trees:
          Main:
            Sequence:
              - Sleep: {msec: 1}
                name: nap
              - Delay: 300
              - 42
        colour: blue
        """,
    ) == [
        (
            "m.yaml",
            4,
            9,
            "trees.Main/Sequence[0]: a node is written Type or {Type: ...} with a single key, "
            "got keys 'Sleep', 'name'; 'name', 'children' and 'child' go inside the node: "
            "{Type: {name: ...}}",
        ),
        (
            "m.yaml",
            6,
            16,
            "trees.Main/Sequence[1]/Delay: expected parameters (a mapping), children (a list) or"
            " nothing, got 300",
        ),
        ("m.yaml", 7, 9, "trees.Main/Sequence[2]: expected a node (Type or {Type: ...}), got 42"),
        ("m.yaml", 8, 1, "unknown top-level key 'colour'"),
    ]


def test_all_errors_at_once_across_includes(tmp_path):
    found = problems(
        tmp_path,
        """\
        main: Main
        include: [lib.yaml, missing.yaml]
        trees:
          Main:
            Sequence:
              - SubTree: {id: Helper}
              - Sleep: {msec: soon}
        """,
        lib__yaml="""\
        trees:
          Helper:
            Sequence: [AlwaysSuccess, Wait]
        """,
    )
    assert found == [
        ("lib.yaml", 3, 31, "trees.Helper/Sequence[1]/Wait: unknown node type 'Wait'"),
        ("m.yaml", 2, 21, "included file not found: missing.yaml"),
        (
            "m.yaml",
            7,
            23,
            "trees.Main/Sequence[1]/Sleep: parameter 'msec': expected an integer, got 'soon'",
        ),
    ]


def test_an_include_that_is_no_file_name_is_an_error_at_it(tmp_path):
    """An audit: a NUL byte in an include ended every command with an internal error."""
    text = 'main: M\ninclude: ["lib.xml\\0x"]\ntrees:\n  M: AlwaysSuccess\n'
    assert problems(tmp_path, text) == [
        ("m.yaml", 2, 11, "included file 'lib.xml\\x00x': not a file name (embedded null byte)")
    ]


def test_include_cycle_and_duplicate_tree(tmp_path):
    found = problems(
        tmp_path,
        """\
        main: Main
        include: a.yaml
        trees:
          Main: {SubTree: {id: Shared}}
          Shared: AlwaysSuccess
        """,
        a__yaml="""\
        include: m.yaml
        trees:
          Shared: AlwaysFailure
        """,
    )
    assert ("a.yaml", 1, 10, "include cycle: m.yaml -> a.yaml -> m.yaml") in found
    assert any(
        f == "m.yaml" and line == 5 and "tree 'Shared' is already defined at" in msg
        for f, line, _, msg in found
    )


def test_unquoted_reference_is_accepted(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(
        "trees:\n  Main:\n    Sequence:\n      - SetBlackboard: {value: 1, output_key: x}\n"
        "      - SetBlackboard: {value: {x}, output_key: {y}}\n"
    )
    node = load(path).main_tree.root.children[1]
    assert node.params["value"].value == "{x}" and node.params["output_key"].value == "{y}"


def test_output_port_rejects_literal(tmp_path):
    [(_, _, _, msg)] = problems(
        tmp_path, "trees:\n  Main: {SetBlackboard: {value: 1, output_key: 3}}\n"
    )
    assert "an output port takes a blackboard key" in msg


@pytest.mark.parametrize(
    "path", sorted(MISSIONS.rglob("*.yaml")), ids=lambda p: str(p.relative_to(MISSIONS))
)
def test_every_mission_file_validates(path):
    assert load(path).main is not None


def test_there_are_mission_files():
    assert len(list(MISSIONS.rglob("*.yaml"))) >= 2


@pytest.mark.parametrize(
    "row, message",
    [
        ("[1, 2, -3, 0]", "item 0: z: value -3.0 out of range [0.0, inf)"),
        ("[1, 2, 1, 720]", "item 0: yaw_deg: value 720.0 out of range [-360.0, 360.0]"),
    ],
)
def test_a_paths_rows_are_checked_as_a_waypoints_ports_are(tmp_path, row, message):
    """A point 3 m above the surface, a heading of two turns: GoToWaypoint refused them, and
    FollowPath took them (an audit)."""
    [(_, line, _, found)] = problems(
        tmp_path, f"main: M\ntrees:\n  M:\n    FollowPath: {{waypoints: [{row}]}}\n"
    )
    assert line == 4 and found.endswith(f"parameter 'waypoints': {message}")


def test_a_yaml_alias_bomb_is_refused_at_the_node_limit(tmp_path):
    """Aliases eight wide, twelve deep: 8^12 nodes from a few hundred bytes, which validation
    walked for minutes (an audit).  Reading stops at 20 000 nodes, reported once."""
    trees = ["  T0: &l0 {Sequence: [" + ", ".join(["AlwaysSuccess"] * 8) + "]}"]
    trees += [
        f"  T{i}: &l{i} {{Sequence: [" + ", ".join([f"*l{i - 1}"] * 8) + "]}" for i in range(1, 12)
    ]
    found = problems(tmp_path, "main: M\ntrees:\n" + "\n".join([*trees, "  M: *l11"]) + "\n")
    assert [m for *_, m in found if "holds more than" in m] == [found[0][3]]
    assert found[0][3].endswith(
        ": the file holds more than 20000 nodes (a YAML alias repeats all it names each time it"
        " is used)"
    )


def test_a_name_written_in_another_case_is_pointed_out(tmp_path):
    """``ID`` for ``id`` (BT.CPP's XML spelling) and tree ``Aa`` for ``AA``: the messages said
    only what was missing (an audit)."""
    found = problems(tmp_path, "main: M\ntrees:\n  M: {SubTree: {ID: AA}}\n  AA: AlwaysSuccess\n")
    assert found[0][3] == (
        "trees.M/SubTree: missing required parameter 'id' ('ID' is another parameter: names are"
        " case-sensitive)"
    )
    found = problems(tmp_path, "main: M\ntrees:\n  M: {SubTree: {id: Aa}}\n  AA: AlwaysSuccess\n")
    assert found[0][3] == "trees.M/SubTree: tree 'Aa' is not defined (did you mean 'AA'?)"


@pytest.mark.parametrize(
    "given, body, message",
    [
        ("ms: -3", 'Sleep: {msec: "{ms}"}', "parameter 'ms': value -3 out of range [0, inf)"),
        (
            "gx: abc",
            'GoToWaypoint: {x: "{gx}", y: 0, z: 1}',
            "parameter 'gx': expected a number, got 'abc'",
        ),
    ],
)
def test_a_literal_a_subtree_call_passes_is_checked_by_the_port_it_feeds(
    tmp_path, given, body, message
):
    """Validated, then a fault at run time (an audit); text as XML passes it still converts."""
    text = f"main: M\ntrees:\n  M: {{SubTree: {{id: H, {given}}}}}\n  H: {{{body}}}\n"
    [(_, line, _, found)] = problems(tmp_path, text)
    assert line == 3 and f"trees.M/SubTree: {message} (for trees.H/" in found
    ok = tmp_path / "ok.yaml"
    ok.write_text(
        'main: M\ntrees:\n  M: {SubTree: {id: H, ms: "30"}}\n  H: {Sleep: {msec: "{ms}"}}\n'
    )
    assert load(ok).main == "M"


def test_a_value_no_port_can_take_is_one_error_not_also_a_missing_parameter(tmp_path):
    """An audit: ``value: ~`` and a date were each reported twice, once as missing."""
    NULL = "no value (empty, or ~: YAML's null)"
    assert problems(
        tmp_path,
        """\
        trees:
          Main:
            Sequence:
              - SetBlackboard: {value: ~, output_key: "{a}"}
              - Sleep: {msec: 2024-01-01}
              - GoToWaypoint: {x: , y: 1, z: 2}
        """,
    ) == [
        (
            "m.yaml",
            4,
            32,
            "trees.Main/Sequence[0]/SetBlackboard: parameter 'value': " + NULL,
        ),
        (
            "m.yaml",
            5,
            23,
            "trees.Main/Sequence[1]/Sleep: parameter 'msec': expected a number, string, boolean,"
            " list or {key}, got 2024-01-01 (a date)",
        ),
        (
            "m.yaml",
            6,
            26,
            "trees.Main/Sequence[2]/GoToWaypoint: parameter 'x': " + NULL,
        ),
    ]


def test_an_explicit_yaml_tag_is_read_as_a_string_or_refused_at_it(tmp_path):
    """An audit: ``!!str 10`` was refused with a Python repr of ruamel's TaggedScalar, and
    ``!custom`` on a node was dropped unsaid."""
    path = tmp_path / "ok.yaml"
    path.write_text("main: M\ntrees:\n  M:\n    SetBlackboard: {value: !!str 10, output_key: x}\n")
    with Executive(load(path)) as ex:
        assert ex.tick() is Status.SUCCESS and ex.blackboard()["x"] == "10"
    text = "main: M\ntrees:\n  M:\n    Sequence:\n      - Sleep: !custom {msec: 10}\n"
    assert problems(tmp_path, text) == [
        ("m.yaml", 5, 9, "YAML tag '!custom' is not read: write the value plainly")
    ]
