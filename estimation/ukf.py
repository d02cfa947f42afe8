"""A generic unscented Kalman filter on manifolds, vectorized over sigma points (after UKF-M).

A model is a handful of pure functions over a *batch* of states (Brossard et al., "A Code for
Unscented Kalman Filtering on Manifolds (UKF-M)", and Hertzberg et al.'s ⊞/⊟):

* ``retract(x, xi)``   x ⊞ ξ for one state ``x`` and a batch of tangent vectors ``xi`` (B, n),
  returning a batch of B states;
* ``inv_retract(x, X)`` the batch X ⊟ x, (B, n);
* ``first(X)``          the state at index 0 of a batch (the sigma point at the mean);
* ``f(X)``, ``h(X)``    dynamics and measurement, batch in, batch out.

The Euclidean case is ``retract = x + xi``, ``inv_retract = X - x``, ``first = X[0]``; the tests
check that this core then reproduces filterpy's ``UnscentedKalmanFilter`` to 1e-9.

Sigma points are drawn in the tangent space at the mean, ξ₀ = 0 and ξ = ±√(n+λ) Lᵢ with L the
lower Cholesky factor of P — the same square root as filterpy's upper factor (its rows are L's
columns).  Weights are filterpy's :class:`MerweScaledSigmaPoints`.

Means and covariances are always taken relative to the transformed centre sigma point (d₀ = 0).
That is what a manifold needs (the tangent space at f(x̂) is where the spread is small), and it
also avoids the cancellation that the large negative centre weight of a small α causes when the
covariance is formed about the weighted mean: with Σ Wc·d = m,

    Σ Wc (d − m)(d − m)ᵀ = Σ Wc d dᵀ + (Σ Wc − 2) m mᵀ.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, TypeVar

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints
from scipy.linalg import cho_factor, cho_solve

# The model's state: whatever ``retract`` returns (a batch of states, or one as a batch of one).
S = TypeVar("S")
# What a transform maps sigma points to: states (predict) or measurement vectors (innovation).
Y = TypeVar("Y")


@dataclass(frozen=True)
class Innovation:
    """A measurement's innovation ν = z ⊟ ẑ, its covariance S and the state cross-covariance."""

    nu: np.ndarray  # (m,)
    S: np.ndarray  # (m, m)
    Pxz: np.ndarray  # (n, m), over the tangent of the state the sigma points were drawn for

    @property
    def nis(self) -> float:
        """Normalised innovation squared νᵀ S⁻¹ ν (χ²(m) when the filter is consistent)."""
        return float(self.nu @ np.linalg.solve(self.S, self.nu))


def symmetrize(p: np.ndarray) -> np.ndarray:
    """(P + Pᵀ)/2: removes the round-off asymmetry products such as K S Kᵀ leave in P."""
    out: np.ndarray = 0.5 * (p + p.T)
    return out


def psd_cholesky(p: np.ndarray, floor: float = 1e-15) -> tuple[np.ndarray, bool]:
    """Lower Cholesky factor of ``p``; if it is not positive definite, of its nearest SPD matrix.

    Returns ``(L, repaired)``.  Repair clips eigenvalues at ``floor`` times the largest one: a
    round-off casualty (P − K S Kᵀ with a near-perfect measurement) is restored without
    changing P measurably; the caller counts repairs so a real modelling problem stays visible.
    """
    try:
        return np.linalg.cholesky(p), False
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(symmetrize(p))
        w = np.maximum(w, floor * max(w.max(), floor))
        return np.linalg.cholesky(symmetrize((v * w) @ v.T)), True


