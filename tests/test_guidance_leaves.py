"""Guidance leaves without a simulator: the waypoints they command, when they end, what a halt does.

Fake services stand in for the runtime's localization and guidance, as a real vehicle's
middleware would: the leaves only see these interfaces, the contracts and the blackboard.
"""

import numpy as np
import pytest
from icedock.behaviors.clock import ManualClock
from icedock.behaviors.node import Status
from icedock.config import InputError
from icedock.contracts import DockPose, OperatingArea, PoseEstimate, YawMode, euler_to_matrix
from icedock.missions import load
from icedock.missions.executive import Executive

DOCK = DockPose(np.array([9.0, 0.0, 2.5]), np.pi)  # x axis south: a docked vehicle heads north
BASIN = OperatingArea("the basin", (-10.0, 10.0), (-10.0, 10.0), (0.0, 8.0))


class FakeLocalization:
    def __init__(self, position=(0.0, 0.0, 2.0), yaw=0.3):
        self.position, self.yaw = np.array(position, float), yaw

    def estimate(self):
        return PoseEstimate(
            0.0,
            self.position.copy(),
            euler_to_matrix(0, 0, self.yaw),
            np.zeros(3),
            np.zeros(3),
            np.eye(9),
        )


class FakeGuidance:
    """Records commands; 'reaches' a waypoint after ``ticks_to_reach`` reached() queries."""

    def __init__(self, ticks_to_reach=3):
        self.commands, self.holds, self.ticks_to_reach, self._asked = [], 0, ticks_to_reach, 0

    def go_to(self, wp):
        self.commands.append(wp)
        self._asked = 0

    def hold(self):
        self.holds += 1

    def push(self, command):
        self.commands.append(command)

    def reached(self):
        self._asked += 1
        return self._asked >= self.ticks_to_reach


def run(tmp_path, tree: str, guidance=None, loc=None, ticks=100, **services):
    path = tmp_path / "m.yaml"
    path.write_text(
        "main: M\ntrees:\n  M:\n" + "".join(f"    {line}\n" for line in tree.strip().splitlines())
    )
    guidance, loc = guidance or FakeGuidance(), loc or FakeLocalization()
    clock = ManualClock()
    services = {"dock": DOCK} | services
    with Executive(load(path), clock=clock, localization=loc, guidance=guidance, **services) as ex:
        status = ex.run(step=0.1, max_ticks=ticks)
        return status, guidance, ex.faults


def test_go_to_waypoint_in_the_dock_frame(tmp_path):
    status, g, _ = run(
        tmp_path,
        "GoToWaypoint: {x: 5.0, y: 1.0, z: 3.0, yaw_deg: 10, frame: dock, yaw_mode: hold_yaw, "
        "speed: 0.2}",
    )
    assert status is Status.SUCCESS
    [wp] = g.commands
    np.testing.assert_allclose(
        wp.position, [4.0, -1.0, 3.0]
    )  # 5 m south of the goal, dock y = west
    assert wp.attitude[2] == pytest.approx(np.deg2rad(10.0))  # yaw 0 faces the dock (north)
    assert wp.yaw_mode is YawMode.HOLD_YAW and wp.speed == 0.2


def test_go_to_waypoint_takes_the_pose_whole_as_a_literal_or_an_entry_another_node_wrote(
    tmp_path,
):
    """``pose`` [x, y, z, roll, pitch, yaw] commands what the six ports would; an entry holding
    BT.CPP's vector text ("5;1;3;0;0;10", as SetBlackboard writes it) is converted on read."""
    by_component = run(
        tmp_path,
        "GoToWaypoint: {x: 5.0, y: 1.0, z: 3.0, pitch_deg: 5, yaw_deg: 10, frame: dock}",
    )[1].commands
    status, g, _ = run(
        tmp_path,
        "Sequence:\n  - SetBlackboard: {value: '5;1;3;0;5;10', output_key: '{goal}'}\n"
        "  - GoToWaypoint: {pose: '{goal}', frame: dock}\n"
        "  - GoToWaypoint: {pose: [5.0, 1.0, 3.0, 0, 5, 10], frame: dock}",
    )
    assert status is Status.SUCCESS
    for wp in g.commands:
        np.testing.assert_allclose(wp.position, by_component[0].position)
        np.testing.assert_allclose(wp.attitude, by_component[0].attitude)


