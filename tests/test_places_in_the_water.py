"""Scenario places and campaign waypoints outside the water are bad input, named at their
line (an audit found starts below the basin's floor or beyond its walls, a dock 30 m north and
a waypoint 100 m to the side all accepted, flown into a wall or timed out)."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_runner import icedock
from icedock.app import campaign
from icedock.app.runtime import RunOptions, check
from icedock.config import InputError, load_text
from icedock.sim.scenario import Scenario, load_scenario, scenario_path

ROOT = Path(__file__).parent.parent
MISSION = ROOT / "missions" / "basin_docking.yaml"
BASIN = "outside the basin: north -10 to 10 m, east -10 to 10 m, depth 0 (the surface) to 8 m"


def _edited(name: str, old: str, new: str, field: str) -> tuple[str, int]:
    """The packaged scenario ``name`` with ``old`` replaced by ``new`` once, and the 1-based
    line of its top-level ``field``."""
    text = scenario_path(name).read_text()
    return text.replace(old, new, 1), 1 + text.splitlines().index(f"{field}:")


START_OUTSIDE = "start.position: the start at NED"


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("position: [0.0, 0.0, 1.5]", "position: [0.0, 0.0, 20.0]", START_OUTSIDE),
        ("position: [0.0, 0.0, 1.5]", "position: [50.0, 0.0, 1.5]", START_OUTSIDE),
        (
            "position: [9.0, 0.0, 2.5]",
            "position: [30.0, 0.0, 2.5]",
            "dock.position: the docking goal",
        ),
        # in the water itself, but a seed may draw it up to 0.3 m further north: into the wall
        (
            "position: [0.0, 0.0, 1.5]",
            "position: [9.8, 0.0, 1.5]",
            "start.position: the start jittered by ±0.3 m at NED [10.1, -0.3, 1.35] m",
        ),
        # 4 m out of the dock facing south is in the water, 20 m is beyond the south wall
        (
            "position: [4.0, 0.0, 0.0]",
            "position: [20.0, 0.0, 0.0]",
            "starts.front: start 'front' at NED [-11, 0, 2.5] m",
        ),
        # a ring tag 12 m to the dock's side is in the west wall, where no camera sees it
        (
            "position: [1.783, 1.3000, 0.0000]",
            "position: [1.783, 12.0, 0.0]",
            "tags[1]: tag 1's centre at NED [7.217, -12, 2.5] m",
        ),
        # turned to face north, the dock's face panel is in the north wall
        ("yaw_deg: 180.0", "yaw_deg: 0.0", "tags[1]: tag 1's centre at NED [10.783, 1.3, 2.5] m"),
    ],
    ids=[
        "below_the_floor",
        "beyond_the_wall",
        "jitter_beyond",
        "dock_outside",
        "dock_frame_start",
        "tag_in_a_wall",
        "dock_turned_into_the_wall",
    ],
)
def test_a_basin_scenario_placing_things_outside_the_basin_is_refused(tmp_path, old, new, message):
    """At the line of what is outside: a field, a tag of the list, a named start."""
    named = message.split(":")[0]
    text, line = _edited("basin", old, new, named.split("[")[0].split(".")[0])
    rows = text.splitlines()
    if named.startswith("tags["):
        line = 1 + next(i for i, r in enumerate(rows) if r.startswith(f"  - {{id: {named[5]},"))
    elif named in ("dock.position", "start.position"):  # at its position, not at its section
        line += 1 + next(i for i, r in enumerate(rows[line:]) if r.strip().startswith("position:"))
    elif named.startswith("starts."):
        line = 1 + next(i for i, r in enumerate(rows) if r.startswith(f"  {named[7:]}:"))
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    res = icedock("run", MISSION, "--scenario", path, "--dry-run")
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert f"{path}:{line}:" in res.stderr and f": Scenario: {message}" in res.stderr, res.stderr
    assert BASIN in res.stderr


@pytest.mark.parametrize(
    "new, where",
    [
        ("position: [0.0, 500.0, 2.5]", "[0, 500, 2.5]"),  # east of the lake's shore
        ("position: [0.0, 50.0, 0.2]", "[0, 50, 0.2]"),  # in the ice (draft 0.45 m), not the hole
        ("position: [0.0, 5.0, 40.0]", "[0, 5, 40]"),  # under the bottom, 24.1 m deep there
    ],
)
def test_the_lake_scenario_refuses_a_dock_out_of_its_water(new, where):
    text, line = _edited("lake_under_ice", "position: [0.0, 5.0, 2.5]", new, "dock")
    line += 1 + next(i for i, r in enumerate(text.splitlines()[line:]) if "position:" in r)
    with pytest.raises(InputError) as err:
        load_text(Scenario, text)
    message = str(err.value)
    assert f"<string>:{line}:" in message
    assert f"Scenario: dock.position: the docking goal at NED {where} m" in message
    assert "outside the lake: north -100 to 300 m, east -150 to 150 m" in message


@pytest.mark.parametrize("name", ["basin", "lake_under_ice"])
def test_the_packaged_scenarios_and_their_starts_load_and_build(name):
    scenario = load_scenario(name)
    for start in scenario.starts:
        assert load_scenario(f"{name}:{start}").start == scenario.starts[start]
    for given in [name, *(f"{name}:{start}" for start in scenario.starts)]:
        assert check(RunOptions(mission=MISSION, scenario=given)) == [], given


@pytest.mark.parametrize(
    "old, new, field, message",
    [
        # the centre in the water, in the dock's 4 m face panel (its front at north 7.22 m)
        (
            "position: [0.0, 0.0, 1.5]\n  yaw_deg: 0.0",
            "position: [7.22, 1.5, 2.5]\n  yaw_deg: 0.0",
            "start",
            "start: the hull would start 0.64 m inside 'dock_panel_port' at NED [7.22, 1.5, 2.5]"
            " m, heading 0.0°",
        ),
        # the centre 0.1 m from the east wall, facing it: the nose 0.8 m into it
        (
            "position: [0.0, 0.0, 1.5]\n  yaw_deg: 0.0\n  position_jitter_m: 0.3",
            "position: [0.0, 9.9, 1.5]\n  yaw_deg: 90.0\n  position_jitter_m: 0.0",
            "start",
            "start: the hull would start 0.80 m inside 'basin_wall_east' at NED [0, 9.9, 1.5] m,"
            " heading 90.0°",
        ),
        # clear at its nominal pose, but a seed's may be 0.3 m east and turned by 10°, its
        # tail 0.3 + 0.76 sin 10° + 0.14 m further east than the centre: 7 cm into the wall
        (
            "position: [0.0, 0.0, 1.5]\n  yaw_deg: 0.0",
            "position: [0.0, 9.5, 1.5]\n  yaw_deg: 0.0",
            "start",
            "start: the hull would start 0.07 m inside 'basin_wall_east' at NED [-0.3, 9.8, 1.35]"
            " m, heading -10.0° (a seed's start, within the jitter ±0.3 m, ±10°)",
        ),
    ],
    ids=["in_the_dock_panel", "nose_in_a_wall", "jitter_into_a_wall"],
)
def test_a_start_with_the_hull_in_a_solid_is_refused_at_its_line(
    tmp_path, old, new, field, message
):
    """Such a start built and flew: MuJoCo threw the vehicle out at the first step and the run
    reported a success with its estimate 15-55 m off (an audit)."""
    text, line = _edited("basin", old, new, field)
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    res = icedock("run", MISSION, "--scenario", path, "--dry-run")
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert f"{path}:{line}:1: Scenario: start: the hull would start" in res.stderr, res.stderr
    assert message in res.stderr, res.stderr


def test_a_named_start_in_a_solid_is_named_at_its_own_line(tmp_path):
    text, _ = _edited("basin", "position: [4.0, 0.0, 0.0]", "position: [1.78, 1.5, 0.0]", "start")
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    line = 1 + [row.split("#")[0].rstrip() for row in text.splitlines()].index("  front:")
    res = icedock("run", MISSION, "--scenario", f"{path}:front", "--dry-run")
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert f"{path}:{line}:3: Scenario: start: the hull would start" in res.stderr, res.stderr
    assert "inside 'dock_panel_" in res.stderr


@pytest.mark.parametrize(
    "old, new, message",
    [
        (  # tag 2 moved onto tag 1
            "{id: 2, size: 0.70, position: [1.783, 0.6500, 1.1258]}",
            "{id: 2, size: 0.70, position: [1.783, 1.3000, 0.0000]}",
            "tags[2]: tag 2 (0.7 m) is 0 m from tag 1's centre (0.7 m): they overlap",
        ),
        (  # a 9 m tag over the whole panel
            "{id: 1, size: 0.70,",
            "{id: 1, size: 9.0,",
            "tags[1]: tag 1 (9 m) is 2.23 m from tag 0's centre (0.2 m): they overlap",
        ),
    ],
)
def test_tags_that_cover_each_other_are_refused_at_the_tag(old, new, message):
    """An audit: both built and flew; neither tag of a pair can be detected whole."""
    text, _ = _edited("basin", old, new, "tags")
    with pytest.raises(InputError) as err:
        load_text(Scenario, text)
    d = err.value.diagnostics[0]  # the 9 m tag covers the ring's other tags too: each said
    assert d.message == f"Scenario: {message}"
    assert text.splitlines()[d.line - 1].lstrip().startswith(f"- {{id: {message[5]},")
    assert all("they overlap" in other.message for other in err.value.diagnostics)


def test_every_problem_of_a_scenario_is_reported_at_once_at_its_field():
    """An audit: a tag id used twice hid the dock outside the water and two overlapping tags
    (each reported only once the one before was fixed), and both were at a section's line."""
    text, _ = _edited("basin", "{id: 1,", "{id: 0,", "tags")
    text = text.replace("position: [0.0, 0.0, 1.5]", "position: [0.0, 0.0, 12.5]", 1)
    text = text.replace(
        "{id: 2, size: 0.70, position: [1.783, 0.6500, 1.1258]}",
        "{id: 2, size: 0.70, position: [1.783, 1.3000, 0.0000]}",
    )
    with pytest.raises(InputError) as err:
        load_text(Scenario, text)
    rows = text.splitlines()
    found = {d.message.split(": ")[1]: rows[d.line - 1].strip() for d in err.value.diagnostics}
    assert found == {
        "start.position": "position: [0.0, 0.0, 12.5]",
        "tags[1]": rows[[i for i, r in enumerate(rows) if r.startswith("  - {id: 0,")][1]].strip(),
        "tags[2]": "- {id: 2, size: 0.70, position: [1.783, 1.3000, 0.0000]}",
    }, found


