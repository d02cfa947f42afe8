"""Robust fallbacks of the χ² gates: samples that the gate rejected but that agree among themselves.

A χ² gate trusts the filter's covariance.  A filter that has gone wrong — metres off after long
dead reckoning, or with a velocity error after a bad correction — believes itself and rejects
every sample that would correct it, exactly when they matter.  The fallback keeps the samples
its gate rejected; when the last ``count`` of them (within ``window`` seconds, none accepted in
between) agree with *each other*, which a lone outlier or a burst of random ones does not, the
filter is wrong and not the sensor: the caller admits the discrepancy (inflates the covariance
by the innovation) and fuses.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from icedock.estimation.updates import chi2_threshold


class RejectedSamples:
    """The latest gate-rejected samples of one sensor, forgotten when one is accepted."""

    def __init__(self, count: int, window: float):
        self.count, self.window = count, window
        # (t_valid, *values): what the values are is the subclass's (see its ``add``)
        self._samples: deque[tuple[Any, ...]] = deque(maxlen=count)

    def clear(self) -> None:
        """Forget the kept samples: a sample was fused, so the run of rejections is over."""
        self._samples.clear()

    def add(self, t_valid: float, *values: Any) -> None:
        """Keep a gate-rejected sample; the oldest drops out beyond ``count``."""
        self._samples.append((t_valid, *values))

    def recent(self, t_valid: float) -> list[tuple[Any, ...]]:
        """The kept samples within the window before ``t_valid``; [] unless there are ``count``."""
        kept = [s for s in self._samples if t_valid - s[0] <= self.window]
        return kept if len(kept) >= self.count else []


class PositionConsensus(RejectedSamples):
    """Delayed USBL fixes: do they fit one position once each is moved to a common time?

    ``add(t_valid, z, R, d)`` with d the dead-reckoned displacement at the fix's time of
    validity (:class:`~icedock.estimation.delay.DisplacementBuffer`): z − d is the fix carried
    back to the buffer's origin, where all of them must meet (χ² with 2(n − 1) dof).
    """

    def __init__(self, count: int, window: float, probability: float):
        super().__init__(count, window)
        self.probability = probability

    def agree(self, t_valid: float) -> bool:
        """Whether the last ``count`` fixes meet at one position (χ² test at ``probability``)."""
        fixes = self.recent(t_valid)
        if not fixes:
            return False
        shifted = np.array([np.asarray(z) - d for _, z, _, d in fixes])
        info = np.array([np.linalg.inv(r) for _, _, r, _ in fixes])
        mean = np.linalg.solve(info.sum(axis=0), np.einsum("nij,nj->i", info, shifted))
        res = shifted - mean
        spread = float(np.einsum("ni,nij,nj->", res, info, res))
        return spread <= chi2_threshold(self.probability, 2 * (len(fixes) - 1))


class VelocityConsensus(RejectedSamples):
    """DVL samples: could one vehicle have produced them all, given how fast it can accelerate?

    ``add(t_valid, v_b, sigma)``.  Consecutive samples must differ on every body axis by no
    more than ``max_acceleration`` times the time between them plus 3σ of the difference: a
    physical velocity stream passes whatever the filter believes, random outliers do not.  (The
    filter's own innovations are no test here: a tilt error makes them grow steadily.)
    """

    def __init__(self, count: int, window: float, max_acceleration: np.ndarray):
        super().__init__(count, window)
        self.max_acceleration = np.asarray(max_acceleration, dtype=float)

    def agree(self, t_valid: float) -> bool:
        """Whether the last ``count`` samples are one physically possible velocity stream."""
        samples = self.recent(t_valid)
        return bool(samples) and self._physical(samples)

    def continued_by(self, t_valid: float, v_b: np.ndarray, sigma: float) -> bool:
        """Whether a sample the gate passed continues the rejected ones kept within the window
        as one physical stream: the filter's covariance has grown until a velocity error it
        kept rejecting fits, and the filter would now explain it by whatever grew most (the
        tilt, through g·δθ) rather than by its velocity."""
        kept = [s for s in self._samples if t_valid - s[0] <= self.window]
        return bool(kept) and self._physical([*kept, (t_valid, v_b, sigma)])

    def _physical(self, samples: list[tuple[Any, ...]]) -> bool:
        for (t0, v0, s0), (t1, v1, s1) in zip(samples, samples[1:]):
            allowed = self.max_acceleration * (t1 - t0) + 3.0 * np.hypot(s0, s1)
            if np.any(np.abs(np.asarray(v1) - np.asarray(v0)) > allowed):
                return False
        return True
