"""The navigation filter: the INS state with its marker poses, and updates on a sub-state.

The full state is the vehicle (29 tangent dimensions) plus every marker that has joined it.
Neither the dynamics nor most measurements touch most markers, so sigma points are drawn only
for the *active* sub-state — the vehicle, plus the markers a measurement sees — and the rest of
the covariance follows by linear regression on it:

* predict: Pcross P⁻¹ (the statistical linearisation of f over the vehicle) carries the
  vehicle–marker cross-covariances, P_vm⁺ = F P_vm, while the markers themselves are static;
* update: the states outside the active set a enter h only through their correlation with it,
  so P_xz = P_{·a} P_aa⁻¹ P_az (exact: they do not appear in h).

This keeps an IMU predict at 59 sigma points however many markers are in the state.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Callable

import numpy as np
from icedock.contracts import TagPrior
from icedock.estimation.ins import (
    MARKER_DIM,
    NAV_DIM,
    NavState,
    ProcessNoise,
    error_jacobian,
    first,
    inv_retract,
    mechanize,
    retract,
)
from icedock.estimation.ukf import Innovation, ManifoldUKF, psd_cholesky, symmetrize
from scipy.linalg import cho_solve


class NavFilter:
    """The navigation state with its covariance and time, and the INS model's predict and updates.

    The localization service owns one and decides what is fused when; this class knows how.
    """

    def __init__(
        self,
        ukf: ManifoldUKF,
        noise: ProcessNoise,
        t: float,
        x: NavState,
        p: np.ndarray,
        schmidt_markers: bool = False,
        jacobian_predict: bool = False,
    ):
        if p.shape != (NAV_DIM, NAV_DIM):
            raise ValueError(f"initial covariance must be {NAV_DIM}×{NAV_DIM}, got {p.shape}")
        self.ukf, self.noise, self.t = ukf, noise, t
        self.x, self.p = x, symmetrize(np.asarray(p, dtype=float))
        self.marker_ids: list[int] = []  # tag id of each marker slot, in state order
        # markers as consider states (see ManifoldUKF.correct)
        self.schmidt_markers = schmidt_markers
        # the IMU step's covariance by the error Jacobian, not sigma points (see predict)
        self.jacobian_predict = jacobian_predict

    # ------------------------------------------------------------------ structure
    def marker_indices(self, slots: Iterable[int]) -> np.ndarray:
        """Tangent indices of the markers at ``slots``."""
        return (
            NAV_DIM
            + MARKER_DIM * np.asarray(list(slots), dtype=int)[:, None]
            + np.arange(MARKER_DIM)
        ).ravel()

    def active(self, slots: Iterable[int] = ()) -> np.ndarray:
        """Tangent indices of the vehicle and the markers at ``slots``: what sigma points cover."""
        return np.concatenate([np.arange(NAV_DIM), self.marker_indices(slots)])

    def augment(self, prior: TagPrior) -> int:
        """Add a marker with its calibration prior, uncorrelated with the rest; return its slot."""
        self.x = self.x.append_marker(prior.position, prior.c_m_n)
        n = self.p.shape[0]
        p = np.zeros((n + MARKER_DIM, n + MARKER_DIM))
        p[:n, :n] = self.p
        # a tag told exactly (σ 0) still gets a 0.1 mm / 1e-4 rad prior: a zero-variance block
        # makes the sigma points degenerate and the innovation covariance singular
        sp, sa = max(prior.sigma_position, 1e-4), max(prior.sigma_angle, 1e-4)
        p[n:, n:] = np.diag([sp**2] * 3 + [sa**2] * 3)
        self.p = p
        self.marker_ids.append(prior.tag_id)
        return len(self.marker_ids) - 1

    def marginalize(self, slots: Iterable[int]) -> None:
        """Drop markers from the state (marginalising a Gaussian is deleting its rows/columns)."""
        drop = set(slots)
        keep_slots = [s for s in range(len(self.marker_ids)) if s not in drop]
        keep = self.active(keep_slots)
        self.x = self.x.with_markers(keep_slots)
        self.p = self.p[np.ix_(keep, keep)]
        self.marker_ids = [self.marker_ids[s] for s in keep_slots]

    # ------------------------------------------------------------------ predict
    def predict(self, gyro: np.ndarray, accel: np.ndarray, dt: float) -> None:
        """Mechanise through one IMU sample held for ``dt``.

        With ``jacobian_predict`` the mean is mechanised and the covariance propagated by the
        error Jacobian F: P⁺ = F P Fᵀ + Q on the vehicle block, F P on its cross-covariance
        with the markers (which the IMU does not move).  Otherwise the sigma points go through
        the mechanisation and the markers follow by regression on their statistical
        linearisation.
        """
        nav = slice(0, NAV_DIM)
        if self.jacobian_predict:
            vehicle = self.x.vehicle()
            after = mechanize(vehicle, gyro, accel, dt)
            jac = error_jacobian(vehicle, after.c, gyro, accel, dt)
            self.x = self.x.replace(c=after.c, e=after.e)
            self.p[nav, :] = jac @ self.p[nav, :]
            self.p[:, nav] = self.p[:, nav] @ jac.T
            self.p[nav, nav] = symmetrize(self.p[nav, nav] + self.noise(dt))
            self.t += dt
            return
        vehicle, p_new, p_cross = self.ukf.predict(
            self.x.vehicle(),
            self.p[nav, nav],
            lambda xs: mechanize(xs, gyro, accel, dt),
            self.noise(dt),
            retract,
            inv_retract,
            first,
        )
        self.x = self.x.replace(c=vehicle.c, e=vehicle.e)
        if self.marker_ids:
            f_stat = np.linalg.solve(self.p[nav, nav], p_cross.T).T  # P is symmetric
            self.p[nav, NAV_DIM:] = f_stat @ self.p[nav, NAV_DIM:]
            self.p[NAV_DIM:, nav] = self.p[nav, NAV_DIM:].T
        self.p[nav, nav] = p_new
        self.t += dt

    # ------------------------------------------------------------------ update
    def innovation(
        self,
        h: Callable[[NavState], np.ndarray],
        z: np.ndarray,
        r: np.ndarray,
        slots: Sequence[int] = (),
    ) -> tuple[Innovation, np.ndarray]:
        """Innovation of z = h(vehicle, markers at ``slots``) + noise(R), with the active set."""
        a = self.active(slots)
        sub = self.x.with_markers(slots)
        return self.ukf.innovation(sub, self.p[np.ix_(a, a)], h, z, r, retract), a

    def linear_innovation(
        self, h: Callable[[NavState], np.ndarray], jac: np.ndarray, z: np.ndarray, r: np.ndarray
    ) -> tuple[Innovation, np.ndarray]:
        """Innovation of a measurement affine in the vehicle's tangent error, h(x ⊞ ξ) = h(x) +
        H ξ exactly (``jac``: H, m × NAV_DIM; depth, pressure offset and horizontal position
        are Euclidean parts of the state, so pressure and USBL are).

        The unscented transform of such an h returns these moments exactly, to round-off, at
        59 sigma points' cost; here they are two small products.  The cross-covariance is
        over the whole state (markers included), so :meth:`correct` needs no regression.
        """
        pxz = self.p[:, :NAV_DIM] @ jac.T
        nu = np.asarray(z, dtype=float) - h(self.x.with_markers(()))[0]
        innov = Innovation(nu=nu, S=symmetrize(jac @ pxz[:NAV_DIM] + r), Pxz=pxz)
        return innov, np.arange(self.p.shape[0])

    def iterated_innovation(
        self,
        h: Callable[[NavState], np.ndarray],
        z: np.ndarray,
        r: np.ndarray,
        slots: Sequence[int],
        iterations: int,
    ) -> tuple[Innovation, Innovation, np.ndarray]:
        """As :meth:`innovation`, re-linearised at the posterior.

        See ManifoldUKF.iterated_innovation; returns (prior, final, active set).
        """
        a = self.active(slots)
        sub = self.x.with_markers(slots)
        prior, final = self.ukf.iterated_innovation(
            sub, self.p[np.ix_(a, a)], h, z, r, retract, first, iterations
        )
        return prior, final, a

    def correct(self, innov: Innovation, a: np.ndarray) -> None:
        """Apply an innovation computed on active set ``a``.

        Markers are consider states if so configured (``schmidt_markers``).

        ``a`` lists tangent indices in the order the measurement's markers came in (a camera
        frame's detection order), not in state order, so the cross-covariance is scattered
        back by index: its active rows are the innovation's own, the other rows follow by
        regression on the active block.
        """
        n = self.p.shape[0]
        pxz = np.empty((n, innov.Pxz.shape[1]))
        pxz[a] = innov.Pxz
        rest = np.setdiff1d(np.arange(n), a, assume_unique=True)
        if len(rest):
            # last-resort guard, counted: a correct filter keeps the active block definite
            chol, repaired = psd_cholesky(self.p[np.ix_(a, a)])
            self.ukf.repairs += repaired
            pxz[rest] = self.p[np.ix_(rest, a)] @ cho_solve(
                (chol, True), innov.Pxz, check_finite=False
            )
        consider = np.arange(NAV_DIM, n) if self.schmidt_markers else None
        x, p = self.ukf.correct(self.x, self.p, innov, retract, first, pxz, consider)
        if not all(np.isfinite(a).all() for a in (p, x.c, x.e, x.mp, x.mc)):
            # a measurement beyond what float64 carries (its σ far below the state's): the
            # update is refused whole, never half-applied
            raise FloatingPointError("the update is not finite")
        self.x, self.p = x, p

    def snapshot(self) -> tuple[NavState, np.ndarray, list[int]]:
        """What an update changes (state, covariance, markers), for :meth:`restore`."""
        return self.x, self.p.copy(), list(self.marker_ids)

    def restore(self, snapshot: tuple[NavState, np.ndarray, list[int]]) -> None:
        """Back to a :meth:`snapshot`: an update that failed part-way leaves no trace."""
        self.x, p, ids = snapshot
        self.p, self.marker_ids = p.copy(), list(ids)

    def reset_block(self, idx: np.ndarray, sigmas: np.ndarray) -> None:
        """Forget the correlations of tangent entries ``idx``, give them 1σ ``sigmas``.

        Re-anchoring: what the tags reset starts afresh.
        """
        self.p[idx, :] = 0.0
        self.p[:, idx] = 0.0
        self.p[idx, idx] = np.asarray(sigmas, dtype=float) ** 2