def test_a_docked_start_with_the_dock_against_a_wall_is_refused(tmp_path):
    """An audit: the dock turned to face the north wall (its face tags removed, which would be
    outside the water) put the docked hull 0.8 m into the wall; MuJoCo threw it out and the
    run reported success."""
    text, _ = _edited("basin", "yaw_deg: 180.0", "yaw_deg: 0.0", "dock")
    rows = [row for row in text.splitlines() if "size: 0.70" not in row]
    front = next(i for i, row in enumerate(rows) if row.startswith("  front:"))
    del rows[front : front + 5]  # 4 m in front of the dock: now beyond the wall
    text = "\n".join(rows) + "\n"
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    res = icedock("run", MISSION, "--scenario", f"{path}:docked", "--dry-run")
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert "start: the hull in the dock would be 0.80 m inside 'basin_wall_north'" in res.stderr


def _plan(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "waypoints.yaml"
    path.write_text(text)
    return path


def test_a_waypoint_outside_the_basin_stops_the_campaign_before_it_starts(tmp_path):
    path = _plan(
        tmp_path, "waypoints:\n  - {name: ok, x: 7, y: 0}\n  - {name: near, x: 5, y: 100}\n"
    )
    out = tmp_path / "out"
    res = icedock("campaign", "--waypoints", path, "--out", out)
    assert res.returncode == 2 and "Traceback" not in res.stderr and not out.exists()
    # the dock at 9 m north faces south: 5 m out and 100 m to its right is 100 m west
    assert f"{path}:3:5: waypoints[1] (near): x 5, y 100 m in the dock frame at 1.5 m" in res.stderr
    assert f"is NED [4, -100, 1.5] m, {BASIN}" in res.stderr


def test_every_bad_depth_and_waypoint_is_named_at_its_line(tmp_path):
    path = _plan(
        tmp_path,
        "waypoints:\n"
        "  - {name: behind, x: -3, y: 0}\n"  # behind the dock: 12 m north, in the wall
        "  - {name: behind, x: 7, y: 0}\n"
        "  - {name: ' ', x: 6, y: 0}\n"  # no name: the report names a sequence by it
        "depths_m:\n  - -1\n  - .nan\n  - 50\n  - 3.5\n",
    )
    with pytest.raises(InputError) as err:
        campaign.load_plan(path)
    lines = [(d.line, d.message.split(":")[0]) for d in err.value.diagnostics]
    assert lines == [
        (2, "waypoints[0] (behind)"),
        (3, "waypoints[1]"),  # the name used twice
        (4, "waypoints[2]"),  # the name empty
        (6, "depths_m[0]"),
        (7, "SeriesPlan.depths_m[1]"),
        (8, "depths_m[2]"),
    ]
    messages = [d.message for d in err.value.diagnostics]
    assert "at 3.5 m is NED [12, 0, 3.5] m" in messages[0] and "used twice" in messages[1]
    assert messages[2] == "waypoints[2]: name ' ' is empty"
    assert "-1 m: a sequence flies at least 0.3 m deep" in messages[3]
    assert "finite number" in messages[4] and f"50 m is {BASIN}" in messages[5]


def test_the_paper_plan_and_a_plan_at_the_basins_edges_load(tmp_path):
    assert len(campaign.load_plan(campaign.default_waypoints()).sequences()) == 10
    # 19 m out of the dock is 1 m from the south wall, 9.9 m to its right 0.1 m from the west
    # wall, 7.9 m deep 0.1 m above the floor: all in the water
    path = _plan(tmp_path, "waypoints:\n  - {name: far, x: 19, y: 9.9}\ndepths_m: [0.3, 7.9]\n")
    assert len(campaign.load_plan(path).sequences()) == 2


@pytest.mark.parametrize(
    "old, new, below_dock, message",
    [
        # 1e300° builds a rotation (sin and cos of anything are numbers) that no one meant
        (
            "yaw_deg: 180.0",
            "yaw_deg: 1.0e+300",
            2,
            "dock.yaw_deg: value 1e+300 deg out of range [-360.0, 360.0]",
        ),
        # wider than the 0.28 m hull, not than the tube's rods behind it (0.37 m across their
        # axes): the arms would point outwards and guide nothing in
        (
            "entrance_diameter: 0.95",
            "entrance_diameter: 0.36",
            3,
            "entrance_diameter: 0.36 m is no funnel: the tube behind it is 0.37 m across",
        ),
        # issue 3: at most 3.5 hull diameters (an audit found 3 m accepted)
        (
            "entrance_diameter: 0.95",
            "entrance_diameter: 0.99",
            3,
            "entrance_diameter: 0.99 m is wider than 3.5 x the vehicle's 0.28 m hull (0.98 m)",
        ),
    ],
    ids=["heading_beyond_a_turn", "funnel_no_wider_than_its_tube", "funnel_wider_than_3.5_hulls"],
)
def test_a_dock_that_cannot_be_meant_is_refused_at_its_line(
    tmp_path, old, new, below_dock, message
):
    text, line = _edited("basin", old, new, "dock")
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    res = icedock("run", MISSION, "--scenario", path, "--dry-run")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{path}:{line + below_dock}:" in res.stderr and message in res.stderr


def test_a_mission_waypoint_outside_the_basin_is_refused_before_the_run(tmp_path):
    """The vehicle is told the basin's extent (the map a user gives it): a waypoint in the file
    outside it is refused at its line by --dry-run and by the run, which flies nothing."""
    text = MISSION.read_text()
    path = tmp_path / "m.yaml"
    path.write_text(text.replace("x: 6.06, y: 3.5, z: 1.5", "x: 6.06, y: 3.5, z: 9.5", 1))
    line = 1 + next(i for i, s in enumerate(text.splitlines()) if "name: visit" in s)
    for args in (["--dry-run"], ["--log", tmp_path / "log.jsonl"]):
        res = icedock("run", path, *args)
        assert res.returncode == 2 and "Traceback" not in res.stderr
        assert (
            f"{path}:{line}:" in res.stderr and "GoToWaypoint(visit): waypoint 1: NED" in res.stderr
        )
        assert (
            "9.5] m (placed by the dock pose it is told, which may be 0.57 m off there) is " + BASIN
            in res.stderr
        )
    assert not (tmp_path / "log.jsonl").exists()
