"""The dock is real geometry: the vehicle docks along the axis, is guided in from off-axis, and
gets physically stuck when it comes in wrong — the case the docking algorithm must detect."""

import numpy as np
from basin_loop import DOCK, NOSE, basin, drive_into_dock, nose_in_dock
from icedock.contracts import euler_to_matrix
from icedock.sim import dock
from icedock.vehicle.control import ControlConfig, Controller, Reference


def test_on_axis_vehicle_enters_and_closes_the_switch():
    sim, switch = drive_into_dock(lateral_m=0.0, angle_deg=0.0, thrust_fraction=0.1)
    nose = nose_in_dock(sim)
    # resting on the end stop: nose at the docking goal (contact penetration is millimetres)
    assert abs(nose[0]) < 0.005 and np.hypot(nose[1], nose[2]) < DOCK.radial_clearance
    assert switch[-50:].min() > DOCK.switch_threshold  # latched, and pressed by the thrust
    # the stop carries the thrust: the switch sums contact *normal* forces, which lean on the
    # nose hemisphere by acos(reach / (r + r_rod)) from the axis; 10 % for the truth thruster gains
    r = 0.14 + dock.STOP_ROD_RADIUS
    expected = 0.1 * 80.0 * r / np.sqrt(r**2 - dock.STOP_APOTHEM**2)
    # the contact force chatters by ±2 N from one 50 Hz sample to the next, so a 1 s mean
    # still moves by ~1 N with round-off in the controller; the last 10 s average that out
    assert abs(switch[-500:].mean() - expected) < 0.1 * expected
    assert np.linalg.norm(sim.truth().nu[:3]) < 0.005


def test_off_axis_start_is_guided_in_by_the_funnel():
    sim, switch = drive_into_dock(lateral_m=0.2, angle_deg=0.0, thrust_fraction=0.1)
    nose = nose_in_dock(sim)
    assert abs(nose[0]) < 0.005 and np.hypot(nose[1], nose[2]) < DOCK.radial_clearance
    assert switch[-50:].min() > DOCK.switch_threshold


def test_35_degree_approach_gets_stuck_on_an_arm_with_switch_open():
    sim, switch = drive_into_dock(lateral_m=0.0, angle_deg=35.0, thrust_fraction=0.3)
    nose = nose_in_dock(sim)
    assert nose[0] > DOCK.tube_length  # caught in the funnel, outside the receptacle tube
    assert nose[0] < DOCK.tube_length + DOCK.funnel_length  # but past the mouth: on the arms
    assert switch.max() == 0.0  # never touched the end stop
    assert np.linalg.norm(sim.truth().nu[:3]) < 0.01  # stopped despite 30 % thrust
    # mouth, stop and goal figures the docs quote
    assert DOCK.entrance_diameter <= 3.5 * 0.28


def _pressed_into_the_tube(push_b, yaw_free: bool = False):
    """A hull started with its nose 3 cm out of the stop and pushed by ``push_b`` (a body wrench:
    N, N·m) for 10 s, surge and sway (and yaw, if ``yaw_free``) left to the push: the judge
    watching it, its nose tip and its nose hemisphere's centre in the dock frame."""
    from icedock.app.judge import DockingJudge
    from icedock.vehicle.params import load_params

    hull_radius = load_params().diameter / 2.0
    c = euler_to_matrix(0.0, 0.0, DOCK.docked_heading)
    start = DOCK.to_nav([0.03, 0.0, 0.0]) - c @ [NOSE, 0.0, 0.0]  # nose in the tube, 3 cm out
    sim, nominal = basin(start=start, c_b_n=c)
    judge = DockingJudge(sim, DOCK, NOSE, hull_radius)
    wn = list(ControlConfig().natural_frequency)
    wn[0] = wn[1] = 0.0  # surge and sway free: the push decides them
    if yaw_free:
        wn[5] = 0.0
    ctl = Controller(nominal, ControlConfig(natural_frequency=tuple(wn)))
    push = np.array([0.1 * nominal.max_thrusts()[:2].sum(), *push_b])
    for _ in range(round(10.0 * ctl.cfg.rate_hz)):
        st = sim.truth()
        ref = Reference(position=start.copy(), c_ref_n=c, wrench_b=push)
        sim.command(ctl.update(st.position, st.c_b_n, st.nu, ref))
        sim.step(round(1.0 / (ctl.cfg.rate_hz * sim.dt)))
        judge.sample(sim.truth())
    centre = judge.nose_in_dock(point_b=np.array([NOSE - hull_radius, 0.0, 0.0]))
    return sim, judge, nose_in_dock(sim), centre, hull_radius