@pytest.mark.parametrize(
    "params, message",
    [
        ("{pose: [1, 0, 2, 0, 45, 0]}", "parameter 'pose': pitch_deg: value 45.0 out of range"),
        ("{pose: [1, 0, 2, 0, 0, 0], x: 3}", "parameters 'pose' and 'x': give the pose one way"),
        ("{pose: [1, 0, 2]}", "parameter 'pose': expected a list of 6 items, got 3"),
        ("{y: 3}", "missing required parameter 'x' (or 'pose'"),
    ],
)
def test_go_to_waypoint_pose_is_checked_before_the_run(tmp_path, params, message):
    path = tmp_path / "m.yaml"
    path.write_text(f"main: M\ntrees:\n  M:\n    GoToWaypoint: {params}\n")
    with pytest.raises(InputError) as err:
        load(path)
    assert message in str(err.value) and "m.yaml:4:" in str(err.value)


def test_go_to_waypoint_fails_the_leaf_on_an_entry_that_is_no_pose(tmp_path):
    status, g, faults = run(
        tmp_path,
        "Sequence:\n  - SetBlackboard: {value: '5;1;3;0;0;400', output_key: '{goal}'}\n"
        "  - GoToWaypoint: {pose: '{goal}'}",
    )
    assert status is Status.FAILURE and not g.commands
    [fault] = faults
    assert "parameter 'pose' (from '{goal}'): yaw_deg: value 400.0 out of range" in fault.message


@pytest.mark.parametrize(
    "tree, message",
    [
        ("GoToWaypoint: {x: 1, y: 2, z: 30}", "waypoint 1: NED [1, 2, 30] m is outside the basin"),
        # 3 m behind the dock, which is 1 m from the north wall: 12 m north
        (
            "GoToWaypoint: {x: -3, y: 0, z: 2, frame: dock}",
            "waypoint 1: NED [12, 0, 2] m (placed by the dock pose it is told) is outside",
        ),
        (
            "FollowPath: {waypoints: [[0, 0, 2, 0], [0, -10.5, 2, 0]]}",
            "waypoint 2: NED [0, -10.5, 2] m is outside the basin: north -10 to 10 m, east -10"
            " to 10 m, depth 0 (the surface) to 8 m (the floor)",
        ),
    ],
    ids=["below_the_floor", "behind_the_dock", "path_beyond_a_wall"],
)
def test_a_waypoint_outside_the_told_water_is_refused_at_its_line(tmp_path, tree, message):
    """It would be flown at, into the wall or the floor, until the leaf's timeout."""
    with pytest.raises(InputError) as err:
        run(tmp_path, tree, area=BASIN)
    assert message in str(err.value) and "m.yaml:4:5:" in str(err.value)
    # the same leaf in the water, at the area's very edge, flies
    assert run(tmp_path, "GoToWaypoint: {x: 10, y: -10, z: 8}", area=BASIN)[0] is Status.SUCCESS


def test_every_waypoint_outside_the_water_is_reported_by_one_build(tmp_path):
    """An audit: the build stopped at the first, so a plan with three was fixed in three runs."""
    tree = (
        "Sequence:\n  - GoToWaypoint: {x: 1, y: 2, z: 30}\n"
        "  - GoToWaypoint: {x: 0, y: 0, z: 2}\n"
        "  - Inverter:\n      - GoToWaypoint: {x: 40, y: 0, z: 2}\n"
    )
    with pytest.raises(InputError) as err:
        run(tmp_path, tree, area=BASIN)
    problems = [str(d) for d in err.value.diagnostics]
    assert len(problems) == 2, problems
    assert "m.yaml:5:9:" in problems[0] and "NED [1, 2, 30] m" in problems[0]
    assert "m.yaml:8:13:" in problems[1] and "NED [40, 0, 2] m" in problems[1]


