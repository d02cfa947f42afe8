"""The simulated front camera: a MuJoCo camera on the vehicle body, rendered and run through
OpenCV's AprilTag 36h11 detector, giving the contracts' :class:`CameraSample`.

Intrinsics ↔ MuJoCo.  A MuJoCo camera with ``fovy`` has square pixels and a symmetric frustum:
the optical axis hits the *centre* of the viewport, W/2 in OpenGL window coordinates where
pixel i spans [i, i+1].  OpenCV puts pixel centres on integers (pixel i spans [i−½, i+½]),
so that centre is ``(W−1)/2`` — exactly :meth:`CameraModel.from_fov`'s ``cx``.  With
``fovy = CameraModel.vfov`` MuJoCo's projection *is* the pinhole model; intrinsics MuJoCo
cannot render that way (fx ≠ fy, an offset principal point, distortion) are refused rather
than silently rendered differently.  The renderer returns an undistorted image, so detected
corners are already undistorted pixels.
"""

from __future__ import annotations

import os
import time

import cv2
import mujoco
import numpy as np
from icedock.contracts import CameraModel, CameraSample, DetectorModel, TagObservation, quad_size
from icedock.sim.frames import fmt_vec, frd_to_flu, matrix_to_quat_mj, mj_camera_from_opencv
from icedock.sim.tags import DICTIONARY
from icedock.sim.turbidity import WATER_RGB, apply_visibility

# this detector's errors as calibrated on rendered frames (docs/camera.md): what it reports
DETECTOR = DetectorModel()


class RendererUnavailable(RuntimeError):
    """MuJoCo could not make an OpenGL context here (MUJOCO_GL names a backend this machine
    lacks, glx without a display): the machine's setup, not the run's."""


def check_renderable(camera: CameraModel) -> None:
    """Raise if MuJoCo's ``fovy`` camera cannot reproduce ``camera``'s pinhole model."""
    problems = []
    if not np.isclose(camera.fx, camera.fy, rtol=1e-9):
        problems.append(f"fx={camera.fx} ≠ fy={camera.fy} (MuJoCo's pixels are square)")
    if not (
        np.isclose(camera.cx, (camera.width - 1) / 2.0)
        and np.isclose(camera.cy, (camera.height - 1) / 2.0)
    ):
        problems.append(
            f"principal point ({camera.cx}, {camera.cy}) is not the image centre ((W−1)/2, (H−1)/2)"
        )
    if any(camera.dist):
        problems.append("lens distortion is not rendered")
    if problems:
        raise ValueError("camera model cannot be rendered by MuJoCo: " + "; ".join(problems))


def camera_mjcf(name: str, camera: CameraModel = CameraModel()) -> str:
    """``<camera>`` element to put inside the vehicle's (FLU) body.

    Placed at ``camera.position_b`` (FRD), looking along body x as :data:`C_B_C` says, turned by
    its mounting (``c_b_c``), with ``fovy`` from the intrinsics so the rendered image follows
    ``camera.project``.
    """
    check_renderable(camera)
    r_mj = mj_camera_from_opencv(camera.c_b_c.T)  # C_c^b: camera (OpenCV) → body (FRD)
    return (
        f'<camera name="{name}" mode="fixed" pos="{fmt_vec(frd_to_flu(camera.position_b))}" '
        f'quat="{fmt_vec(matrix_to_quat_mj(r_mj))}" fovy="{np.rad2deg(camera.vfov):.9g}"/>'
    )


def detector_parameters() -> cv2.aruco.DetectorParameters:
    """Detector settings for clean rendered images.

    Sub-pixel (cornerSubPix) refinement: against the true projected corners of a 0.30 m tag
    it is unbiased (|mean| ≤ 0.03 px) with 0.13–0.15 px RMS out to 5 m (0.33 px at 7 m).
    APRILTAG refinement reports corners in AprilTag's pixel convention (+0.45 px in x and y
    here) and keeps a ~0.06 px bias after a ½-px correction; NONE and CONTOUR are ~0.5 px RMS
    (docs/camera.md has the table).
    The refinement half-window is half a module (``relativeCornerRefinmentWinSize`` 0.5,
    at most ``cornerRefinementWinSize`` 5 px): the default 0.3 leaves a far tag a 1-px
    half-window, too small to fit an edge (0.40 px RMS at 33 px, against 0.18 px).
    """
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.relativeCornerRefinmentWinSize = 0.5
    return params


