# Expected results of every BehaviorTree.CPP 4 XML tree in this directory, written down from
# BT.CPP's documentation (behaviortree.dev) and sources before running icedock.  The trees use
# BT.CPP's built-in nodes only, so each can also be run with BT.CPP itself: verified against
# BT.CPP 4.8.2 via behaviortreepy 0.1.4 (tests/test_bt_against_btcpp.py, which compares BT.CPP
# with icedock's executive on each tree and on its `icedock export-xml`).  Where 4.8.2 differs,
# the entry says why in `source` and gives BT.CPP's result in `btcpp`.
#
#   status:     the root's status when the run ends; the executive ticks (BT.CPP tickOnce) every
#               100 ms of its clock until the root is no longer RUNNING (at most 50 ticks)
#   blackboard: the whole root blackboard at the end, as BT.CPP holds it: integer literals are
#               integers, arithmetic results reals, `true`/`false` are 1/0 and comparisons
#               1.0/0.0, in BT.CPP and icedock alike
#   fault:      a script error that fails a node while running (BT.CPP throws out of tickOnce
#               there; icedock fails the node, see docs/missions.md): text the message contains
#   thrown:     for a fault: text of the exception BT.CPP 4.8.2 throws out of tickOnce instead
#   enums:      scripting enums registered for the case (BT.CPP registerScriptingEnums)
#   btcpp:      what BT.CPP returns instead where it has a defect icedock does not copy:
#               {version, status, blackboard}; the test expects exactly that from that version,
#               and icedock's result from any other (so a fixed BT.CPP shows up)
#   source:     the BT.CPP file(s) the expectation follows
#
# Sources cited: include/behaviortree_cpp/scripting/operators.hpp (the script grammar and the
# evaluation of each operator), any_types.hpp (literals), utils/safe_any.hpp (Any::copyInto,
# type kept on assignment), src/tree_node.cpp (executeTick, checkPreConditions,
# checkPostConditions, haltNode), src/blackboard.cpp (getEntry: remapping, _autoremap,
# private keys), src/xml_parsing.cpp (createNodeFromXML: entries created for ports;
# recursivelyCreateSubtree: {=}, literals, _autoremap; include), and the node sources named.

sequence_all_succeed:
  source: src/controls/sequence_node.cpp
  status: SUCCESS
  blackboard: {a: 1, b: 2}
sequence_stops_at_failure:
  source: src/controls/sequence_node.cpp (a failure ends the sequence)
  status: FAILURE
  blackboard: {a: 1}
sequence_restarts_after_failure:
  source: sequence_node.cpp (after FAILURE the next tick starts at the first child), retry_node.cpp
  status: SUCCESS
  blackboard: {a: 2, b: 2}
sequence_with_memory_resumes:
  source: >-
    src/controls/sequence_with_memory_node.cpp (FAILURE keeps the index; RetryUntilSuccessful's
    resetChild does not halt a node that is not RUNNING, so `a += 1` runs once)
  status: SUCCESS
  blackboard: {a: 1, b: 2}
fallback_first_success:
  source: src/controls/fallback_node.cpp
  status: SUCCESS
  blackboard: {x: second}
fallback_all_fail:
  source: src/controls/fallback_node.cpp; actions/script_condition.h (false -> FAILURE)
  status: FAILURE
  blackboard: {}
reactive_sequence_rechecks:
  source: >-
    src/controls/reactive_sequence.cpp (the condition is re-ticked every tick and its failure
    halts the running KeepRunningUntilFailure); decorators/keep_running_until_failure_node.h
  status: FAILURE
  blackboard: {n: 3}
reactive_fallback_rechecks:
  source: src/controls/reactive_fallback.cpp
  status: SUCCESS
  blackboard: {n: 2}
parallel_success_threshold:
  source: src/controls/parallel_node.cpp (success_count=2 reached at the third child)
  status: SUCCESS
  blackboard: {a: 1, b: 1}
parallel_failure:
  source: src/controls/parallel_node.cpp (defaults success_count=-1, failure_count=1)
  status: FAILURE
  blackboard: {a: 1}