def test_the_file_places_a_waypoint_through_other_ports_refs_and_a_subtree_calls_literals(
    tmp_path,
):
    """An audit: a {ref} for the speed switched the check off, and a SubTree call's literal
    waypoint (how the packaged missions pass theirs) was refused only in flight."""
    tree = (
        "Sequence:\n  - SetBlackboard: {value: 0.3, output_key: '{s}'}\n"
        "  - GoToWaypoint: {x: 50, y: 0, z: 2, speed: '{s}'}"
    )
    with pytest.raises(InputError) as err:
        run(tmp_path, tree, area=BASIN)
    assert (
        "m.yaml:6:9: trees.M/Sequence[1]/GoToWaypoint: waypoint 1 (from {s}): NED [50, 0, 2]"
        in (str(err.value))
    )
    path = tmp_path / "sub.yaml"
    path.write_text(
        "main: M\ntrees:\n  M:\n    SubTree: {id: Go, x: 1, y: 0, z: 9}\n"
        "  Go:\n    GoToWaypoint: {x: '{x}', y: '{y}', z: '{z}'}\n"
    )
    services = {"localization": FakeLocalization(), "guidance": FakeGuidance(), "dock": DOCK}
    with pytest.raises(InputError) as err:
        Executive(load(path), clock=ManualClock(), area=BASIN, **services)
    message = "GoToWaypoint: waypoint 1 (from {x}, {y}, {z}): NED [1, 0, 9] m is outside the basin"
    assert message in str(err.value) and "sub.yaml:6:5:" in str(err.value)


def test_a_dock_frame_waypoint_may_be_outside_by_what_its_told_dock_may_be_off(tmp_path):
    """The told dock is off by its survey (1σ 2 cm, 1°): a plan checked against the dock as it
    is, at the wall 19 m out, would be refused at some seeds by the dock as told.  Outside by
    less than 4σ at its range is flown; beyond, refused, the margin said."""
    dock = DockPose(DOCK.position, DOCK.yaw, None, 0.02, np.deg2rad(1.0))
    # 19.5 m out of the goal at 9 m north is 0.5 m beyond the south wall; 4σ there: 1.44 m
    edge = "GoToWaypoint: {x: 19.5, y: 0, z: 2, frame: dock}"
    assert run(tmp_path, edge, area=BASIN, dock=dock)[0] is Status.SUCCESS
    with pytest.raises(InputError) as err:
        run(tmp_path, edge, area=BASIN)  # told without its σ: no margin
    assert "waypoint 1: NED [-10.5, 0, 2] m (placed by the dock pose it is told" in str(err.value)
    with pytest.raises(InputError) as err:
        run(tmp_path, "GoToWaypoint: {x: 21, y: 0, z: 2, frame: dock}", area=BASIN, dock=dock)
    assert "which may be 1.5 m off there) is outside the basin" in str(err.value)
    # depth is a depth in either frame: no margin below the floor
    with pytest.raises(InputError):
        run(tmp_path, "GoToWaypoint: {x: 5, y: 0, z: 8.1, frame: dock}", area=BASIN, dock=dock)


def test_a_waypoint_from_the_blackboard_outside_the_water_fails_the_leaf_unflown(tmp_path):
    status, g, faults = run(
        tmp_path,
        "Sequence:\n  - SetBlackboard: {value: '40;0;3;0;0;0', output_key: '{goal}'}\n"
        "  - GoToWaypoint: {pose: '{goal}'}",
        area=BASIN,
    )
    assert status is Status.FAILURE and not g.commands
    [fault] = faults
    assert "GoToWaypoint: waypoint 1 (from {goal}): NED [40, 0, 3] m is outside" in fault.message


def test_go_to_waypoint_fails_on_its_own_timeout_and_holds(tmp_path):
    status, g, _ = run(
        tmp_path,
        "GoToWaypoint: {x: 1, y: 2, z: 3, timeout_s: 1.0}",
        guidance=FakeGuidance(ticks_to_reach=10**6),
    )
    assert status is Status.FAILURE and g.holds == 1


def test_follow_path_commands_each_waypoint_in_turn(tmp_path):
    status, g, _ = run(
        tmp_path, "FollowPath: {waypoints: [[1, 0, 2, 0], [2, 1, 2, 90], [3, 1, 2.5, 180]]}"
    )
    assert status is Status.SUCCESS
    np.testing.assert_allclose(
        [w.position for w in g.commands], [[1, 0, 2], [2, 1, 2], [3, 1, 2.5]]
    )
    np.testing.assert_allclose([w.attitude[2] for w in g.commands], np.deg2rad([0, 90, 180]))


