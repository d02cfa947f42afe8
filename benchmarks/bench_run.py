"""Speed of a docking run against its floors, measured in the same benchmark run (issue 14).

    python benchmarks/bench_run.py [--mission missions/basin_docking.yaml] [--seeds 1 2 3]
                                   [--seconds S] [--no-render] [--no-pair]

Machines here differ 3-4x in speed from day to day, so every figure is a ratio to a floor
measured by the same invocation, on the same model:

* **physics floor**: 500 bare ``mj_step`` of the run's own MuJoCo model (one simulated second
  of physics with no hydrodynamics, sensors or software);
* **render floor**: one bare ``mujoco.Renderer`` frame of the vehicle's camera, 640x480, in the
  basin, plus OpenCV's AprilTag detection on it (shadows and reflections off, as the runs).
  A frame's cost depends on what is in view (11 ms at the start, facing away from the dock;
  18-29 ms with the dock in view, here), and culling renders only frames with tags in view,
  so each rendered run's floor is the bare render + detect of its own rendered frames (60 of
  them, replayed from the recorded states); the fixed frames on the cone axis are printed
  for reference;
* **UKF floor**: filterpy's ``UnscentedKalmanFilter`` predict and update at the INS dimension
  (``NAV_DIM``, 29) with linear models, the cost of the unscented algebra alone; the estimator
  is set against it making the run's own number of predicts (IMU steps) and updates.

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
import math
import multiprocessing
import statistics
import time
from pathlib import Path

import numpy as np
from icedock.estimation.ins import NAV_DIM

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


def render_floor(model, states: list[np.ndarray], repeats: int = 2) -> float:
    """Mean seconds for one bare 640x480 render of the front camera plus tag detection, over
    the vehicle states ``states`` (qpos; each the best of ``repeats``)."""
    import cv2
    import mujoco
    from icedock.sim.camera import detector_parameters
    from icedock.sim.tags import DICTIONARY

    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height=480, width=640)
    for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
        renderer.scene.flags[flag] = False
    detector = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(DICTIONARY), detector_parameters()
    )

    def frame() -> None:
        renderer.update_scene(data, camera="front")
        detector.detectMarkers(cv2.cvtColor(renderer.render(), cv2.COLOR_RGB2GRAY))

    total = 0.0
    for qpos in states:
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        total += _best_of(frame, repeats)
    renderer.close()
    return total / len(states)


def approach_states(model, qpos: np.ndarray, adr: int, dock) -> list[np.ndarray]:
    """The vehicle on the dock's cone axis 1 to 8 m out, facing it: frames with the dock's
    tags in view, the kind a culling camera renders (``adr``: the vehicle's qpos address)."""
    import mujoco
    from icedock.contracts import CameraModel, euler_to_matrix
    from icedock.sim import frames

    c_b_n = euler_to_matrix(0.0, 0.0, dock.docked_heading)
    data = mujoco.MjData(model)
    states = []
    for distance in (1.0, 2.0, 3.0, 5.0, 8.0):
        p_b = dock.to_nav([distance, 0.0, 0.0]) - c_b_n @ np.asarray(CameraModel().position_b)
        data.qpos[:] = qpos
        data.qpos[adr : adr + 3] = frames.ned_to_mj(p_b)
        data.qpos[adr + 3 : adr + 7] = frames.quat_mj_from_c_b_n(c_b_n)
        states.append(data.qpos.copy())
    return states


def ukf_floor(dim: int = NAV_DIM, repeats: int = 2000) -> tuple[float, float]:
    """filterpy's UKF predict and update (3-D measurement) at ``dim`` states, s each: the
    unscented algebra alone (identity dynamics, a linear measurement; P reset before each
    predict-only step, so it stays as conditioned as a filter's)."""
    from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

    ukf = UnscentedKalmanFilter(
        dim, 3, 0.01, lambda x: x[:3], lambda x, dt: x, MerweScaledSigmaPoints(dim, 1e-3, 2, 0)
    )
    p0 = np.eye(dim)
    ukf.Q, ukf.R = np.eye(dim) * 1e-6, np.eye(3) * 1e-4
    z = np.zeros(3)

    def predict_only() -> None:
        for _ in range(repeats):
            ukf.P = p0
            ukf.predict()

    def predict_update() -> None:
        for _ in range(repeats):
            ukf.P = p0
            ukf.predict()
            ukf.update(z)

    predict = _best_of(predict_only, 3) / repeats
    return predict, _best_of(predict_update, 3) / repeats - predict


def peak_rss_mb() -> float:
    """This process's peak resident memory, MB: VmHWM, which starts afresh at exec (getrusage's
    ru_maxrss does not: a spawned worker would report the parent's size at fork)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmHWM in /proc/self/status (Linux only)")


def one_run(mission: str, camera: str, seed: int, seconds: float | None) -> dict:
    """A run in this (spawned) process: its summary's figures and the process's peak RSS."""
    from icedock.app.runtime import Run, RunOptions

    opts = RunOptions(mission=Path(mission), seed=seed, camera=camera)
    if seconds is not None:
        opts = RunOptions(mission=Path(mission), seed=seed, camera=camera, max_sim_time=seconds)
    t0 = time.perf_counter()
    run = Run(opts)
    setup = time.perf_counter() - t0
    rendered: list[np.ndarray] = []  # the vehicle's state at each frame the run rendered
    camera_sensor = run.world.sensors.get("camera")
    if camera == "render":
        data = run.world.sim.data
        run.world.sensors.listeners.append(
            lambda name, _: (
                name == "camera"
                and camera_sensor.last_image is not None
                and rendered.append(data.qpos.copy())
            )
        )
    s = run.execute()
    rss_mb = peak_rss_mb()  # before the render floor's replay
    counters = s["sensors"].get("camera", {})
    # the render floor of this run's own frames: a bare render + detect of ≤ 60 of them
    picked = rendered[:: max(1, len(rendered) // 60)]
    floor = render_floor(run.world.sim.model, picked) if picked else None
    return {
        "camera": camera,
        "seed": seed,
        "outcome": s["outcome"],
        "sim_s": s["sim_time_s"],
        "wall_s": s["wall_time_s"],
        "setup_s": setup,
        "parts": s["wall_time_breakdown_s"],
        # what the estimator did: an IMU step a predict, every other sample fused an update
        "predicts": s["sensors"]["imu"]["fused_by_estimator"],
        "updates": sum(c["fused_by_estimator"] for n, c in s["sensors"].items() if n != "imu"),
        "frames_rendered": counters.get("samples", 0) - counters.get("culled", 0)
        if camera == "render"
        else 0,
        "frames_culled": counters.get("culled", 0),
        "render_floor_s": floor,
        "rss_mb": rss_mb,
    }


def floors(mission: str, seed: int) -> dict:
    """The floors, measured here and now, on the run's own model."""
    from icedock.app.runtime import Run, RunOptions

    world = Run(RunOptions(mission=Path(mission), seed=seed, camera="geometric")).world
    model, qpos = world.sim.model, world.sim.data.qpos.copy()
    predict, update = ukf_floor()
    return {
        "physics_s": physics_floor(model, qpos),
        "render_s": render_floor(
            model, approach_states(model, qpos, world.sim.hydro.qpos, world.scenario.dock)
        ),
        "ukf_predict_s": predict,
        "ukf_update_s": update,
    }


def _seed(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: a seed is a whole number ≥ 0")
    return value


def _seconds(text: str) -> float:
    """A run's cap: a finite number of seconds, at least 1 (a shorter run times nothing)."""
    value = float(text)
    if not (math.isfinite(value) and value >= 1.0):
        raise argparse.ArgumentTypeError(f"{text!r}: a finite number of seconds, at least 1")
    return value


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default=str(REPO / "missions" / "basin_docking.yaml"))
    ap.add_argument("--seeds", type=_seed, nargs="+", default=[1, 2, 3])
    ap.add_argument("--seconds", type=_seconds, default=None, help="cap each run (default: whole)")
    ap.add_argument("--no-render", action="store_true", help="skip the rendered runs")
    ap.add_argument("--no-pair", action="store_true", help="skip the two-worker scaling")
    args = ap.parse_args()
    from icedock.app.runtime import RunOptions, check

    problems = check(RunOptions(mission=Path(args.mission)))  # before any timing starts
    if problems:
        ap.exit(2, "".join(f"error: {d}\n" for d in problems))
    ctx = multiprocessing.get_context("spawn")  # GL is not fork-safe; as campaign workers

    before = floors(args.mission, args.seeds[0])
    runs: list[dict] = []
    with ctx.Pool(1, maxtasksperchild=1) as pool:  # a fresh process per run: its own RSS
        for camera in ("geometric",) + (() if args.no_render else ("render",)):
            for seed in args.seeds:
                t0 = time.perf_counter()
                runs.append(pool.apply(one_run, (args.mission, camera, seed, args.seconds)))
                runs[-1]["process_wall_s"] = time.perf_counter() - t0
    pair_wall = None
    if not args.no_pair:
        with ctx.Pool(2, maxtasksperchild=1) as pool:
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
        f"{1e3 * after['render_s']:6.2f} ms a frame on the cone axis 1-8 m out "
        "(each rendered run's own frames below)"
    )
    print(
        f"  filterpy UKF, {NAV_DIM} states     predict {1e6 * floor['ukf_predict_s']:.0f} µs, "
        f"update {1e6 * floor['ukf_update_s']:.0f} µs"
    )
    print("runs")
    for r in runs:
        extra = (
            f", {r['frames_rendered']} frames rendered ({1e3 * r['render_floor_s']:.1f} ms "
            f"bare each), {r['frames_culled']} culled"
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
        # the floor of each run's frames is their own bare render + detect
        ratios = [
            r["wall_s"]
            / (
                r["frames_rendered"] * r["render_floor_s"]
                + _ms_per_sim_s(by_seed[r["seed"]]) * r["sim_s"] / 1e3
            )
            for r in rendered
        ]
        print(
            f"  rendered / (frames x render floor + geo) {statistics.mean(ratios):6.2f}x (<= 1.3)"
        )
    rss = max(r["rss_mb"] for r in runs)
    print(f"  peak RSS of a run                        {rss:6.0f} MB (<= 400)")
    # the estimator against filterpy's UKF making the same predicts and updates (no target:
    # below 1, cheaper than the unscented algebra alone would be)
    ukf = statistics.mean(
        (r["predicts"] * floor["ukf_predict_s"] + r["updates"] * floor["ukf_update_s"]) / r["sim_s"]
        for r in geo
    )
    est = statistics.mean(r["parts"]["estimator"] / r["sim_s"] for r in geo)
    print(f"  estimator / filterpy UKF, same steps     {est / ukf:6.2f}x (no target)")
    if pair_wall is not None:
        one = statistics.mean(r["process_wall_s"] for r in geo[:2])
        print(f"  two runs in two workers / one run        {pair_wall / one:6.2f}x (<= 1.1)")


if __name__ == "__main__":
    main()
