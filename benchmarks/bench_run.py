"""Speed of a docking run against its floors, measured in the same benchmark run (issue 14).

    python benchmarks/bench_run.py [--mission missions/basin_docking.yaml] [--seeds 1 2 3]
                                   [--seconds S] [--no-render] [--no-pair]

Machines here differ 3-4x in speed from day to day, so every figure is a ratio to a floor
measured by the same invocation, on the same model:

* **physics floor**: 500 bare ``mj_step`` of the run's own MuJoCo model (one simulated second
  of physics with no hydrodynamics, sensors or software);
* **render floor**: one bare ``mujoco.Renderer`` frame of the vehicle's camera, 640x480, in the
  basin, plus OpenCV's AprilTag detection on it (shadows and reflections off, as the runs);
* **UKF floor**: filterpy's ``UnscentedKalmanFilter`` predict and update at the INS dimension
  (17) with linear models, the cost of the unscented algebra alone.

Then each seed's docking run, geometric and rendered, each in its own spawned process (one
BLAS thread, as campaign workers), reports wall time per simulated second by component and its
peak RSS; two geometric runs side by side in two processes give the scaling. The targets:
geometric <= 25x the physics floor; rendered <= 1.3x (frames rendered x render floor + the
geometric run's time); peak RSS <= 400 MB; two workers <= 1.1x one. docs/performance.md keeps
the figures.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one BLAS thread, as a campaign worker
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import multiprocessing
import resource
import statistics
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
STEPS_PER_SIM_S = 500  # the 2 ms physics step


def _best_of(fn, repeats: int = 5) -> float:
    """The fastest of ``repeats`` timings of ``fn()`` (s): the floor, least disturbed."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def physics_floor(model, qpos: np.ndarray, steps: int = 1000) -> float:
    """Seconds for one simulated second of bare ``mj_step`` of ``model`` from ``qpos``."""
    import mujoco

    data = mujoco.MjData(model)

    def run() -> None:
        mujoco.mj_resetData(model, data)
        data.qpos[:] = qpos
        for _ in range(steps):
            mujoco.mj_step(model, data)

    return _best_of(run) * STEPS_PER_SIM_S / steps


def render_floor(model, qpos: np.ndarray, frames: int = 20) -> float:
    """Seconds for one bare 640x480 render of the front camera plus tag detection."""
    import cv2
    import mujoco
    from icedock.sim.camera import detector_parameters
    from icedock.sim.tags import DICTIONARY

    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    renderer = mujoco.Renderer(model, height=480, width=640)
    for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
        renderer.scene.flags[flag] = False
    detector = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(DICTIONARY), detector_parameters()
    )

    def run() -> None:
        for _ in range(frames):
            renderer.update_scene(data, camera="front")
            detector.detectMarkers(cv2.cvtColor(renderer.render(), cv2.COLOR_RGB2GRAY))

    best = _best_of(run, 3) / frames
    renderer.close()
    return best


def ukf_floor(dim: int = 17, repeats: int = 2000) -> tuple[float, float]:
    """filterpy's UKF predict and update (3-D measurement) at ``dim`` states, s each."""
    from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

    f = np.eye(dim) + np.eye(dim, k=3) * 0.01
    ukf = UnscentedKalmanFilter(
        dim, 3, 0.01, lambda x: x[:3], lambda x, dt: f @ x, MerweScaledSigmaPoints(dim, 1e-3, 2, 0)
    )
    ukf.Q, ukf.R = np.eye(dim) * 1e-6, np.eye(3) * 1e-4
    z = np.zeros(3)
    predict = _best_of(lambda: [ukf.predict() for _ in range(repeats)], 3) / repeats
    update = _best_of(lambda: [(ukf.predict(), ukf.update(z)) for _ in range(repeats)], 3)
    return predict, update / repeats - predict


