"""AprilTag corners as bearings on S² (paper eq. 1), their noise, and a pose from several tags.

A corner's bearing in the camera frame is ẑ = C_m^c p_i^m / |C_m^c p_i^m| with the marker's
pose (p_m^n, C_m^n) taken from the state (the markers are augmented into it, see
:mod:`icedock.estimation.filter`).  The measurement lives on S²; its chart is the logarithm at
the *measured* bearing b, log_b(ẑ) = atan2(|Eẑ|, b·ẑ) Eẑ/|Eẑ| with E an orthonormal basis of
b's tangent plane, so the measurement itself is 0 and the innovation is −mean(log_b ẑ).

Noise: corners are detected in pixels with 1σ ``σ_px`` (as the detection reports it, else by the
tag's size in pixels from the detector model, which also gives the inward bias undone first:
:func:`calibrated_observation`);
a bearing's tangent noise is σ_px² J Jᵀ with J = E ∂b/∂(u, v) = b_z E diag(1/f_x, 1/f_y), which
shrinks towards the image edges.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from icedock.contracts import (
    CameraModel,
    DetectorModel,
    TagObservation,
    TagPrior,
    euler_to_matrix,
    outward,
    quad_size,
    tag_corners,
    wrap_angle,
)
from icedock.estimation import so3
from icedock.estimation.ins import E_CA, NavState
from icedock.estimation.updates import chi2_threshold
from numpy.typing import ArrayLike
from scipy.optimize import minimize_scalar


def tangent_basis(b: np.ndarray) -> np.ndarray:
    """Orthonormal bases (N, 2, 3) of the tangent planes of unit vectors b (N, 3)."""
    helper = np.where(np.abs(b[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(b, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return np.stack([e1, np.cross(b, e1)], axis=1)


def s2_log(b: np.ndarray, basis: np.ndarray, b_hat: np.ndarray) -> np.ndarray:
    """log_b(b̂) in b's tangent basis: (N,3) measured, (N,2,3) bases, (B,N,3) predicted →
    (B,N,2)."""
    v = np.einsum("nij,bnj->bni", basis, b_hat)
    s = np.linalg.norm(v, axis=-1)
    angle = np.arctan2(s, np.einsum("nj,bnj->bn", b, b_hat))
    out: np.ndarray = v * np.where(s < 1e-12, 1.0, angle / np.where(s < 1e-12, 1.0, s))[..., None]
    return out


def corner_bearings(
    x: NavState, corners_m: np.ndarray, camera_b: np.ndarray, c_b_c: np.ndarray
) -> np.ndarray:
    """Predicted corner bearings (B, 4k, 3) for the k markers in x; corners_m is (k, 4, 3);
    the camera at ``camera_b`` in b, turned by ``c_b_c`` (b → camera) as the vehicle is told,
    and off that by the state's misalignment cθ."""
    p_n = x.mp[:, :, None, :] + np.einsum("bkij,kcj->bkci", x.mc, corners_m)
    p_b = np.einsum("bji,bkcj->bkci", x.c, p_n - x.p[:, None, None, :])
    p_c = (p_b - camera_b) @ c_b_c.T
    p_c = np.einsum("bij,bkcj->bkci", so3.exp(-x.e[:, E_CA]), p_c).reshape(len(x.e), -1, 3)
    bearings: np.ndarray = p_c / np.linalg.norm(p_c, axis=-1, keepdims=True)
    return bearings


class CalibratedTag(NamedTuple):
    """A detection with the detector's bias undone, and the detector model's noise for its size."""

    observation: TagObservation
    sigma_px: float  # each corner's 1σ
    pull_sigma_px: float  # 1σ of the pull's variation by view, the four corners together


def calibrated_observation(
    o: TagObservation, camera: CameraModel, detector: DetectorModel
) -> CalibratedTag:
    """A detection with the detector's known inward bias undone, and its noise in px: the
    detection's own ``sigma_px`` when the detector reports one, else the model's at its size.

    The detector pulls every corner towards the tag's centre by b(s) (s the tag's size in px,
    :class:`~icedock.contracts.DetectorModel`); left in, it shrinks every tag and reads as range,
    the same way in every frame, which no amount of averaging removes.
    """
    size = quad_size(o.pixels)
    pixels = o.pixels + float(detector.corner_bias(size)) * outward(o.pixels)
    sigma = float(detector.corner_sigma(size)) if o.sigma_px is None else o.sigma_px
    return CalibratedTag(
        TagObservation(o.tag_id, pixels, camera.bearings(pixels), sigma),
        sigma,
        float(detector.pull_sigma(size)),
    )


