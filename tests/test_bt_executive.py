"""The executive: clock, per-run blackboards, halting, the registry API for new leaves."""

from __future__ import annotations

import py_trees
import pytest
from bt_scripted import TEST_REGISTRY
from icedock.behaviors.node import ActionNode, MissionError, Status
from icedock.behaviors.ports import Float, List, input_port, output_port
from icedock.behaviors.registry import REGISTRY
from icedock.config import InputError
from icedock.missions import load
from icedock.missions.executive import Executive


def mission(tmp_path, text, registry=TEST_REGISTRY, provided=()):
    path = tmp_path / "m.yaml"
    path.write_text(text)
    return load(path, registry, provided)


class FrozenClock:
    def now(self):
        return 42.0


def test_time_comes_from_the_injected_clock(tmp_path):
    m = mission(
        tmp_path,
        "trees:\n  Main: {Timeout: {msec: 1000, child: {Scripted: {id: A, script: [RUNNING]}}}}\n",
    )
    with Executive(m, registry=TEST_REGISTRY, clock=FrozenClock(), trace=[]) as ex:
        assert all(
            ex.tick() is Status.RUNNING for _ in range(50)
        )  # wall time passes, the clock does not
    with Executive(m, registry=TEST_REGISTRY, trace=[]) as ex:
        # ten steps of 0.1 s are exactly one second: the timeout fires at the 11th tick, not later
        assert ex.run(0.1, 100) is Status.FAILURE and ex.ticks == 11 and ex.clock.now() == 1.0


def test_runs_do_not_share_blackboards(tmp_path):
    m = mission(
        tmp_path,
        "trees:\n  Main: {SetBlackboard: {value: '{seed}', output_key: '{copy}'}}\n",
        provided=["seed"],
    )
    with Executive(m, blackboard={"seed": 1}) as a, Executive(m, blackboard={"seed": 2}) as b:
        a.tick()
        b.tick()
        assert a.blackboard() == {"seed": 1, "copy": 1} and b.blackboard() == {"seed": 2, "copy": 2}
        keys = [k for k in py_trees.blackboard.Blackboard.storage if k.startswith(a.scope.prefix)]
        assert sorted(keys) == [a.scope.prefix + "copy", a.scope.prefix + "seed"]
    assert not any(
        k.startswith((a.scope.prefix, b.scope.prefix))
        for k in py_trees.blackboard.Blackboard.storage
    )


def test_subtree_entries_are_private(tmp_path):
    m = mission(
        tmp_path,
        "main: Main\ntrees:\n  Main: {SubTree: {id: Inner}}\n"
        "  Inner: {SetBlackboard: {value: 1, output_key: '{x}'}}\n",
    )
    with Executive(m) as ex:
        ex.tick()
        assert ex.blackboard() == {}


def test_halt_calls_every_running_leaf(tmp_path):
    m = mission(
        tmp_path,
        """\
trees:
  Main:
    Sequence:
      - Scripted: {id: A}
      - Parallel:
          - Scripted: {id: B, script: [RUNNING]}
          - Inverter: {child: {Scripted: {id: C, script: [RUNNING]}}}
""",
    )
    trace = []
    with Executive(m, registry=TEST_REGISTRY, trace=trace) as ex:
        assert ex.tick() is Status.RUNNING
        ex.halt()
        assert trace == ["A", "B", "C", "B.halt", "C.halt"]
        assert all(node.result is Status.IDLE for node in ex.root.iterate())


def test_py_trees_sees_our_statuses(tmp_path):
    m = mission(
        tmp_path,
        "trees:\n  Main:\n    Sequence:\n      - Scripted: {id: A, script: [SKIPPED]}\n"
        "      - Scripted: {id: B, script: [RUNNING]}\n",
    )
    with Executive(m, registry=TEST_REGISTRY, trace=[]) as ex:
        tree = py_trees.trees.BehaviourTree(ex.root)
        tree.tick()
        a, b = ex.root.children
        assert (a.result, a.status) == (Status.SKIPPED, py_trees.common.Status.INVALID)
        assert (b.result, b.status) == (Status.RUNNING, py_trees.common.Status.RUNNING)
        assert ex.root.status == py_trees.common.Status.RUNNING
        tree.root.stop(py_trees.common.Status.INVALID)  # py_trees' way of stopping is our halt
        assert b.result is Status.IDLE and ex.context.trace == ["A", "B", "B.halt"]


def test_reading_an_unwritten_entry_is_reported_at_the_node(tmp_path):
    m = mission(
        tmp_path,
        "trees:\n  Main:\n    Sequence:\n      - Sleep: {msec: '{later}'}\n"
        "      - SetBlackboard: {value: 5, output_key: '{later}'}\n",
    )
    # the leaf fails (the tree could still take a safe branch) and the fault is kept at the node
    with Executive(m) as ex:
        assert ex.tick() is Status.FAILURE
        [d] = ex.faults
    assert (d.line, d.column) == (4, 9)
    assert (
        d.message == "trees.Main/Sequence[0]/Sleep: parameter 'msec': blackboard entry 'later' "
        "has not been written yet"
    )


def test_a_tree_that_never_yields_is_stopped(tmp_path):
    m = mission(tmp_path, "trees:\n  Main: {Repeat: {num_cycles: -1, child: AlwaysSuccess}}\n")
    with Executive(m) as ex, pytest.raises(MissionError, match="re-ticked itself"):
        ex.tick()


