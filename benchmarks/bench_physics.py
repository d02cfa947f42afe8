"""Physics step time and real-time factor of the simulated AUV.

    python benchmarks/bench_physics.py [--seconds 20]

Prints, in the same run, the bare MuJoCo step of the same model (the peer: what MuJoCo costs
without icedock's hydrodynamics) and icedock's full step (Fossen terms applied each step),
for the vehicle in open water and, where the basin exists, pressed into the docking cone.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import mujoco
import numpy as np
from icedock.contracts import euler_to_matrix
from icedock.sim.scenario import load_scenario, realise
from icedock.sim.simulator import Simulator
from icedock.sim.world import basin_world, open_water
from icedock.vehicle.params import load_params


def time_steps(step, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        step()
    return (time.perf_counter() - t0) / n


def bench(name: str, sim: Simulator, seconds: float) -> None:
    n = round(seconds / sim.dt)
    if not sim.data.ctrl.any():
        sim.command(np.array([0.5, 0.5, 0.2, 0.2, -0.1, -0.1]))
    bare = time_steps(lambda: mujoco.mj_step(sim.model, sim.data), n)
    full = time_steps(sim.step, n)
    print(
        f"{name:<28} bare mj_step {bare * 1e6:7.1f} µs | icedock step {full * 1e6:7.1f} µs "
        f"| real-time factor {sim.dt / full:6.0f}x (dt {sim.dt * 1e3:.0f} ms)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per case")
    args = ap.parse_args()
    p = load_params()
    bench("open water", Simulator(open_water(p), p), args.seconds)
    sim = resting_in_dock(p)
    bench(f"in the dock ({sim.data.ncon} contacts)", sim, args.seconds)


def resting_in_dock(p) -> Simulator:
    """The vehicle pushed onto the end stop: the hull touches the stop ring and tube rods."""
    scenario = load_scenario("basin")
    dock = scenario.dock
    world = dataclasses.replace(
        realise(scenario, np.random.default_rng(0)),
        start_position=dock.to_nav([p.length / 2 + 0.002, 0.0, 0.0]),
        start_c_b_n=euler_to_matrix(0.0, 0.0, dock.docked_heading),
    )
    sim = Simulator(basin_world(world, p), p)
    sim.command(np.array([0.2, 0.2, 0.0, 0.0, 0.0, 0.0]))
    sim.step(500)
    return sim


if __name__ == "__main__":
    main()
