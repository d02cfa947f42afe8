"""Per-frame cost of the simulated camera: render (scene update + readback) and tag detection.

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_camera.py [frames]

A ring tag and the centre tag on the camera rig's wall, viewed from 5 m while the camera
sweeps ±10° in yaw (so every frame differs), at 320×240 and 640×480, clear and turbid water.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import time

import mujoco
import numpy as np
from icedock.contracts import CameraModel
from icedock.sim import camera_rig as rig
from icedock.sim.camera import RenderedCamera
from icedock.sim.tags import CENTRE_TAG_SIZE, RING_TAG_SIZE


def bench(camera: CameraModel, visibility: float | None, frames: int) -> tuple[float, float, float]:
    """Mean render ms, mean detect ms and the fraction of frames with both tags found."""
    tags = [rig.wall_tag(0, CENTRE_TAG_SIZE), rig.wall_tag(11, RING_TAG_SIZE, east=1.0)]
    model = mujoco.MjModel.from_xml_string(rig.rig_mjcf(tags, camera))
    data = mujoco.MjData(model)
    cam = RenderedCamera(model, rig.CAMERA_NAME, camera, visibility=visibility)
    render_s = detect_s = 0.0
    found = 0
    for k in range(frames + 1):  # frame 0 warms up caches and is not timed
        yaw = np.deg2rad(10.0) * np.sin(2 * np.pi * k / 25)
        target = tags[0].position + [0.0, 0.5, 0.0]
        rig.place(
            model,
            data,
            *rig.look_at(
                target - 5.0 * np.array([np.cos(yaw), np.sin(yaw), 0.0]), target, camera=camera
            ),
        )
        t0 = time.perf_counter()
        image = cam.render(data)
        t1 = time.perf_counter()
        seen = cam.detect(image)
        t2 = time.perf_counter()
        if k:
            render_s, detect_s, found = (
                render_s + t1 - t0,
                detect_s + t2 - t1,
                found + (len(seen) == 2),
            )
    cam.close()
    return 1e3 * render_s / frames, 1e3 * detect_s / frames, found / frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("frames", type=int, nargs="?", default=100, help="frames per case (100)")
    frames = ap.parse_args().frames
    print(f"{'image':>9} {'water':>12} {'render ms':>10} {'detect ms':>10} {'both tags':>10}")
    for width, height in ((320, 240), (640, 480)):
        camera = CameraModel.from_fov(width, height, 60.0)
        for visibility in (None, 6.0):
            render_ms, detect_ms, found = bench(camera, visibility, frames)
            water = "clear" if visibility is None else f"V = {visibility:g} m"
            print(
                f"{width:>4}×{height:<4} {water:>12} "
                f"{render_ms:>10.1f} {detect_ms:>10.2f} {found:>10.0%}"
            )


if __name__ == "__main__":
    main()