parallel_all_waits:
  source: src/controls/parallel_all_node.cpp (waits for the Sleep; 1 failure < max_failures=2)
  status: SUCCESS
  blackboard: {a: 1}
if_then_else:
  source: src/controls/if_then_else_node.cpp
  status: SUCCESS
  blackboard: {x: 0, branch: else}
if_then_without_else:
  source: src/controls/if_then_else_node.cpp (two children and a false condition -> FAILURE)
  status: FAILURE
  blackboard: {}
while_do_else_switches:
  source: src/controls/while_do_else_node.cpp (condition re-checked each tick; the switch halts "do")
  status: SUCCESS
  blackboard: {n: 2, done: 1}
switch_matches_text:
  source: include/behaviortree_cpp/controls/switch_node.h; actions/set_blackboard_node.h (bare key)
  status: SUCCESS
  blackboard: {mode: b, r: 2}
switch_default:
  source: switch_node.h (no case matches 9 -> the last child)
  status: SUCCESS
  blackboard: {level: 9, r: default}
switch_sizes:
  source: >-
    switch_node.h (Switch2, Switch4, Switch5; the integer 2 matches case "2.0": CheckStringEquality
    compares as numbers when the texts differ)
  status: SUCCESS
  blackboard: {n: 2, k: d, two: 1, four: 1, five: matched 2.0}
inverter:
  source: src/decorators/inverter_node.cpp
  status: SUCCESS
  blackboard: {ok: 1}
force_success_and_failure:
  source: decorators/force_success_node.h, force_failure_node.h
  status: FAILURE
  blackboard: {a: 1}
repeat_counts:
  source: src/decorators/repeat_node.cpp
  status: SUCCESS
  blackboard: {n: 3}
repeat_stops_on_failure:
  source: src/decorators/repeat_node.cpp (a child failure ends the loop)
  status: FAILURE
  blackboard: {n: 3}
retry_until_success:
  source: src/decorators/retry_node.cpp
  status: SUCCESS
  blackboard: {n: 3}
retry_exhausted:
  source: src/decorators/retry_node.cpp (num_attempts=2)
  status: FAILURE
  blackboard: {n: 2}
keep_running_until_failure:
  source: decorators/keep_running_until_failure_node.h (RUNNING while the child succeeds)
  status: FAILURE
  blackboard: {n: 3}
timeout_fires:
  source: src/decorators/timeout_node.cpp (halts the Sleep and fails after 250 ms)
  status: SUCCESS
  blackboard: {timed_out: 1}
timeout_not_reached:
  source: src/decorators/timeout_node.cpp
  status: SUCCESS
  blackboard: {done: 1}
delay_then_child:
  source: src/decorators/delay_node.cpp
  status: SUCCESS
  blackboard: {a: 1}
run_once_then_skipped:
  source: >-
    decorators/run_once_node.h (then_skip=true: SKIPPED after the first run); repeat_node.cpp
    (a SKIPPED child skips the Repeat); sequence_node.cpp (a skipped child is passed over)
  status: SUCCESS
  blackboard: {n: 1}
precondition_else:
  source: decorators/script_precondition.h (false `if` -> `else` without ticking the child)
  status: SUCCESS
  blackboard: {n: 0, s: 1}
sleep_then_continue:
  source: src/actions/sleep_node.cpp
  status: SUCCESS
  blackboard: {a: 1}
set_blackboard_copies:
  source: >-
    actions/set_blackboard_node.h (a literal, then a copy of "{target}", as its doc comment
    promises: "copy the type and content of {src_port} into {dst_port}").  BT.CPP 4.8.2 has a
    defect here: the port value="{target}" creates the entry `target` untyped (BT::Any) when the
    tree is built, and writing a *string* into an entry whose type is not std::string goes
    through PortInfo::parseString, which has no converter for BT::Any and yields an empty value
    ("You (maybe indirectly) called BT::convertFromString() for type [BT::Any]").  So `target` is
    left without a value, the copy finds it empty and FAILS, and a second tick throws "Can't
    convert string [dock] to type [BT::Any]".  Copying numbers works; icedock copies strings too.
  status: SUCCESS
  blackboard: {target: dock, copy: dock}
  btcpp: {version: 4.8.2, status: FAILURE, blackboard: {}}
