"""The fast "geometric" camera for campaigns: tag corners projected with the camera's intrinsics,
visibility decided from geometry, a detection model and corner noise calibrated against the
rendered camera (:mod:`icedock.sim.camera`), the same :class:`CameraSample` out.

A tag is seen in a frame when

* it faces the camera (incidence below ``max_incidence_deg``) and all four corners project in
  front of the camera and inside the image (``edge_margin_px`` from the border);
* no geom lies between the camera and an n × n grid of points over the black square, corners
  included (``mujoco.mj_multiRay``, the vehicle's own body excluded) — the detector needs the
  border and the bits; a dock's rod across the tag's middle hides it.  Measured in the basin
  (``camera_calibration.compare_basin``), a rod or arm over a *corner* does not always: the quad
  is still found and the bits decode in 65 % of frames, with that corner pulled onto the
  occluder; these partial decodes are modelled (a factor on P, a larger σ for the clipped
  corner), because they are what the estimator's χ² gate must catch;
* a draw succeeds with probability P = L((s − s50)/w_s) · L((C − C50)/w_c), L the logistic
  function: s = √(area of the projected black square) in px — the rendered detector's first
  detections fall off around the same s ≈ 11 px for both tag sizes and at any obliquity up
  to 60° (measured: 50 % at 10.8 px, 90 % at 13 px) — and C the fog contrast at the tag's
  eye-space depth (the quantity MuJoCo's fog uses, :mod:`icedock.sim.turbidity`).

Detected corners follow the detector model (:class:`icedock.contracts.DetectorModel`): pulled
towards the tag's centre by b(s) along their diagonals (0.33 px at the detection limit, 0.12 px
on large tags) and scattered by σ(s) per axis (0.28 px → 0.055 px).  The constants are fitted
to rendered frames on the same trajectories (``sim/camera_calibration.py``,
``tests/test_sim_sensors_camera.py``; docs/sensors.md has the table).  Detections are listed
in a random order per frame, as OpenCV lists them in contour order: consumers must not depend
on it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Sequence

import mujoco
import numpy as np
from icedock.config import Ranged
from icedock.contracts import (
    CameraModel,
    CameraSample,
    DetectorModel,
    TagObservation,
    TagPrior,
    outward,
    quad_size,
    tag_corners,
)
from icedock.sim import frames
from icedock.sim.turbidity import contrast, fog_for_visibility


@dataclass(frozen=True)
class GeometricCameraParams(Ranged):
    """Detection and corner-noise model (calibrated against the rendered camera)."""

    size50_px: float = field(default=10.8, metadata={"min": 0.0, "unit": "px"})
    size_width_px: float = field(default=0.9, metadata={"min": 0.01, "unit": "px"})
    # Edges aligned with the pixel grid alias (module boundaries fall mid-pixel): such tags need
    # more pixels.  Added to size50 and size_width; aligned_angle_deg is the decay of both.
    aligned_size50_px: float = field(default=2.5, metadata={"min": 0.0, "unit": "px"})
    aligned_width_px: float = field(default=1.5, metadata={"min": 0.0, "unit": "px"})
    aligned_angle_deg: float = field(default=2.5, metadata={"min": 0.01, "unit": "deg"})
    contrast50: float = field(default=0.065, metadata={"min": 0.0, "max": 1.0})
    contrast_width: float = field(default=0.005, metadata={"min": 1e-4})
    max_incidence_deg: float = field(
        default=75.0, metadata={"min": 0.0, "max": 90.0, "unit": "deg"}
    )
    edge_margin_px: float = field(default=2.0, metadata={"min": 0.0, "unit": "px"})
    # n × n rays over the black square
    occlusion_grid: int = field(default=5, metadata={"min": 2, "max": 20})
    # corner bias and scatter by size
    detector: DetectorModel = field(default_factory=DetectorModel)
    # Partial decodes through the dock's rods and arms (measured in the basin over 5000 frames,
    # docs/sensors.md): a geom over a corner only still decodes in ~65 % of frames, with that
    # corner pulled onto the occluder (2.5 px RMS); over a corner and one or two interior points
    # in 15-40 %, 6 px RMS; any other blockage hides the tag.  The factors multiply the clear
    # tag's probability, which is below 1 for the small centre tag.
    corner_clip_probability: float = field(default=0.75, metadata={"min": 0.0, "max": 1.0})
    corner_clip_sigma_px: float = field(default=2.5, metadata={"min": 0.0, "unit": "px"})
    edge_clip_probability: float = field(default=0.3, metadata={"min": 0.0, "max": 1.0})
    edge_clip_sigma_px: float = field(default=6.0, metadata={"min": 0.0, "unit": "px"})


def _logistic(x):
    return 1.0 / (1.0 + np.exp(-x))


def occlusion_class(corners: int, interior: int) -> str:
    """How geoms hide a tag, from the blocked rays of its grid: to corners, and to interior
    points."""
    if corners == 0:
        return "clear" if interior == 0 else "hidden"
    if interior == 0:
        return "corner clipped"
    return "corner and edge" if interior <= 2 else "hidden"


@dataclass(frozen=True)
class TagView:
    """What the geometry says about one tag in one frame, before the detection draw."""

    tag_id: int
    pixels: np.ndarray  # (4, 2) true corner pixels
    bias_px: float  # how far the detector pulls each corner towards the centre
    pull_sigma_px: float  # 1σ of that pull's variation by view (all four corners together)
    probability: float  # of detection, partial decodes included
    occlusion: str  # occlusion_class(): clear, corner clipped, corner and edge, hidden
    # (4,) bool, in tag_corners() order: a geom cuts the ray to that corner
    corner_blocked: np.ndarray
    # (4,) noise of each corner, px per axis (a clipped corner's is larger)
    corner_sigma_px: np.ndarray

    @property
    def corner_rms_px(self) -> np.ndarray:
        """(4,) each corner's RMS error per axis: its scatter, and the pull along its diagonal
        with its variation (½ per axis)."""
        return np.sqrt(self.corner_sigma_px**2 + (self.bias_px**2 + self.pull_sigma_px**2) / 2.0)


class GeometricCamera:
    """Tags seen by geometry plus a calibrated detection model; no rendering."""

    def __init__(
        self,
        model: mujoco.MjModel,
        camera: CameraModel,
        tags: Sequence[TagPrior],
        *,
        exclude_body: int,
        rng: np.random.Generator,
        visibility: float | None = None,
        params: GeometricCameraParams = GeometricCameraParams(),
    ):
        self.camera = camera
        self.params = params
        self.rng = rng
        self.wall_s = {"detection": 0.0}  # the geometry's time: there is no rendering
        self._model = model
        self._body = exclude_body
        self._tags = tuple(tags)
        self._corners = np.array(
            [t.position + tag_corners(t.size) @ t.c_m_n.T for t in self._tags]
        ).reshape(-1, 4, 3)
        n = params.occlusion_grid
        u = np.linspace(-0.5, 0.5, n)
        # corners included, in units of the size
        grid_m = np.array([[x, y, 0.0] for x in u for y in u])
        # TL, TR, BR, BL (tag_corners order)
        self._corner_rays = np.array([n - 1, n * n - 1, n * (n - 1), 0])
        self._grid = np.array(
            [t.position + (t.size * grid_m) @ t.c_m_n.T for t in self._tags]
        ).reshape(len(self._tags), n * n, 3)
        self._centres = np.array([t.position for t in self._tags]).reshape(-1, 3)
        # tag z: out towards a viewer
        self._normals = np.array([t.c_m_n[:, 2] for t in self._tags]).reshape(-1, 3)
        self._cos_max = np.cos(np.deg2rad(params.max_incidence_deg))
        self._dist, self._geom = np.zeros(0), np.zeros(0, np.int32)
        # the newest frame's tags as geometry projects them (recording)
        self.last_views: list[TagView] = []
        self.set_visibility(visibility)

    def set_visibility(self, visibility: float | None) -> None:
        """Turbidity from now on: visibility in m, or None for clear water; the fog's contrast at
        each tag then scales its detection probability."""
        self._fog = None if visibility is None else fog_for_visibility(visibility)

    def views(self, data: mujoco.MjData, p_b_n: np.ndarray, c_b_n: np.ndarray) -> list[TagView]:
        """Every tag that geometry lets through, with its detection probability and noise."""
        return [v for v in self.candidates(data, p_b_n, c_b_n) if v.probability > 0.0]

    def candidates(
        self, data: mujoco.MjData, p_b_n: np.ndarray, c_b_n: np.ndarray
    ) -> list[TagView]:
        """Every tag facing the camera with its corners in the image, occluded or not
        (statistics)."""
        cam, prm = self.camera, self.params
        camera_n = p_b_n + c_b_n @ np.asarray(cam.position_b)
        c_n_c = cam.c_b_c @ c_b_n.T
        # facing the camera within the incidence limit
        to_camera = camera_n - self._centres
        facing = np.einsum("ij,ij->i", self._normals, to_camera) >= self._cos_max * np.linalg.norm(
            to_camera, axis=1
        )
        pc = (self._corners[facing] - camera_n) @ c_n_c.T  # (k, 4, 3) in the camera frame
        ahead = np.all(pc[:, :, 2] > 0.0, axis=1)
        idx = np.flatnonzero(facing)[ahead]
        pc = pc[ahead]
        if not len(idx):
            return []
        px = np.stack(
            [cam.fx * pc[..., 0] / pc[..., 2] + cam.cx, cam.fy * pc[..., 1] / pc[..., 2] + cam.cy],
            axis=-1,
        )
        m = prm.edge_margin_px
        inside = np.all(
            (px[..., 0] >= m)
            & (px[..., 1] >= m)
            & (px[..., 0] <= cam.width - 1 - m)
            & (px[..., 1] <= cam.height - 1 - m),
            axis=1,
        )
        idx, px = idx[inside], px[inside]
        if not len(idx):
            return []
        rays = self._grid[idx].reshape(-1, 3) - camera_n
        hits = self._occluded(data, camera_n, rays).reshape(len(idx), -1)
        out = []
        for i, q, hit in zip(idx, px, hits):
            prob, sigma = self._probability_and_sigma(q, self._centres[i] - camera_n, c_n_c)
            corners = hit[self._corner_rays]
            occlusion = occlusion_class(int(corners.sum()), int(hit.sum() - corners.sum()))
            clip, clip_sigma = self._clipping(occlusion)
            detector, size = self.params.detector, quad_size(q)
            out.append(
                TagView(
                    self._tags[i].tag_id,
                    q,
                    float(detector.corner_bias(size)),
                    float(detector.pull_sigma(size)),
                    prob * clip,
                    occlusion,
                    corners,
                    np.where(corners, clip_sigma, sigma),
                )
            )
        return out

    def _clipping(self, occlusion: str) -> tuple[float, float]:
        """(decode probability factor, σ of a clipped corner) for an occlusion class."""
        prm = self.params
        return {
            "clear": (1.0, 0.0),
            "corner clipped": (prm.corner_clip_probability, prm.corner_clip_sigma_px),
            "corner and edge": (prm.edge_clip_probability, prm.edge_clip_sigma_px),
        }.get(occlusion, (0.0, 0.0))

    def _probability_and_sigma(
        self, px: np.ndarray, centre_c_n: np.ndarray, c_n_c: np.ndarray
    ) -> tuple[float, float]:
        prm = self.params
        size = quad_size(px)
        edges = np.diff(px[[0, 1, 2, 3, 0]], axis=0)
        tilt = np.rad2deg(np.arctan2(edges[:, 1], edges[:, 0])) % 90.0
        aligned = np.min(
            np.minimum(tilt, 90.0 - tilt)
        )  # deg, the edge closest to a pixel row or column
        k = np.exp(-aligned / prm.aligned_angle_deg)
        p = _logistic(
            (size - prm.size50_px - k * prm.aligned_size50_px)
            / (prm.size_width_px + k * prm.aligned_width_px)
        )
        if self._fog is not None:
            depth = centre_c_n @ c_n_c[2]  # eye-space depth, what OpenGL fog uses
            p *= _logistic((contrast(self._fog, depth) - prm.contrast50) / prm.contrast_width)
        return float(p), float(prm.detector.corner_sigma(size))

    def _occluded(
        self, data: mujoco.MjData, camera_n: np.ndarray, rays_n: np.ndarray
    ) -> np.ndarray:
        """Does a geom cut each segment camera → point on a tag?  (the tag's own plate lies at
        its end)"""
        n = len(rays_n)
        if len(self._dist) < n:
            self._dist, self._geom = np.zeros(n), np.zeros(n, np.int32)
        dist, geom = self._dist[:n], self._geom[:n]
        lengths = np.linalg.norm(rays_n, axis=1)
        rays_mj = np.ascontiguousarray(frames.ned_to_mj(rays_n)).ravel()
        mujoco.mj_multiRay(
            self._model,
            data,
            frames.ned_to_mj(camera_n),
            rays_mj,
            None,
            1,
            self._body,
            geom,
            dist,
            None,
            n,
            1e10,
        )
        return (dist >= 0.0) & (dist < 1.0 - 0.01 / lengths)

    def detect(
        self, data: mujoco.MjData, p_b_n: np.ndarray, c_b_n: np.ndarray
    ) -> tuple[TagObservation, ...]:
        """This frame's detections, listed in a random order as OpenCV lists them (by contour)."""
        obs = []
        self.last_views = self.views(data, p_b_n, c_b_n)
        for v in self.last_views:
            # draw every candidate's detection, pull and corner noise, seen or not, so that the
            # noise of one tag does not depend on another's luck
            hit = self.rng.random() < v.probability
            pull = v.bias_px + v.pull_sigma_px * self.rng.standard_normal()
            noisy = (
                v.pixels
                - pull * outward(v.pixels)
                + v.corner_sigma_px[:, None] * self.rng.standard_normal((4, 2))
            )
            if hit:  # reporting its calibration's noise: the detector cannot tell a clipped corner
                sigma = float(self.params.detector.corner_sigma(quad_size(noisy)))
                obs.append(TagObservation(v.tag_id, noisy, self.camera.bearings(noisy), sigma))
        return tuple(obs[i] for i in self.rng.permutation(len(obs)))

    def sample(
        self, data: mujoco.MjData, p_b_n: np.ndarray, c_b_n: np.ndarray, latency: float = 0.0
    ) -> CameraSample:
        """This frame's detections, valid at ``data.time`` and arriving ``latency`` s later."""
        t, t0 = float(data.time), time.perf_counter()
        tags = self.detect(data, p_b_n, c_b_n)
        self.wall_s["detection"] += time.perf_counter() - t0
        return CameraSample(t_valid=t, t_arrival=t + latency, tags=tags)