def test_back_out_reverses_along_the_dock_axis_facing_the_dock(tmp_path):
    loc = FakeLocalization(position=(7.2, 0.1, 2.5), yaw=0.05)
    status, g, _ = run(tmp_path, "BackOut: {distance_m: 2.0}", loc=loc)
    assert status is Status.SUCCESS
    [wp] = g.commands
    np.testing.assert_allclose(
        wp.position, [5.2, 0.1, 2.5], atol=1e-12
    )  # 2 m out of the dock (south)
    assert wp.yaw_mode is YawMode.HOLD_YAW and wp.attitude[2] == pytest.approx(0.0, abs=1e-12)


def test_surface_succeeds_once_the_estimate_is_shallow(tmp_path):
    loc = FakeLocalization(position=(1.0, 2.0, 3.0))

    class Rising(FakeGuidance):
        def reached(self):  # never "reached": Surface ends on depth, not on the waypoint
            loc.position[2] -= 0.5
            return False

    status, g, _ = run(tmp_path, "Surface: {depth_m: 0.3}", guidance=Rising(), loc=loc)
    assert status is Status.SUCCESS
    np.testing.assert_allclose(g.commands[0].position, [1.0, 2.0, 0.0])
    assert loc.position[2] < 0.3 and g.holds == 1


def test_hold_position_waits_its_duration_on_the_executive_clock(tmp_path):
    status, g, _ = run(
        tmp_path,
        "Sequence:\n  - HoldPosition: {duration_s: 1.0}\n"
        "  - SetBlackboard: {value: 1, output_key: '{done}'}",
        ticks=8,
    )
    assert status is Status.RUNNING and g.holds == 1  # 0.7 s of clock after 8 ticks: still holding
    status, _, _ = run(tmp_path, "HoldPosition: {duration_s: 1.0}", ticks=12)
    assert status is Status.SUCCESS


def test_a_halted_leaf_leaves_the_vehicle_holding(tmp_path):
    # Timeout halts the running GoToWaypoint: the vehicle must be told to hold, not keep going
    status, g, _ = run(
        tmp_path,
        "Timeout:\n  msec: 500\n  child: {GoToWaypoint: {x: 1, y: 2, z: 3}}",
        guidance=FakeGuidance(10**6),
    )
    assert status is Status.FAILURE and g.holds == 1


def test_wrong_typed_entry_fails_the_leaf_with_a_fault_naming_it(tmp_path):
    """GoToWaypoint's port types entry x as a double, as in BT.CPP: the text SetBlackboard
    writes into it is refused there, at the node that wrote it."""
    status, _, faults = run(
        tmp_path,
        "Sequence:\n  - SetBlackboard: {value: abc, output_key: '{x}'}\n"
        "  - GoToWaypoint: {x: '{x}', y: 0, z: 1}",
    )
    assert status is Status.FAILURE
    [fault] = faults
    assert "entry 'x' is typed double" in fault.message and "SetBlackboard" in fault.message
    # text that is one is stored as the number (text + 1 would be a script error; BT.CPP
    # 4.8.2 gives the same, an audit compared)
    status, _, faults = run(
        tmp_path,
        "Sequence:\n  - SetBlackboard: {value: '3', output_key: '{n}'}\n"
        "  - Repeat: {num_cycles: '{n}', child: AlwaysSuccess}\n"
        "  - ScriptCondition: {code: 'n + 1 == 4'}",
    )
    assert status is Status.SUCCESS and not faults


def test_follow_path_round_trips_through_bt_cpp_xml(tmp_path):
    """A list of points has a BT.CPP spelling: points split by ';' (its vector convention),
    coordinates by ','."""
    import subprocess
    import sys

    yaml_file, xml_file = tmp_path / "p.yaml", tmp_path / "p.xml"
    yaml_file.write_text(
        "main: M\ntrees:\n  M:\n"
        "    FollowPath: {waypoints: [[1, 0, 2.5, 0], [2, -1, 2, 90]], frame: dock}\n"
    )

    def icedock(*args):
        return subprocess.run(
            [sys.executable, "-m", "icedock", *map(str, args)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout

    icedock("export-xml", yaml_file, "-o", xml_file)
    assert 'waypoints="1,0,2.5,0;2,-1,2,90"' in xml_file.read_text()
    assert icedock("fmt", xml_file) == icedock("fmt", yaml_file)
    status, g, _ = run(
        tmp_path, "FollowPath: {waypoints: [[1, 0, 2.5, 0], [2, -1, 2, 90]], frame: dock}"
    )
    assert status is Status.SUCCESS and len(g.commands) == 2