subtree_remapping:
  source: >-
    src/xml_parsing.cpp recursivelyCreateSubtree ("{x}" remaps, a literal sets the subtree's
    entry); blackboard.cpp (@out is the root blackboard); `value += 10` keeps x an integer
  status: SUCCESS
  blackboard: {x: 11, out: dock!}
subtree_autoremap:
  source: >-
    src/blackboard.cpp getEntry/createEntryImpl (_autoremap shares x and the new y with the
    parent, but not the private _scratch)
  status: SUCCESS
  blackboard: {x: 4, y: 4}
subtree_isolated:
  source: BT.CPP 4 blackboards (every SubTree has its own; nothing is shared without remapping)
  status: SUCCESS
  blackboard: {outer: 1}
subtree_equal_remap:
  source: src/xml_parsing.cpp (x="{=}" is x="{x}")
  status: SUCCESS
  blackboard: {x: 2}
include_other_file:
  source: src/xml_parsing.cpp loadDocImpl (<include path> relative to the including file)
  status: SUCCESS
  blackboard: {count: 3}
skip_if:
  source: src/tree_node.cpp checkPreConditions (_skipIf true -> SKIPPED without ticking)
  status: SUCCESS
  blackboard: {n: 1, b: 2}
failure_if_runs_post:
  source: >-
    src/tree_node.cpp executeTick (a status given by a pre-condition replaces the tick, and
    the post-conditions of that status run: _onFailure)
  status: FAILURE
  blackboard: {n: 1, f: forced}
success_if:
  source: src/tree_node.cpp checkPreConditions (_successIf)
  status: SUCCESS
  blackboard: {x: 0, done: 1}
while_false_at_start_skips:
  source: src/tree_node.cpp checkPreConditions (_while false on an IDLE node -> SKIPPED)
  status: SUCCESS
  blackboard: {ok: 0, b: 1}
while_halts_running_node:
  source: >-
    src/tree_node.cpp checkPreConditions (_while false on a RUNNING node: haltNode, which runs
    _onHalted, then SKIPPED; no _post for SKIPPED); parallel_node.cpp (skipped children count
    towards success_count=-1)
  status: SUCCESS
  blackboard: {go: 0, halted: 1}
post_condition_order:
  source: src/tree_node.cpp checkPostConditions (_onSuccess or _onFailure first, then _post)
  status: SUCCESS
  blackboard: {a: 1, log: success+post, f: failed, n: 2}
on_halted_by_timeout:
  source: src/tree_node.cpp haltNode (_onHalted runs when a RUNNING node is halted; _post does not)
  status: SUCCESS
  blackboard: {halted: 1, after: 1}
pre_condition_order:
  source: include/behaviortree_cpp/tree_node.h PreCond (checked _failureIf, _successIf, _skipIf, _while)
  status: FAILURE
  blackboard: {n: 0}
