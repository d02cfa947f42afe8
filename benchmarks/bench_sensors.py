r"""Cost of the simulated sensors: per physics step inside the 500 Hz loop, and per camera frame,
rendered (the peer: MuJoCo render + OpenCV detection) against geometric.

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_sensors.py \
        [--seconds 20] [--frames 100] [--table] [--detector]

``--table`` also prints the rendered-vs-geometric comparison per tag and 1-m range bin (clear
water and V = 6 m) that docs/sensors.md quotes.  ``--detector`` prints the detector's corner
errors per tag size (inward pull, its spread, the scatter) on the rig's approaches and in front
of the basin's dock, against ``contracts.DetectorModel`` (docs/camera.md, "The inward pull").
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import time

import mujoco
import numpy as np
from icedock.contracts import CameraModel
from icedock.sim import camera_calibration as cc
from icedock.sim import camera_rig as rig
from icedock.sim.camera import RenderedCamera
from icedock.sim.frames import fmt_vec, ned_to_mj
from icedock.sim.geometric_camera import GeometricCamera
from icedock.sim.sensor_suite import SensorSuite
from icedock.sim.simulator import Simulator
from icedock.sim.usbl import UsblBase
from icedock.sim.world import open_water
from icedock.vehicle.params import load_params


def physics_loop(seconds: float) -> None:
    params = load_params()
    floor = (
        f'<geom name="floor" type="box" pos="{fmt_vec(ned_to_mj([0, 0, 8.5]))}" size="50 50 0.5"/>'
    )
    xml = open_water(params, (0.0, 0.0, 2.0)).replace("</worldbody>", floor + "</worldbody>")
    sim = Simulator(xml, params)
    sim.command(np.array([0.4, 0.3, 0.1, -0.1, 0.05, 0.05]))
    suite = SensorSuite(sim, camera_mode="off", usbl_base=UsblBase.at((10.0, 0.0, 2.0)), seed=0)
    n = round(seconds / sim.dt)
    step_s = poll_s = 0.0
    for _ in range(
        n
    ):  # step and poll timed separately, in the same loop, so machine load hits both alike
        t0 = time.perf_counter()
        sim.step()
        t1 = time.perf_counter()
        suite.poll(sim)
        step_s, poll_s = step_s + t1 - t0, poll_s + time.perf_counter() - t1
    print(
        f"500 Hz loop, {seconds:g} s simulated "
        "(IMU 100 Hz, pressure 50 Hz, DVL 5 Hz, USBL 1 Hz; camera off)"
    )
    print(f"  physics step (icedock hydrodynamics)  {step_s / n * 1e6:7.1f} µs/step")
    print(f"  SensorSuite.poll                      {poll_s / n * 1e6:7.1f} µs/step on average")


def camera_frames(frames: int) -> None:
    camera = CameraModel()
    model = mujoco.MjModel.from_xml_string(rig.rig_mjcf(list(cc.TAGS), camera))
    data = mujoco.MjData(model)
    rendered = RenderedCamera(model, rig.CAMERA_NAME, camera)
    geometric = GeometricCamera(
        model, camera, cc.TAGS, exclude_body=model.body("vehicle").id, rng=np.random.default_rng(0)
    )
    poses = cc.approach_poses(runs=1, start=10.0, end=1.0, step=9.0 / frames)

    def per_frame(frame) -> float:
        t0 = time.perf_counter()
        for p_b, c_b_n in poses:
            rig.place(model, data, p_b, c_b_n)
            frame(p_b, c_b_n)
        return (time.perf_counter() - t0) / len(poses)

    per_frame(lambda p, c: rendered.detect(rendered.render(data)))  # warm-up
    t_r = per_frame(lambda p, c: rendered.detect(rendered.render(data)))
    t_g = per_frame(lambda p, c: geometric.detect(data, p, c))
    t_place = per_frame(lambda p, c: None)
    rendered.close()
    print(
        f"camera frame, 640×480, two tags in view, {len(poses)} frames "
        f"(incl. {t_place * 1e3:.2f} ms of mj_forward)"
    )
    print(f"  rendered + ArucoDetector  {t_r * 1e3:8.2f} ms/frame")
    print(f"  geometric                 {t_g * 1e3:8.3f} ms/frame   ({t_r / t_g:.0f}× faster)")


def detector_statistics() -> None:
    rig_pairs = cc.rig_detections(cc.approach_poses(runs=12, start=14.0, end=0.8, step=0.1))
    basin_pairs = [
        (r.true_pixels, r.true_pixels + r.corner_error_px)
        for r in cc.compare_basin(cc.basin_approach_poses(1500, seed=11))
        if r.corner_error_px is not None and r.occlusion == "clear"
    ]
    for title, pairs in (
        ("rig, 12 approaches 14 → 0.8 m", rig_pairs),
        ("basin, 1500 views of the dock, tags in clear view", basin_pairs),
        ("both", rig_pairs + basin_pairs),
    ):
        print(f"\n{title} ({len(pairs)} detections); measured (model):")
        print(cc.detector_table(cc.detector_statistics(pairs)))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--table", action="store_true")
    ap.add_argument("--detector", action="store_true")
    args = ap.parse_args()
    if args.detector:
        detector_statistics()
        return
    physics_loop(args.seconds)
    camera_frames(args.frames)
    if args.table:
        print("\nclear water, 6 approaches 12.5 → 0.4 m:")
        print(cc.table(cc.compare(cc.approach_poses(runs=6, start=12.5, end=0.4, step=0.1))))
        print("\nV = 6 m, 5 approaches 7.8 → 0.5 m:")
        print(
            cc.table(
                cc.compare(
                    cc.approach_poses(runs=5, start=7.8, end=0.5, step=0.1, seed=1), visibility=6.0
                )
            )
        )


if __name__ == "__main__":
    main()
