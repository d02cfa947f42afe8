"""Delayed USBL fixes: the displacement buffer (paper eq. 2).

Delay compensation (Mandt et al.'s "solution E"): a fix valid at t − k is shifted by the
vehicle's motion since then, z(t) = z(t − k) + p(t) − p(t − k), and fused with h(x) = p(t).
The buffer holds the *dead-reckoned displacement* — the running sum of each prediction's
position step — rather than the estimated positions themselves: the two agree while nothing is
fused, but a correction between t − k and t (a tag re-anchoring, another fix) moves the
estimate without moving the vehicle, and must not be added to the shift.  Its length is the
configured maximum delay; older fixes are rejected.  The shift is interpolated linearly
between the two buffered IMU epochs around the fix's time of validity.

The outlier gate is a χ² test with a consensus fallback (:mod:`icedock.estimation.consensus`).
"""

from __future__ import annotations

import numpy as np


class DisplacementBuffer:
    """Cumulative dead-reckoned horizontal displacement d(t) over a bounded past."""

    def __init__(self, duration: float, rate: float):
        n = int(np.ceil(duration * rate * 1.25)) + 2  # margin for IMU jitter and extra syncs
        self._t = np.full(n, -np.inf)
        self._d = np.zeros((n, 2))
        self._next = 0
        self.total = np.zeros(2)

    def reset(self, t: float) -> None:
        """Empty the buffer and start it at ``t`` with zero displacement (a new initialisation)."""
        self._t[:] = -np.inf
        self.total = np.zeros(2)
        self.push(t, np.zeros(2))

    def push(self, t: float, step: np.ndarray) -> None:
        """Add one prediction's horizontal position step, valid at ``t``."""
        self.total = self.total + step
        i = self._next % len(self._t)
        self._t[i], self._d[i] = t, self.total
        self._next += 1

    @property
    def oldest(self) -> float:
        """Time of the oldest buffered epoch (inf when empty): older fixes cannot be shifted."""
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