class RenderedCamera:
    """Renders a MuJoCo camera and detects AprilTags in it, reusing renderer and detector.

    Shadows, reflections and the skybox are off by default (shadows and reflections cost
    several times a plain frame in software rendering); fog is on only while a visibility is
    set, and then the skybox too: fog colours geometry only, and without a skybox texture in
    the model (:func:`icedock.sim.turbidity.background_asset`) open water stays black.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        camera_name: str,
        camera: CameraModel = CameraModel(),
        *,
        visibility: float | None = None,
        water_rgb: tuple[float, float, float] = WATER_RGB,
        shadows: bool = False,
        reflections: bool = False,
        skybox: bool = False,
        cull_corners: np.ndarray | None = None,
    ):
        """``cull_corners``: every tag's black-square corners in MuJoCo's world (N, 3); a frame
        in which none of them falls inside the view is not rendered (see :meth:`sample`)."""
        check_renderable(camera)
        self._model = model
        self._camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera_name)
        if self._camera_id < 0:
            raise ValueError(f"no camera named {camera_name!r} in the model")
        self._check_fovy(camera)
        self.camera = camera
        self._effects = {
            mujoco.mjtRndFlag.mjRND_SHADOW: shadows,
            mujoco.mjtRndFlag.mjRND_REFLECTION: reflections,
        }
        self._skybox = skybox
        self._water_rgb = water_rgb
        self._renderer: mujoco.Renderer | None = None
        self.last_image: np.ndarray | None = None  # the newest frame, for the recording
        self._cull = None if cull_corners is None else np.asarray(cull_corners, float)
        # the view's half-width and half-height over depth, 2 % wider than the image: culling
        # must never drop a frame a tag could be detected in
        self._half_view = 1.02 * np.array(
            [(camera.width / 2.0) / camera.fx, (camera.height / 2.0) / camera.fy]
        )
        self.culled = 0  # frames not rendered because no tag corner was in view
        self.wall_s = {"rendering": 0.0, "detection": 0.0}  # where the frames' time went
        self._detector = cv2.aruco.ArucoDetector(
            cv2.aruco.getPredefinedDictionary(DICTIONARY), detector_parameters()
        )
        self.set_visibility(visibility)

    def _check_fovy(self, camera: CameraModel) -> None:
        fovy = np.deg2rad(self._model.cam_fovy[self._camera_id])
        if not np.isclose(fovy, camera.vfov, rtol=1e-6):
            raise ValueError(
                f"MuJoCo camera fovy {np.rad2deg(fovy)}° ≠ the model's {np.rad2deg(camera.vfov)}°"
            )

    def set_visibility(self, visibility: float | None) -> None:
        """Set the turbidity: visibility distance in m, or None for clear water (no fog).

        The classic renderer copies fog start, end and colour into the OpenGL context only
        when the context is made, so this rebuilds the renderer (~0.2 s here; not per frame).
        """
        fog = visibility is not None
        if visibility is not None:
            apply_visibility(self._model, visibility, self._water_rgb)
        if self._renderer is not None:
            self._renderer.close()
        try:
            self._renderer = mujoco.Renderer(
                self._model, height=self.camera.height, width=self.camera.width
            )
        except (mujoco.FatalError, RuntimeError, ImportError) as exc:
            backend = os.environ.get("MUJOCO_GL")
            raise RendererUnavailable(
                f"MUJOCO_GL={backend}: the rendered camera cannot make an OpenGL context ({exc});"
                " on a machine without a display MUJOCO_GL=egl renders on the CPU"
            ) from None
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_FOG] = fog
        # the skybox: the background fog blends into
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = fog or self._skybox
        for flag, on in self._effects.items():
            flags[flag] = on

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """RGB image (H, W, 3) uint8, top row first, at ``data``'s (forwarded) state."""
        renderer = self._renderer
        if renderer is None:
            raise RuntimeError("the camera is closed")
        renderer.update_scene(data, camera=self._camera_id)
        return renderer.render()

    def detect(self, image: np.ndarray) -> tuple[TagObservation, ...]:
        """Tags in an RGB or gray image: corner pixels in tag_corners() order and bearings."""
        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
        corners, ids, _ = self._detector.detectMarkers(gray)
        if ids is None:
            return ()
        return tuple(
            self._observation(int(i), c.reshape(4, 2).astype(float))
            for c, i in zip(corners, ids.ravel())
        )

    def _observation(self, tag_id: int, pixels: np.ndarray) -> TagObservation:
        # the pixel noise the calibration of this detector measured, at the tag's size
        sigma = float(DETECTOR.corner_sigma(quad_size(pixels)))
        return TagObservation(tag_id, pixels, self.camera.bearings(pixels), sigma)

    def corner_in_view(self, data: mujoco.MjData) -> bool:
        """Whether any culling corner lies in front of the camera and inside its view, at the
        pose the renderer would draw (MuJoCo's camera frame: x right, y up, looking along −z).

        A tag is detected only with its whole square in the image, so a frame with no corner
        in view holds no detection, whatever the water and the occlusions: culling it gives
        exactly the empty result rendering would (tests/test_sim_sensors_camera.py).
        """
        if self._cull is None or not len(self._cull):
            return self._cull is None
        rel = (self._cull - data.cam_xpos[self._camera_id]) @ data.cam_xmat[
            self._camera_id
        ].reshape(3, 3)
        depth = -rel[:, 2]
        ahead = depth > 1e-6
        ratio = np.abs(rel[ahead, :2]) / depth[ahead, None]
        return bool(np.any(np.all(ratio <= self._half_view, axis=1)))

    def sample(
        self, data: mujoco.MjData, latency: float = 0.0, *, image_wanted: bool = False
    ) -> CameraSample:
        """Render and detect at ``data.time``; the sample arrives ``latency`` s later.  A frame
        with no tag corner in view is culled: no detection, and no image unless
        ``image_wanted`` (a recording that shows it; the run is the same without it)."""
        in_view = self.corner_in_view(data)
        image: np.ndarray | None = None
        tags: tuple[TagObservation, ...] = ()
        if in_view or image_wanted:
            t0 = time.perf_counter()
            image = self.render(data)
            self.wall_s["rendering"] += time.perf_counter() - t0
        if in_view and image is not None:
            t1 = time.perf_counter()
            tags = self.detect(image)
            self.wall_s["detection"] += time.perf_counter() - t1
        else:
            self.culled += 1
        self.last_image = image
        return CameraSample(t_valid=data.time, t_arrival=data.time + latency, tags=tags)

    def close(self) -> None:
        """Free the renderer and its GL context; the camera cannot render afterwards."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
