"""SO(3) exponential and logarithm, vectorized over a leading batch of rotations.

The UKF calls these once per sigma point per step, so they are written for arrays of shape
(..., 3) and (..., 3, 3) with no Python loop.  Both are numerically stable over the whole
group:

* near the identity the Rodrigues coefficients are evaluated in cancellation-free forms (exp)
  and by their Taylor series (log), so ``exp(1e-12 · a)`` and ``log`` of a near-identity
  matrix keep full relative precision;
* near θ = π the axial part of R − Rᵀ vanishes and cannot give the axis, so :func:`log` reads
  the axis from the symmetric part (R + Rᵀ)/2 = cos θ I + (1 − cos θ) a aᵀ instead, and takes
  its sign from the (small, but correctly signed) axial part.
"""

from __future__ import annotations

import numpy as np

_SMALL = 1e-4  # rad; below this the Taylor series are exact to double precision
_NEAR_PI_COS = -0.99  # cos θ below this (θ > 172°): axis from the symmetric part
_TINY = np.finfo(float).tiny  # smallest normal double: θ = 0 becomes this in exp's sin θ/θ
_EYE = np.eye(3)


# Levi-Civita generators, flattened: hat(φ).ravel() = φ @ _GENERATORS.
_GENERATORS = np.zeros((3, 9))
_GENERATORS[0, [7, 5]] = 1.0, -1.0
_GENERATORS[1, [2, 6]] = 1.0, -1.0
_GENERATORS[2, [3, 1]] = 1.0, -1.0


def hat(phi: np.ndarray) -> np.ndarray:
    """Skew matrices [φ]× of shape (..., 3, 3) such that hat(a) @ b = a × b."""
    phi = np.asarray(phi, dtype=float)
    return (phi @ _GENERATORS).reshape(phi.shape[:-1] + (3, 3))


def exp(phi: np.ndarray) -> np.ndarray:
    """Rotation matrices exp([φ]×) by Rodrigues: I + A [φ]× + B [φ]×², with [φ]×² = φφᵀ − θ² I.

    A = sin θ/θ and B = (1 − cos θ)/θ² = ½ (sin(θ/2)/(θ/2))².  Neither form cancels: sin is
    correctly rounded near 0, where sin x = x, so both quotients keep full precision as θ → 0
    and only θ = 0 itself (0/0) needs guarding, which clamping θ to the smallest normal double
    does without a branch (sin ε/ε = 1 exactly).  This is the UKF's hot path, called for 33
    sigma points at 100 Hz: few whole-array operations, no np.sinc (whose generality costs
    more than the rotation).
    """
    phi = np.asarray(phi, dtype=float)
    theta2 = np.einsum("...i,...i->...", phi, phi)
    theta = np.maximum(np.sqrt(theta2), _TINY)
    a = np.sin(theta) / theta
    half = 0.5 * theta
    b = np.sin(half) / half
    b *= 0.5 * b
    out: np.ndarray = b[..., None, None] * (phi[..., :, None] * phi[..., None, :])
    out += hat(a[..., None] * phi)
    out += (1.0 - b * theta2)[..., None, None] * _EYE
    return out


def log(c: np.ndarray) -> np.ndarray:
    """Rotation vectors φ with exp(φ) = C, |φ| ≤ π, for matrices of shape (..., 3, 3)."""
    c = np.asarray(c, dtype=float)
    flat = c.reshape(c.shape[:-2] + (9,))
    axial = 0.5 * (flat[..., [7, 2, 3]] - flat[..., [5, 6, 1]])
    cos = np.minimum(np.maximum(0.5 * (np.einsum("...ii->...", c) - 1.0), -1.0), 1.0)
    sin = np.sqrt(np.einsum("...i,...i->...", axial, axial))  # = sin θ · |a|, θ ∈ [0, π]
    theta = np.arctan2(sin, cos)
    small = theta < _SMALL
    scale = np.where(small, 1.0 + theta * theta / 6.0, theta / np.where(small, 1.0, sin))
    phi: np.ndarray = axial * scale[..., None]
    near_pi = cos < _NEAR_PI_COS
    if np.any(near_pi):
        phi[near_pi] = _log_near_pi(c[near_pi], axial[near_pi], theta[near_pi], cos[near_pi])
    return phi


def _log_near_pi(
    c: np.ndarray, axial: np.ndarray, theta: np.ndarray, cos: np.ndarray
) -> np.ndarray:
    """Rotation vectors of matrices (N,3,3) with θ near π, from the symmetric part."""
    sym = 0.5 * (c + np.swapaxes(c, -1, -2))
    aat = (sym - cos[:, None, None] * np.eye(3)) / (1.0 - cos)[:, None, None]  # = a aᵀ
    diag = np.einsum("nii->ni", aat)
    col = np.argmax(diag, axis=-1)  # the best-conditioned column of a aᵀ
    axis = aat[np.arange(len(c)), :, col] / np.sqrt(diag[np.arange(len(c)), col])[:, None]
    sign = np.where(np.einsum("ni,ni->n", axis, axial) < 0.0, -1.0, 1.0)
    phi: np.ndarray = axis * (sign * theta)[:, None]
    return phi
