"""Real-time factor of a mission in both camera modes, and where the wall time goes.

    python benchmarks/bench_run.py [--mission tests/missions/two_waypoints.yaml] [--seconds 60]

Runs the same mission, scenario and seed with the geometric and the rendered camera, and prints
the real-time factor and the wall time per component (physics, sensors, camera, estimator,
control, tree, evaluation and recording).  The camera's share of the sensors is measured by
timing the camera's ``measure`` (rendering + detection, or the geometric projection), and in
rendered mode the split between rendering and detection by timing those two calls.
"""

from __future__ import annotations

import argparse
import functools
import time
from pathlib import Path

from icedock.app.runtime import Run, RunOptions

REPO = Path(__file__).resolve().parent.parent


def timed(obj, name: str, bucket: dict, key: str) -> None:
    """Wrap ``obj.name`` so its wall time accumulates in ``bucket[key]`` (measurement only)."""
    fn = getattr(obj, name)

    @functools.wraps(fn)
    def wrapper(*a, **kw):
        t0 = time.perf_counter()
        try:
            return fn(*a, **kw)
        finally:
            bucket[key] = bucket.get(key, 0.0) + time.perf_counter() - t0

    setattr(obj, name, wrapper)


def bench(mission: Path, camera: str, seconds: float, seed: int) -> None:
    run = Run(RunOptions(mission=mission, seed=seed, camera=camera, max_sim_time=seconds))
    extra: dict[str, float] = {}
    cam = run.world.sensors.get("camera")
    timed(cam, "measure", extra, "camera")
    if camera == "render":
        timed(cam.impl, "render", extra, "  rendering")
        timed(cam.impl, "detect", extra, "  detection")
    s = run.execute()
    parts = dict(s["wall_time_breakdown_s"])
    parts["sensors"] -= extra["camera"]  # the camera is reported on its own line
    parts.update(extra)
    print(
        f"\n{camera:>9} camera: {s['sim_time_s']:.0f} s simulated in {s['wall_time_s']:.1f} s "
        f"-> real-time factor {s['real_time_factor']:.1f}x"
    )
    for name, wall in parts.items():
        print(
            f"    {name:<26} {wall:7.2f} s  {100 * wall / s['wall_time_s']:5.1f} %  "
            f"({1e3 * wall / s['sim_time_s']:6.1f} ms per simulated s)"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--mission", type=Path, default=REPO / "tests" / "missions" / "two_waypoints.yaml"
    )
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per mode")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    for camera in ("geometric", "render"):
        bench(args.mission, camera, args.seconds, args.seed)


if __name__ == "__main__":
    main()
