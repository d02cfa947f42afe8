"""What a recording costs: the slow-down of a geometric docking run, and the file size of a
rendered one with images, against issue 13's budgets (≤ 20 % slower; ≤ 50 MB for 3 minutes).

    python benchmarks/bench_recording.py [--mission missions/basin_docking.yaml] [--seeds 1 2 3]
                                         [--render-seconds 180]

Each seed runs twice in this process, without and with ``--record``, alternating so that a busy
machine slows both alike; the ratio of the summed wall times is the slow-down.  Then one
rendered run with the default image settings records for ``--render-seconds`` of simulated time
(the mission is cut there if it lasts longer; the size is scaled to 3 minutes if it is shorter).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from icedock.app.runtime import RecordingOptions, Run, RunOptions

REPO = Path(__file__).resolve().parent.parent
SLOWDOWN_BUDGET = 1.20
SIZE_BUDGET_MB, SIZE_BUDGET_S = 50.0, 180.0


def wall(mission: Path, seed: int, camera: str, record: Path | None, seconds: float) -> dict:
    opts = RunOptions(
        mission=mission,
        seed=seed,
        camera=camera,
        max_sim_time=seconds,
        recording=RecordingOptions(path=record),
    )
    return Run(opts).execute()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", type=Path, default=REPO / "missions" / "basin_docking.yaml")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--render-seconds", type=float, default=SIZE_BUDGET_S)
    args = ap.parse_args()
    out = Path(tempfile.mkdtemp(prefix="icedock-bench-rec-"))
    plain = recorded = 0.0
    print(f"geometric camera, {args.mission.name}:")
    for seed in args.seeds:
        a = wall(args.mission, seed, "geometric", None, 1800.0)
        b = wall(args.mission, seed, "geometric", out / f"g{seed}.rrd", 1800.0)
        same = [
            k
            for k in ("outcome", "sim_time_s", "localization", "events", "docked", "attempts")
            if a[k] != b[k]
        ]
        assert not same, f"recording changed the run: {same}"
        plain, recorded = plain + a["wall_time_s"], recorded + b["wall_time_s"]
        size = (out / f"g{seed}.rrd").stat().st_size / 1e6
        print(
            f"  seed {seed}: {a['sim_time_s']:.1f} s simulated; {a['wall_time_s']:.2f} s without, "
            f"{b['wall_time_s']:.2f} s with "
            f"a recording ({size:.2f} MB, {1e3 * size / b['sim_time_s']:.1f} kB per simulated s)"
        )
    ratio = recorded / plain
    print(
        f"  slow-down {ratio:.3f}x (budget {SLOWDOWN_BUDGET:.2f}x): "
        f"{'within' if ratio <= SLOWDOWN_BUDGET else 'OVER'}"
    )
    r = wall(args.mission, args.seeds[0], "render", out / "render.rrd", args.render_seconds)
    size = (out / "render.rrd").stat().st_size / 1e6
    scaled = size * SIZE_BUDGET_S / r["sim_time_s"]
    print(
        f"rendered camera, seed {args.seeds[0]}: {r['sim_time_s']:.1f} s simulated, "
        f"{r['sensors']['camera']['samples']} frames, "
        f"{size:.1f} MB recorded -> {scaled:.1f} MB per {SIZE_BUDGET_S:.0f} s "
        f"(budget {SIZE_BUDGET_MB:.0f} MB): "
        f"{'within' if scaled <= SIZE_BUDGET_MB else 'OVER'}"
    )
    print(f"recordings left in {out}")


if __name__ == "__main__":
    main()