def test_a_nose_pushed_off_centre_rests_short_of_the_goal_by_the_seat_geometry_and_is_docked():
    """Pushed sideways as well as forward, the nose climbs one rod of the end-stop frame and
    rests on it higher up its curve than a centred nose on all four: short of the goal by
    seat_shortfall, which the judge allows; a rule on the nose tip alone (within 5 mm of the
    goal) would call this vehicle, pressed on the switch and at rest, undocked."""
    from icedock.app.judge import AXIAL_TOLERANCE

    sim, judge, nose, centre, hull_radius = _pressed_into_the_tube([20.0, 0, 0, 0, 0])
    seat = dock.seat_shortfall(centre[1:], hull_radius)
    assert seat > 3 * AXIAL_TOLERANCE  # the seat is well out of the goal
    assert abs(nose[0] - seat) < 0.002  # resting on the rod: contact penetration only
    assert sim.switch_force() > DOCK.switch_threshold
    assert judge.docked()


# a sideways push towards the gap between two of the tube's rods (rods at 2πk/n in the dock's
# y-z plane; the vehicle faces into the dock, so body y, z are the dock's −y, +z)
_TO_GAP = np.pi / DOCK.tube_rods


def test_a_hull_pushed_towards_a_gap_between_rods_stops_at_the_free_radius():
    """The tube's free radius is geometry (``dock.free_radius``): pushed hard towards the gap
    between two rods, and turned so that it leans on them, the hull's nose hemisphere comes to
    rest on both, its centre off the axis by that radius (to contact penetration)."""
    push = [80.0 * np.cos(_TO_GAP), 80.0 * np.sin(_TO_GAP), 0.0, 0.0, -10.0]
    _, _, _, centre, hull_radius = _pressed_into_the_tube(push, yaw_free=True)
    free = dock.free_radius(DOCK, hull_radius)
    assert free > DOCK.radial_clearance  # between two rods there is a little more room
    assert abs(np.hypot(centre[1], centre[2]) - free) < 0.001


def test_a_tilted_hull_on_the_stop_is_docked_with_its_tip_beyond_the_clearance():
    """The paper-replica campaign's one false claim (docs/campaigns.md): at rest, 15 N on the
    switch, nose on the stop, the hull resting on one side of the tube's front ring and so
    tilted, its tip 36.9 mm off the axis, beyond the clearance + 5 mm the judge then allowed
    the tip.  A sphere's offset does not depend on its tilt: the judge bounds the nose
    hemisphere's centre by the free radius instead.  Pushed sideways and turned, this hull's
    tip is as far out, its hemisphere's centre inside the tube, and it is docked."""
    from icedock.app.judge import AXIAL_TOLERANCE

    push = [60.0 * np.cos(_TO_GAP), 60.0 * np.sin(_TO_GAP), 0.0, 0.0, -10.0]
    sim, judge, nose, centre, hull_radius = _pressed_into_the_tube(push, yaw_free=True)
    assert np.hypot(nose[1], nose[2]) > DOCK.radial_clearance + AXIAL_TOLERANCE
    assert np.hypot(centre[1], centre[2]) <= dock.free_radius(DOCK, hull_radius) + 0.001
    assert sim.switch_force() > DOCK.switch_threshold
    assert judge.docked()
