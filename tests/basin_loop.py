"""Test helpers: the basin world with the controller closed on the *true* state.

Issue-3 acceptance is about physics and control alone, so the loop here reads truth; the
runtime (``icedock run``) closes it on the vehicle's own estimate instead.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from icedock.contracts import Waypoint, YawMode, euler_to_matrix
from icedock.sim.scenario import load_scenario, realise
from icedock.sim.simulator import Simulator
from icedock.sim.world import basin_world
from icedock.vehicle.control import ControlConfig, Controller, Reference
from icedock.vehicle.guidance import LineOfSight
from icedock.vehicle.params import Mismatch, draw_truth, load_params

FRESH = 1000.0
SCENARIO = load_scenario("basin")
DOCK = SCENARIO.dock
NOSE = load_params().length / 2.0  # m, nose tip ahead of CO


def basin(mismatch: Mismatch = Mismatch(), seed: int = 1, start=None, c_b_n=None):
    """(simulator, nominal params) in the basin; the vehicle at ``start`` (NED) if given."""
    nominal = load_params()
    truth = draw_truth(nominal, mismatch, np.random.default_rng(seed), FRESH)
    world = realise(SCENARIO, np.random.default_rng(seed))
    if start is not None:
        world = dataclasses.replace(
            world, start_position=np.asarray(start, float), start_c_b_n=c_b_n
        )
    return Simulator(basin_world(world, truth), truth, FRESH), nominal


def fig7_waypoints(distance: float = 7.0, depths=(1.5, 3.5), angles_deg=(-60, -30, 0, 30, 60)):
    """The paper's fig. 7 pattern: five waypoints around the dock at two depths, facing the dock."""
    out = []
    for depth in depths:
        for a in np.deg2rad(angles_deg):
            p = DOCK.to_nav([distance * np.cos(a), distance * np.sin(a), 0.0])
            p[2] = depth
            to_dock = np.asarray(DOCK.position) - p
            out.append(
                Waypoint(
                    p, np.array([0.0, 0.0, np.arctan2(to_dock[1], to_dock[0])]), YawMode.FACE_PATH
                )
            )
    return out


def nose_in_dock(sim: Simulator) -> np.ndarray:
    """Nose tip in the dock frame (x out of the dock; 0 when docked)."""
    st = sim.truth()
    return DOCK.c_d_n.T @ (st.position + st.c_b_n @ [NOSE, 0.0, 0.0] - np.asarray(DOCK.position))


def drive_into_dock(
    lateral_m: float, angle_deg: float, thrust_fraction: float, seconds: float = 40.0
):
    """Aim the vehicle at the funnel mouth ``angle_deg`` off the axis, ``lateral_m`` off it, and
    push it forward with a constant fraction of the surge thrusters' maximum while the controller
    holds yaw, pitch and depth (surge and sway left free, as the funnel must do the guiding).

    Returns (simulator, switch-force history).
    """
    heading = DOCK.docked_heading + np.deg2rad(angle_deg)
    c = euler_to_matrix(0.0, 0.0, heading)
    mouth = DOCK.to_nav([DOCK.tube_length + DOCK.funnel_length, 0.0, 0.0])
    start = mouth - c @ [2.5 + NOSE, 0.0, 0.0] + DOCK.c_d_n @ [0.0, lateral_m, 0.0]
    sim, nominal = basin(start=start, c_b_n=c)
    wn = list(ControlConfig().natural_frequency)
    wn[0] = wn[1] = 0.0
    ctl = Controller(nominal, ControlConfig(natural_frequency=tuple(wn)))
    push = np.array([thrust_fraction * nominal.max_thrusts()[:2].sum(), 0, 0, 0, 0, 0])
    switch = []
    for _ in range(round(seconds * ctl.cfg.rate_hz)):
        st = sim.truth()
        ref = Reference(
            position=np.array([st.position[0], st.position[1], start[2]]), c_ref_n=c, wrench_b=push
        )
        sim.command(ctl.update(st.position, st.c_b_n, st.nu, ref))
        sim.step(round(1.0 / (ctl.cfg.rate_hz * sim.dt)))
        switch.append(sim.switch_force())
    return sim, np.array(switch)


def fly_to(
    sim: Simulator,
    ctl: Controller,
    los: LineOfSight,
    wp: Waypoint,
    timeout: float,
    hold: float = 0.0,
):
    """Fly to ``wp`` on truth; returns (reached, time taken, per-step log of (position,
    rpy-free C))."""
    st = sim.truth()
    los.set_waypoint(wp, st.position)
    substeps = round(1.0 / (ctl.cfg.rate_hz * sim.dt))
    t0, reached_at, log = sim.time, None, []
    while sim.time - t0 < timeout:
        st = sim.truth()
        ref = los.reference(st.position, st.c_b_n, ctl.dt)
        sim.command(ctl.update(st.position, st.c_b_n, st.nu, ref))
        sim.step(substeps)
        st = sim.truth()
        log.append((st.position.copy(), st.c_b_n.copy()))
        if reached_at is None and los.reached(st.position, st.c_b_n, st.c_b_n @ st.nu[:3]):
            reached_at = sim.time
        if reached_at is not None and sim.time - reached_at >= hold:
            break
    return reached_at is not None, (reached_at or sim.time) - t0, log