script_precedence:
  source: >-
    scripting/operators.hpp (math_product binds tighter than math_sum, both declared
    infix_op_left; arithmetic in double).  BT.CPP 4.8.2 evaluates `10 - 4 - 3` right to left
    (10 - (4 - 3) = 9; also `100 / 10 / 5` is 50): string_concat's operand chain repeats
    math_sum in lexy's operation list with a conflicting binding power, a bug fixed upstream
    after 4.8.2 (BehaviorTree.CPP issue #1029, PR #1069, "correct left-associativity for
    arithmetic operators"); icedock stays left associative
  status: SUCCESS
  blackboard: {a: 14.0, b: 20.0, c: 3.0, d: 26.0, e: -6.0}
  btcpp: {version: 4.8.2, status: SUCCESS, blackboard: {a: 14.0, b: 20.0, c: 9.0, d: 26.0, e: -6.0}}
script_division_is_real:
  source: scripting/operators.hpp ExprBinaryArithmetic (operands cast to double)
  status: SUCCESS
  blackboard: {a: 2.5, b: 2.0, c: 3.5}
script_integer_entry_keeps_type:
  source: >-
    scripting/operators.hpp ExprAssignment + utils/safe_any.hpp copyInto (the entry keeps its
    integer type; 4.5 cannot be stored in it: "Invalid floating point to integer conversion")
  status: FAILURE
  blackboard: {n: 4, m: 4.0}
  fault: "entry 'n' holds an integer"
  thrown: "Error assigning a value to entry [n] with type [long]"
script_assign_existing:
  source: scripting/operators.hpp ExprAssignment (= on an existing entry)
  status: SUCCESS
  blackboard: {x: 2}
script_assign_missing_fails:
  source: >-
    scripting/operators.hpp ExprAssignment ("The blackboard entry [y] doesn't exist, yet. If you
    want to create a new one, use the operator [:=] instead of [=]")
  status: FAILURE
  blackboard: {}
  fault: "blackboard entry 'y' does not exist"
  thrown: "The blackboard entry [y] doesn't exist, yet"
script_assign_port_declared_entry:
  source: >-
    src/xml_parsing.cpp createNodeFromXML (the entry {ms} of Sleep's port is created when the
    tree is built, so `ms = 100` finds it)
  status: SUCCESS
  blackboard: {ms: 100}
script_strings:
  source: >-
    scripting/any_types.hpp StringLiteral (single or double quotes); operators.hpp ('+' joins
    two strings, '..' a string and a number, strings compare lexicographically)
  status: SUCCESS
  blackboard: {s: dock, t: docking, u: dock42, v: 1.0, w: 1.0, q: double}
script_ternary:
  source: scripting/operators.hpp ExprIf
  status: SUCCESS
  blackboard: {n: 5, size: big, k: 2}
script_logic_same_precedence:
  source: >-
    scripting/operators.hpp (|| and && are one left-associative level, so
    `true || true && false` is (true || true) && false)
  status: SUCCESS
  blackboard: {a: 0.0, b: 1.0, c: 1.0, e: 0.0}
script_comparisons:
  source: >-
    scripting/operators.hpp ExprComparison (chained; doubles equal within float epsilon; a
    string compared with a number is read as a number: StringToDouble)
  status: SUCCESS
  blackboard: {a: 1.0, b: 1.0, c: 1.0, d: 1.0, e: 1.0, f: 0.0}
script_compound_assignment:
  source: scripting/operators.hpp ExprAssignment (+= -= *= on numbers, += on strings)
  status: SUCCESS
  blackboard: {x: 14, s: ab}
subtree_model_defaults:
  source: >-
    src/xml_parsing.cpp recursivelyCreateSubtree (a <TreeNodesModel> port the call does not
    remap takes its default; one the tree never reads is set and unread, no error)
  status: SUCCESS
  blackboard: {first: v2, second: v5}
script_booleans_are_numbers:
  source: >-
    scripting/operators.hpp (ExprComparison and the logic operators give Any(1.0)/Any(0.0),
    true/false parse to the integers 1/0; copyInto lets a real entry take 2.5),
    controls/switch_node.h CheckStringEquality ("1" matches case "1", not case "true")
  status: SUCCESS
  blackboard: {b: 2.5, c: 1.5, msg: ok=1.000000, v: 1, s: v1, took: one}
script_bitwise:
  source: scripting/operators.hpp (& | ^ ~ on integers, results as double)
  status: SUCCESS
  blackboard: {a: 2.0, b: 7.0, c: 5.0, d: -1.0}
script_enums:
  source: >-
    scripting/operators.hpp ExprName (enums first, as double) and StringToDouble ('GREEN' is 2).
    Not run in BT.CPP: behaviortreepy 0.1.4 does not bind registerScriptingEnums (without the
    enums BT.CPP throws "Variable not found: BLUE")
  enums: {RED: 1, GREEN: 2, BLUE: 3}
  status: SUCCESS
  blackboard: {color: 3.0, is_blue: 1.0, by_name: 1.0}
script_condition_result:
  source: actions/script_condition.h (the last statement's value decides)
  status: SUCCESS
  blackboard: {battery: 0.4, charge: 1, x: 3}