def one_run(mission: str, camera: str, seed: int, seconds: float | None) -> dict:
    """A run in this (spawned) process: its summary's figures and the process's peak RSS."""
    from icedock.app.runtime import Run, RunOptions

    opts = RunOptions(mission=Path(mission), seed=seed, camera=camera)
    if seconds is not None:
        opts = RunOptions(mission=Path(mission), seed=seed, camera=camera, max_sim_time=seconds)
    t0 = time.perf_counter()
    run = Run(opts)
    setup = time.perf_counter() - t0
    s = run.execute()
    counters = s["sensors"].get("camera", {})
    return {
        "camera": camera,
        "seed": seed,
        "outcome": s["outcome"],
        "sim_s": s["sim_time_s"],
        "wall_s": s["wall_time_s"],
        "setup_s": setup,
        "parts": s["wall_time_breakdown_s"],
        "frames_rendered": counters.get("produced", 0) - counters.get("culled", 0)
        if camera == "render"
        else 0,
        "frames_culled": counters.get("culled", 0),
        "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def model_and_start(mission: str, seed: int):
    """The run's MuJoCo model and its start qpos (for the floors)."""
    from icedock.app.runtime import Run, RunOptions

    run = Run(RunOptions(mission=Path(mission), seed=seed, camera="geometric"))
    sim = run.world.sim
    return sim.model, sim.data.qpos.copy()


def floors(mission: str, seed: int) -> dict:
    """The three floors, measured here and now."""
    model, qpos = model_and_start(mission, seed)
    predict, update = ukf_floor()
    return {
        "physics_s": physics_floor(model, qpos),
        "render_s": render_floor(model, qpos),
        "ukf_predict_s": predict,
        "ukf_update_s": update,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default=str(REPO / "missions" / "basin_docking.yaml"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--seconds", type=float, default=None, help="cap each run (default: whole)")
    ap.add_argument("--no-render", action="store_true", help="skip the rendered runs")
    ap.add_argument("--no-pair", action="store_true", help="skip the two-worker scaling")
    args = ap.parse_args()
    ctx = multiprocessing.get_context("spawn")  # GL is not fork-safe; as campaign workers

    before = floors(args.mission, args.seeds[0])
    runs: list[dict] = []
    with ctx.Pool(1) as pool:
        for camera in ("geometric",) + (() if args.no_render else ("render",)):
            for seed in args.seeds:
                t0 = time.perf_counter()
                runs.append(pool.apply(one_run, (args.mission, camera, seed, args.seconds)))
                runs[-1]["process_wall_s"] = time.perf_counter() - t0
    pair_wall = None
    if not args.no_pair:
        with ctx.Pool(2) as pool:
            t0 = time.perf_counter()
            pool.starmap(
                one_run, [(args.mission, "geometric", s, args.seconds) for s in args.seeds[:2]]
            )
            pair_wall = time.perf_counter() - t0
    after = floors(args.mission, args.seeds[0])
    floor = {k: (before[k] + after[k]) / 2.0 for k in before}
    report(args, floor, before, after, runs, pair_wall)


def _ms_per_sim_s(run: dict) -> float:
    return 1e3 * run["wall_s"] / run["sim_s"]


def report(args, floor, before, after, runs, pair_wall) -> None:
    """Print the floors, the runs, the components and the ratios to the targets."""
    phys = 1e3 * floor["physics_s"]
    print(f"mission {Path(args.mission).name}, seeds {args.seeds}, one BLAS thread per process")
    print("floors (before / after the runs; the ratios use the mean)")
    print(
        f"  500 bare mj_step            {1e3 * before['physics_s']:6.2f} / "
        f"{1e3 * after['physics_s']:6.2f} ms  ({phys / 0.5:.2f} µs a step)"
    )
    print(
        f"  render + detect, 640x480    {1e3 * before['render_s']:6.2f} / "
        f"{1e3 * after['render_s']:6.2f} ms a frame"
    )
    print(
        f"  filterpy UKF, 17 states     predict {1e6 * floor['ukf_predict_s']:.0f} µs, "
        f"update {1e6 * floor['ukf_update_s']:.0f} µs"
    )
    print("runs")
    for r in runs:
        extra = (
            f", {r['frames_rendered']} frames rendered, {r['frames_culled']} culled"
            if r["camera"] == "render"
            else ""
        )
        print(
            f"  {r['camera']:>9} seed {r['seed']}: {r['outcome']:<8} {r['sim_s']:6.1f} s "
            f"simulated in {r['wall_s']:5.1f} s ({r['sim_s'] / r['wall_s']:4.1f}x real time, "
            f"{_ms_per_sim_s(r):6.1f} ms per sim s), setup {r['setup_s']:.1f} s, "
            f"peak RSS {r['rss_mb']:.0f} MB{extra}"
        )
    geo = [r for r in runs if r["camera"] == "geometric"]
    by_seed = {r["seed"]: r for r in geo}
    print("components, ms per simulated second (mean over seeds)")
    for camera in ("geometric", "render"):
        mine = [r for r in runs if r["camera"] == camera]
        if not mine:
            continue
        line = []
        for name in mine[0]["parts"]:
            ms = statistics.mean(1e3 * r["parts"][name] / r["sim_s"] for r in mine)
            line.append(f"{name} {ms:.1f}")
        print(f"  {camera:>9}: " + ", ".join(line))
    ratio_geo = statistics.mean(_ms_per_sim_s(r) for r in geo) / phys
    print("ratios (target)")
    print(f"  geometric / physics floor                {ratio_geo:6.1f}x (<= 25)")
    rendered = [r for r in runs if r["camera"] == "render"]
    if rendered:
        ratios = [
            r["wall_s"]
            / (
                r["frames_rendered"] * floor["render_s"]
                + _ms_per_sim_s(by_seed[r["seed"]]) * r["sim_s"] / 1e3
            )
            for r in rendered
        ]
        print(
            f"  rendered / (frames x render floor + geo) {statistics.mean(ratios):6.2f}x (<= 1.3)"
        )
    rss = max(r["rss_mb"] for r in runs)
    print(f"  peak RSS of a run                        {rss:6.0f} MB (<= 400)")
    if pair_wall is not None:
        one = statistics.mean(r["process_wall_s"] for r in geo[:2])
        print(f"  two runs in two workers / one run        {pair_wall / one:6.2f}x (<= 1.1)")


if __name__ == "__main__":
    main()