def test_blackboard_strings_convert_to_the_port_type(tmp_path):
    m = mission(
        tmp_path,
        "trees:\n  Main:\n    Sequence:\n"
        "      - SetBlackboard: {value: '150', output_key: '{ms}'}\n"
        "      - Sleep: {msec: '{ms}'}\n",
    )
    with Executive(m) as ex:
        assert ex.run(0.1, 10) is Status.SUCCESS and ex.ticks == 3


def test_an_integer_port_reads_a_whole_real_a_script_computed(tmp_path):
    """Script arithmetic gives reals (``2 + 1`` is 3.0); BT.CPP's Any::convert reads a whole one
    as an int, so Retry makes 3 attempts and Sleep waits 200 ms."""
    m = mission(
        tmp_path,
        "trees:\n  Main:\n    Sequence:\n"
        "      - Script: {code: 'n := 0; tries := 2 + 1; ms := 100 * 2'}\n"
        "      - Sleep: {msec: '{ms}'}\n"
        "      - ForceSuccess:\n"
        "          child:\n"
        "            RetryUntilSuccessful:\n"
        "              num_attempts: '{tries}'\n"
        "              child: {ScriptCondition: {code: 'n += 1; n > 5'}}\n",
    )
    with Executive(m) as ex:
        assert ex.run(0.1, 10) is Status.SUCCESS and ex.clock.now() == pytest.approx(0.2)
        assert ex.blackboard()["n"] == 3 and not ex.faults


def test_a_decorator_that_cannot_read_its_port_fails_like_a_leaf(tmp_path):
    """2.5 attempts is no integer: the Retry fails with a fault at its node, the run goes on to
    the fallback's safe branch (it used to end the run)."""
    m = mission(
        tmp_path,
        "trees:\n  Main:\n    Fallback:\n"
        "      - Sequence:\n"
        "          - Script: {code: 'tries := 2.5'}\n"
        "          - RetryUntilSuccessful:\n"
        "              num_attempts: '{tries}'\n"
        "              child: AlwaysSuccess\n"
        "      - Script: {code: 'safe := 1'}\n",
    )
    with Executive(m) as ex:
        assert ex.run(0.1, 10) is Status.SUCCESS and ex.blackboard()["safe"] == 1
        [d] = ex.faults
    assert d.line == 6 and d.message.endswith(
        "RetryUntilSuccessful: parameter 'num_attempts' (from '{tries}'): expected an integer,"
        " got 2.5"
    )


def test_a_new_leaf_registers_with_typed_ports_and_gets_its_context(tmp_path):
    registry = REGISTRY.extend()
    sent = []

    @registry.register
    class GoTo(ActionNode):
        """Drive to a point (test double of a vehicle leaf)."""

        PORTS = (
            input_port("target", List(Float(), length=3), unit="m", description="NED point"),
            input_port("speed", Float(min=0.0, max=2.0), default=0.5, unit="m/s"),
            output_port("arrived_at", Float(), required=False),
        )

        def on_start(self):
            self.context.guidance.append((self.get_input("target"), self.get_input("speed")))
            return Status.RUNNING

        def on_running(self):
            self.set_output("arrived_at", self.context.clock.now())
            return Status.SUCCESS

    assert "GoTo" in registry and "GoTo" not in REGISTRY
    with pytest.raises(ValueError, match="already registered"):
        registry.register(GoTo)
    m = mission(
        tmp_path,
        "trees:\n  Main:\n    Sequence:\n      - SetBlackboard: {value: 1.5, output_key: '{v}'}\n"
        "      - GoTo: {target: [1, 2, 3.5], speed: '{v}', arrived_at: '{t}'}\n",
        registry,
    )
    with Executive(m, registry=registry, guidance=sent) as ex:
        assert ex.run(0.25, 10) is Status.SUCCESS
        assert sent == [([1.0, 2.0, 3.5], 1.5)] and ex.blackboard()["t"] == 0.25
    bad = tmp_path / "bad.yaml"
    bad.write_text("trees:\n  Main: {GoTo: {target: [1, 2], speed: 3}}\n")
    with pytest.raises(InputError) as exc:
        load(bad, registry)
    assert [d.message.split(": ", 1)[1] for d in exc.value.diagnostics] == [
        "parameter 'target': expected a list of 3 items, got 2",
        "parameter 'speed': value 3.0 out of range [0.0, 2.0]",
    ]


def test_a_pipeline_does_not_start_a_finished_stateful_child_again(tmp_path):
    """An audit: PipelineSequence re-started a Sleep that had succeeded at every later tick,
    so [GoToWaypoint A, GoToWaypoint B] would command A again while B flew.  BT.CPP's
    StatefulActionNode, re-ticked unreset, keeps its SUCCESS; a one-tick Script runs again."""
    m = mission(
        tmp_path,
        "trees:\n  Main:\n    Sequence:\n"
        "      - Script: {code: 'a := 0; h := 0; b := 0'}\n"
        "      - PipelineSequence:\n"
        "          - Sleep: {msec: 300, _onSuccess: 'a += 1', _onHalted: 'h += 1'}\n"
        "          - Script: {code: 'b += 1'}\n"
        "          - Sleep: {msec: 500}\n",
    )
    with Executive(m) as ex:
        assert ex.run(0.1, 20) is Status.SUCCESS
        board = ex.blackboard()
    # the first Sleep ran once (0 … 0.3 s), the second 0.3 … 0.8 s: the Script ran at each of
    # the six ticks from 0.3 s on, and no Sleep was halted
    assert ex.clock.now() == pytest.approx(0.8)
    assert (board["a"], board["h"], board["b"]) == (1, 0, 6)