class TagMeasurement:
    """One camera frame's corners of k known tags, as a vector measurement of dimension 8k.

    ``sigma_px``: each observation's corner 1σ in pixels (its R follows through the pinhole
    Jacobian, see the module docstring); ``pull_sigma_px``: each observation's 1σ of the
    detector's pull varying by view, which moves the tag's four corners along their diagonals
    together (a rank-one term of the tag's 8×8 block).
    """

    def __init__(
        self,
        observations: list[TagObservation],
        priors: list[TagPrior],
        camera: CameraModel,
        sigma_px: ArrayLike,
        pull_sigma_px: ArrayLike | None = None,
    ):
        self.b = np.concatenate([o.bearings for o in observations])
        self.basis = tangent_basis(self.b)
        self.corners_m = np.stack([tag_corners(p.size) for p in priors])
        self.camera_b = np.asarray(camera.position_b, dtype=float)
        self.c_b_c = camera.c_b_c
        sigma = np.repeat(np.asarray(sigma_px, dtype=float), 4)  # per corner
        jac = (
            self.basis[:, :, :2]
            * np.array([1.0 / camera.fx, 1.0 / camera.fy])
            * self.b[:, 2:3, None]
        )
        blocks = sigma[:, None, None] ** 2 * jac @ np.swapaxes(jac, -1, -2)
        n = len(self.b)
        self.r = np.zeros((2 * n, 2 * n))
        for i, block in enumerate(blocks):
            self.r[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = block
        if pull_sigma_px is not None:
            pulls = np.asarray(pull_sigma_px, dtype=float)
            for k, (o, pull) in enumerate(zip(observations, pulls)):
                w = np.einsum("cij,cj->ci", jac[4 * k : 4 * k + 4], outward(o.pixels)).ravel()
                self.r[8 * k : 8 * k + 8, 8 * k : 8 * k + 8] += pull**2 * np.outer(w, w)
        self.z = np.zeros(2 * n)

    def h(self, x: NavState) -> np.ndarray:
        """The measurement model: the predicted corners' charts at the measured bearings (B, 8k)."""
        return s2_log(
            self.b, self.basis, corner_bearings(x, self.corners_m, self.camera_b, self.c_b_c)
        ).reshape(len(x.e), -1)


def levelled_pose_from_tags(
    observations: list[TagObservation],
    priors: list[TagPrior],
    camera: CameraModel,
    roll: float,
    pitch: float,
    sigma_px: ArrayLike,
    yaw_hint: float | None = None,
) -> tuple[np.ndarray, np.ndarray] | None:
    """Vehicle pose (p, C_b^n) from the corners of known tags, with roll and pitch given.

    Used when the filter's pose is too far off to linearise about (re-anchoring, alignment),
    so it needs no initial guess for what it solves: heading and position.  Roll and pitch
    come from the filter (levelled by gravity to a few hundredths of a degree) rather than
    from the image, because a small planar target a few metres away pins them down badly: the
    tag ring of the tests, 1.2 m across at 4.5 m with 0.5 px noise, sends free 6-DoF PnP
    (OpenCV's SQPnP) into the mirror solution, 17° off in pitch and 1.5 m in depth.  With
    the vertical known the problem has one non-linear unknown: for each heading the position
    is linear least squares on the rays (each corner X lies on the ray c + s·d, so
    [d]× p = [d]× (X − C r_cam)), and the heading the minimum of the angular residual over a
    1° grid, refined by a bounded scalar search.

    Heading and lateral position still trade off: rotating about the target while sliding
    sideways keeps every bearing but for the target's perspective, which a 1.2 m ring at 4.5 m
    barely shows, and the tags' calibration error (2 cm at 4.5 m is four times the pixel
    noise) moves the minimum by degrees.  So with a ``yaw_hint`` (the filter's heading) the
    heading is the admissible one nearest the hint: headings whose residual is within a
    χ²(1) margin (99 %) of the best, in units of a corner's angular 1σ (pixel noise and
    calibration together; ``sigma_px`` per observation), are all consistent with the image.
    None with fewer than 4 corners in front of the camera.
    """
    points_n = np.concatenate([p.position + tag_corners(p.size) @ p.c_m_n.T for p in priors])
    b = np.concatenate([o.bearings for o in observations])
    if len(b) < 4 or np.any(b[:, 2] <= 0.0):
        return None
    r_cam = np.asarray(camera.position_b, dtype=float)
    b_body = b @ camera.c_b_c  # C_c^b b, rows

    def solve(yaws: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c = np.array([euler_to_matrix(roll, pitch, y) for y in np.atleast_1d(yaws)])  # (Y, 3, 3)
        d = np.einsum("yij,nj->yni", c, b_body)  # ray directions in n
        proj = np.eye(3) - d[..., :, None] * d[..., None, :]  # (I − d dᵀ) = [d]×ᵀ[d]×
        rhs = points_n - np.einsum("yij,j->yi", c, r_cam)[:, None, :]
        p = np.linalg.solve(proj.sum(axis=1), np.einsum("ynij,ynj->yi", proj, rhs)[..., None])[
            ..., 0
        ]
        to_point = points_n - (p + np.einsum("yij,j->yi", c, r_cam))[:, None, :]
        u = to_point / np.linalg.norm(to_point, axis=-1, keepdims=True)
        # [d]× is blind to the ray's sign: a corner behind the camera counts as a full miss
        behind = np.einsum("yni,yni->yn", u, d) < 0.0
        return p, c, np.sum(np.cross(u, d) ** 2, axis=-1).sum(axis=-1) + behind.sum(axis=-1)

    grid = np.deg2rad(np.arange(-180.0, 180.0, 1.0))
    cost = solve(grid)[2]
    i = int(np.argmin(cost))
    best = minimize_scalar(
        lambda y: float(solve(y)[2][0]),
        bounds=(grid[i] - 0.02, grid[i] + 0.02),
        method="bounded",
        options={"xatol": 1e-7},
    )
    yaw = best.x
    if yaw_hint is not None:
        # a corner's angular 1σ: pixel noise plus the tag's calibration error seen from its range
        ranges = np.linalg.norm(points_n - solve(yaw)[0][0], axis=1)
        calib = (
            np.concatenate(
                [
                    np.full(4, np.hypot(p.sigma_position, p.sigma_angle * p.size / 2.0))
                    for p in priors
                ]
            )
            / ranges
        )
        pixel = np.repeat(np.asarray(sigma_px, dtype=float), 4) / camera.fx
        margin = chi2_threshold(0.99, 1) * float(np.mean(pixel**2 + calib**2))
        admissible = np.append(grid[cost <= best.fun + margin], yaw)
        if float(solve(yaw_hint)[2][0]) <= best.fun + margin:
            yaw = yaw_hint
        else:
            yaw = admissible[np.argmin(np.abs(wrap_angle(admissible - yaw_hint)))]
    p, c, _ = solve(yaw)
    return p[0], c[0]
