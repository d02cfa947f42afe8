"""The estimate the vehicle flies on: the filter's, with USBL corrections blended in.

The paper saw the estimate jump by centimetres at each USBL arrival, enough to unsettle the
control.  The jump is the Kalman gain times a genuine innovation, so the filter itself should
take it whole; what the controller is handed need not.  :class:`CorrectionBlend` is an output
observer in the manner of ArduPilot EKF3's output predictor (``EK3_TAU_OUTPUT``): the position
correction a fix makes is held back as an offset and let through with time constant τ, so the
output moves smoothly to the filter's estimate.  The filter, its covariance and every later
update are untouched.

The output is off the filter's mean by the offset ``d`` still held back, so its error
covariance is the filter's plus ``d dᵀ``: the reported covariance stays honest (consistent)
while the offset decays.
"""

from __future__ import annotations

import numpy as np


class CorrectionBlend:
    """Position corrections held back and released with time constant ``tau`` (s).

    :meth:`hold` takes a correction the filter has just applied; :meth:`output` gives the
    position and covariance to publish at time ``t`` (non-decreasing).  ``tau`` 0 passes every
    correction at once.
    """

    def __init__(self, tau: float):
        self.tau = tau
        self.offset = np.zeros(3)  # filter minus output, m
        self._t: float | None = None

    def hold(self, correction: np.ndarray) -> None:
        """The filter's position just moved by ``correction`` (m, n): release it gradually."""
        if self.tau > 0.0:
            self.offset = self.offset + correction

    def reset(self) -> None:
        """A deliberate jump (a new start, a re-anchoring): the output is the filter's."""
        self.offset = np.zeros(3)

    def output(
        self, t: float, position: np.ndarray, covariance: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(position, 9×9 covariance over δp, δθ, δv) of the output at ``t``."""
        if self._t is not None and t > self._t and np.any(self.offset):
            # a non-zero offset was held, so tau > 0; below a micrometre it is let go
            self.offset = self.offset * np.exp(-(t - self._t) / self.tau)
            if np.linalg.norm(self.offset) < 1e-6:
                self.offset = np.zeros(3)
        self._t = t if self._t is None else max(self._t, t)
        if not np.any(self.offset):
            return position, covariance
        covariance = covariance.copy()
        covariance[:3, :3] += np.outer(self.offset, self.offset)
        return position - self.offset, covariance
