"""How still is a vehicle whose nose presses the end-stop switch?  The figures behind the
zero-velocity update's ``hold`` and ``sigma`` (docs/localization.md, "The dock's switch").

    python docs/localization_eval/still_in_the_dock.py docs/localization_eval/dock_and_stay.yaml
    python docs/localization_eval/still_in_the_dock.py docs/localization_eval/dock_and_stay.yaml \
        --no-zero-velocity

Flies the mission through ``Run`` (geometric camera) and reads, at every control step, the
switch's force (MuJoCo's touch sensor, truth) and the true and estimated velocity of the body
origin in n.  Prints each stretch of steps with the force above the scenario's closing
threshold (the bounce), up to the first that lasts a second: its span, the largest and rms true
speed, and the estimate's rms velocity error; then the same over the rest of the run, with how
often the switch opened (with the zero-velocity update, or without it: ``--no-zero-velocity``).
"""

import argparse
import os
from pathlib import Path

import numpy as np
from icedock.app.runtime import Run, RunOptions
from icedock.estimation.config import LocalizationConfig, ZeroVelocityConfig


def main() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mission", type=Path)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--until", type=float, default=600.0, help="simulated s to stop at")
    ap.add_argument("--no-zero-velocity", action="store_true", help="the switch not fused")
    a = ap.parse_args()
    localization = LocalizationConfig(
        zero_velocity=ZeroVelocityConfig(enabled=not a.no_zero_velocity)
    )
    run = Run(
        RunOptions(mission=a.mission, seed=a.seed, max_sim_time=a.until, localization=localization)
    )
    threshold = run.scenario.dock.switch_threshold
    rows: list[list[float]] = []

    def trace(t, truth, est) -> None:
        v_true = truth.c_b_n @ truth.nu[:3]
        rows.append([t, run.world.sim.switch_force(), *v_true, *(est.c_b_n @ est.velocity_b)])

    run.evaluation.listeners.append(trace)
    summary = run.execute()
    trace_rows = np.array(rows)
    dt = np.diff(trace_rows[:2, 0])[0]
    closed = np.flatnonzero(trace_rows[:, 1] > threshold)
    print(f"{a.mission} seed {a.seed}: {summary['outcome']} at {summary['sim_time_s']:.1f} s")
    print("closed from-to (s)  steps  true speed max / rms (mm/s)  estimate error rms (mm/s)")
    for stretch in np.split(closed, np.flatnonzero(np.diff(closed) > 1) + 1):
        if not len(stretch):
            continue
        seg = trace_rows[stretch]
        print(f"{seg[0, 0]:7.2f}-{seg[-1, 0]:7.2f}  {len(seg):5d}  " + _speeds(seg))
        if len(seg) * dt >= 1.0:
            break  # settled: the rest in one line
    rest = trace_rows[stretch[0] :]
    opened = rest[:, 1] <= threshold
    print(
        f"from {rest[0, 0]:.2f} s to the end: switch open in {opened.sum()} of {len(rest)} steps "
        f"({np.count_nonzero(np.diff(opened.astype(int)) == 1)} openings); " + _speeds(rest)
    )


def _speeds(rows: np.ndarray) -> str:
    """The true speed's max / rms and the estimate's rms velocity error, mm/s."""
    speed = np.linalg.norm(rows[:, 2:5], axis=1)
    error = np.linalg.norm(rows[:, 5:8] - rows[:, 2:5], axis=1)
    return (
        f"true speed {1e3 * speed.max():.1f} / {1e3 * np.sqrt(np.mean(speed**2)):.1f}, "
        f"estimate error {1e3 * np.sqrt(np.mean(error**2)):.1f}"
    )


if __name__ == "__main__":
    main()
