"""The dock is real geometry: the vehicle docks along the axis, is guided in from off-axis, and
gets physically stuck when it comes in wrong — the case the docking algorithm must detect."""

import numpy as np
from basin_loop import DOCK, drive_into_dock, nose_in_dock
from icedock.sim import dock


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