class ManifoldUKF:
    """Unscented transforms for predict and update; the state lives wherever the model says."""

    def __init__(self, alpha: float = 1e-3, beta: float = 2.0, kappa: float = 0.0):
        self.alpha, self.beta, self.kappa = alpha, beta, kappa
        self._weights: dict[int, tuple[np.ndarray, np.ndarray, float, float]] = {}
        self.repairs = 0  # covariance matrices that had to be restored to SPD

    def weights(self, n: int) -> tuple[np.ndarray, np.ndarray, float, float]:
        """(Wm, Wc, √(n+λ), ΣWc − 2) for dimension n.

        Cached: states change dimension with markers.
        """
        if n not in self._weights:
            pts = MerweScaledSigmaPoints(n, self.alpha, self.beta, self.kappa)
            lam = self.alpha**2 * (n + self.kappa) - n
            self._weights[n] = (pts.Wm, pts.Wc, float(np.sqrt(n + lam)), float(pts.Wc.sum() - 2.0))
        return self._weights[n]

    def sigma_offsets(self, p: np.ndarray) -> np.ndarray:
        """Tangent offsets ξ (2n+1, n): 0, then +√(n+λ) Lᵢ, then −√(n+λ) Lᵢ."""
        n = p.shape[0]
        chol, repaired = psd_cholesky(p)
        self.repairs += repaired
        scaled = self.weights(n)[2] * chol.T
        return np.concatenate([np.zeros((1, n)), scaled, -scaled])

    def _moments(self, d: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Weighted mean and covariance of offsets d (d₀ = 0), cancellation-free (see module)."""
        wm, wc, _, wc_sum_minus_2 = self.weights(n)
        m = wm @ d
        return m, (d.T * wc) @ d + wc_sum_minus_2 * np.outer(m, m)

    def _transform(
        self,
        x: S,
        p: np.ndarray,
        g: Callable[[S], Y],
        retract: Callable[[S, np.ndarray], S],
        deviations: Callable[[Y], tuple[Y, np.ndarray]],
    ) -> tuple[np.ndarray, Y, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The unscented transform of (x, P) through g, which predict and innovation share.

        ``deviations(Y)`` splits g's batch into its centre image and the offsets d of every
        image from it (d₀ = 0).  Returns ``(ξ, centre, d, mean of d, covariance of d, Wc)``.
        """
        n = p.shape[0]
        xi = self.sigma_offsets(p)
        centre, d = deviations(g(retract(x, xi)))
        m, cov = self._moments(d, n)
        return xi, centre, d, m, cov, self.weights(n)[1]

    def predict(
        self,
        x: S,
        p: np.ndarray,
        f: Callable[[S], S],
        q: np.ndarray,
        retract: Callable[[S, np.ndarray], S],
        inv_retract: Callable[[S, S], np.ndarray],
        first: Callable[[S], S],
    ) -> tuple[S, np.ndarray, np.ndarray]:
        """Propagate (x, P) through f; additive tangent noise Q.

        Returns ``(x⁺, P⁺, Pcross)`` with Pcross = Σ Wc (ξ⁺ − m) ξᵀ the cross-covariance between
        the propagated and the prior tangent errors: Pcross P⁻¹ is f's statistical
        linearisation, which carries the correlations of states f does not touch (markers).
        """

        def deviations(y: S) -> tuple[S, np.ndarray]:
            centre = first(y)
            return centre, inv_retract(centre, y)

        xi, centre, d, m, p_new, wc = self._transform(x, p, f, retract, deviations)
        p_cross = ((d - m).T * wc) @ xi
        return first(retract(centre, m[None])), symmetrize(p_new + q), p_cross

    def innovation(
        self,
        x: S,
        p: np.ndarray,
        h: Callable[[S], np.ndarray],
        z: np.ndarray,
        r: np.ndarray,
        retract: Callable[[S, np.ndarray], S],
    ) -> Innovation:
        """Innovation of measurement z (in a vector space: h returns the measurement's chart)."""
        xi, z0, dz, m, s, wc = self._transform(x, p, h, retract, lambda zs: (zs[0], zs - zs[0]))
        pxz = (xi.T * wc) @ dz  # Σ Wc ξ = 0, so no mean correction is needed
        return Innovation(nu=np.asarray(z, dtype=float) - (z0 + m), S=symmetrize(s + r), Pxz=pxz)

    def iterated_innovation(
        self,
        x: S,
        p: np.ndarray,
        h: Callable[[S], np.ndarray],
        z: np.ndarray,
        r: np.ndarray,
        retract: Callable[[S, np.ndarray], S],
        first: Callable[[S], S],
        iterations: int,
        tolerance: float = 1e-9,
    ) -> tuple[Innovation, Innovation]:
        """Innovation re-linearised at the posterior mean, as the iterated EKF does, by UT.

        A very informative measurement (28 tag corners at a milliradian) collapses P in one
        step, and then the linearisation error at the *prior* mean — small against the prior
        spread, large against the posterior — biases the update and leaves the filter
        overconfident.  Iterating: draw sigma points at x_i = x ⊞ δ_i with the prior P, take the
        statistical linearisation H_i = Pxzᵀ P⁻¹ there, and set
        δ_{i+1} = K_i (z − ẑ(x_i) + H_i δ_i), the Gauss–Newton step of the MAP problem.

        Returns ``(prior, final)``: the prior innovation (for χ² gates and NIS statistics, which
        are defined on it) and the final one, whose K ν is the correction from x.
        """
        prior = innov = self.innovation(x, p, h, z, r, retract)
        delta = np.zeros(p.shape[0])
        for _ in range(iterations):
            step = self.gain(innov) @ innov.nu
            if np.max(np.abs(step - delta)) < tolerance:
                break
            delta = step
            raw = self.innovation(first(retract(x, delta[None])), p, h, z, r, retract)
            innov = Innovation(
                nu=raw.nu + raw.Pxz.T @ np.linalg.solve(p, delta), S=raw.S, Pxz=raw.Pxz
            )
        return prior, innov

    @staticmethod
    def gain(innov: Innovation, pxz: np.ndarray | None = None) -> np.ndarray:
        """Kalman gain K = Pxz S⁻¹ (``pxz`` overrides the innovation's, e.g. extended to all
        states).

        S is small (1 to 8k) and finite by construction: one measurement is a division, and
        for the rest a Cholesky solve, without scipy's finiteness checks (they would cost more
        than the factorisation itself).
        """
        pxz = innov.Pxz if pxz is None else pxz
        if innov.S.shape == (1, 1):
            k: np.ndarray = pxz / innov.S[0, 0]
            return k
        k_t: np.ndarray = cho_solve(  # Kᵀ = S⁻¹ Pxzᵀ
            cho_factor(innov.S, check_finite=False), pxz.T, check_finite=False
        )
        return k_t.T

    def correct(
        self,
        x: S,
        p: np.ndarray,
        innov: Innovation,
        retract: Callable[[S, np.ndarray], S],
        first: Callable[[S], S],
        pxz: np.ndarray | None = None,
        consider: np.ndarray | None = None,
    ) -> tuple[S, np.ndarray]:
        """x⁺ = x ⊞ Kν, P⁺ = P − K S Kᵀ; with ``consider`` indices, a Schmidt update.

        Schmidt ("consider") states keep their mean and covariance — their gain rows are
        zero — but their cross-covariances with the rest are updated, so their uncertainty
        keeps entering later updates: P⁺ = P − K Pxzᵀ − Pxz Kᵀ + K S Kᵀ with the zeroed K,
        which is P − K S Kᵀ when nothing is considered.
        """
        pxz = innov.Pxz if pxz is None else pxz
        k = self.gain(innov, pxz)
        if consider is None or len(consider) == 0:
            return first(retract(x, (k @ innov.nu)[None])), symmetrize(p - k @ innov.S @ k.T)
        k[consider] = 0.0
        kp = k @ pxz.T
        return first(retract(x, (k @ innov.nu)[None])), symmetrize(
            p - kp - kp.T + k @ innov.S @ k.T
        )
