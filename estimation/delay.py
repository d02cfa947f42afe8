"""Aidings valid in the past: the dead-reckoned change buffer (paper eq. 2).

Delay compensation (Mandt et al.'s "solution E"): a USBL fix valid at t − k is shifted by the
vehicle's motion since then, z(t) = z(t − k) + p(t) − p(t − k), and fused with h(x) = p(t).
The same holds for any quantity the INS integrates: the dock's end-stop switch, reported
closed at t − k over a link with latency, says v(t − k) = 0: the velocity now is the change
v(t) − v(t − k) since then.
The buffer holds the *dead-reckoned change* — the running sum of each prediction's step of the
quantity — rather than the estimated values themselves: the two agree while nothing is fused,
but a correction between t − k and t (a tag re-anchoring, another fix) moves the estimate
without moving the vehicle, and must not be added to the shift.  Its length is the configured
maximum delay; older samples are rejected.  The shift is interpolated linearly between the two
buffered IMU epochs around the sample's time of validity.

The outlier gate is a χ² test with a consensus fallback (:mod:`icedock.estimation.consensus`).
"""

from __future__ import annotations

import numpy as np


class DisplacementBuffer:
    """Cumulative dead-reckoned change d(t) of a ``dim``-vector (the horizontal position for
    USBL, the velocity for the switch) over a bounded past."""

    def __init__(self, duration: float, rate: float, dim: int = 2):
        n = int(np.ceil(duration * rate * 1.25)) + 2  # margin for IMU jitter and extra syncs
        self._t = np.full(n, -np.inf)
        self._d = np.zeros((n, dim))
        self._next = 0
        self.total = np.zeros(dim)

    def reset(self, t: float) -> None:
        """Empty the buffer and start it at ``t`` with zero change (a new initialisation)."""
        self._t[:] = -np.inf
        self.total = np.zeros_like(self.total)
        self.push(t, np.zeros_like(self.total))

    def push(self, t: float, step: np.ndarray) -> None:
        """Add one prediction's step, valid at ``t``."""
        self.total = self.total + step
        i = self._next % len(self._t)
        self._t[i], self._d[i] = t, self.total
        self._next += 1

    @property
    def oldest(self) -> float:
        """Time of the oldest buffered epoch (inf when empty): older samples cannot be shifted."""
        return float(self._t.min()) if np.isfinite(self._t).any() else np.inf

    def at(self, t: float) -> np.ndarray | None:
        """d(t) interpolated between buffered epochs; None if t is older than the buffer."""
        order = np.argsort(self._t)
        ts, ds = self._t[order], self._d[order]
        valid = np.isfinite(ts)
        ts, ds = ts[valid], ds[valid]
        if len(ts) == 0 or t < ts[0]:
            return None
        if t >= ts[-1]:
            newest: np.ndarray = ds[-1].copy()
            return newest
        j = int(np.searchsorted(ts, t, side="right"))
        w = (t - ts[j - 1]) / (ts[j] - ts[j - 1])
        d: np.ndarray = (1.0 - w) * ds[j - 1] + w * ds[j]
        return d
