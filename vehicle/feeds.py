"""Sensor feeds that leaves read directly, besides the fused estimate.

The docking-condition checkers need what the camera saw *in each frame* (the paper's marker
check decays per frame without the marker) and the dock's contact switch; localization keeps
neither.  Both feeds are fed by the runtime from the same samples localization gets, at their
arrival, after the sensor faults (a ``marker_occlusion`` hides tags from both).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from icedock.contracts import CameraSample, DockContactSample, TagObservation


@dataclass(frozen=True)
class DetectionFrame:
    """One camera frame as the leaves see it; frames without tags are frames too."""

    index: int  # 1, 2, ... in arrival order
    t_valid: float  # s, exposure time
    tags: tuple[TagObservation, ...]

    def has(self, tag_id: int) -> bool:
        """Whether tag ``tag_id`` was detected in this frame (the per-frame marker check)."""
        return any(o.tag_id == tag_id for o in self.tags)


class DetectionFeed:
    """The camera's recent frames (``context.detections``)."""

    def __init__(self, keep: int = 256):
        self._frames: deque[DetectionFrame] = deque(maxlen=keep)
        self.count = 0  # frames received so far

    def push(self, sample: CameraSample) -> None:
        """Keep a camera frame, numbered in arrival order; frames without tags count too."""
        self.count += 1
        self._frames.append(DetectionFrame(self.count, sample.t_valid, tuple(sample.tags)))

    @property
    def latest(self) -> DetectionFrame | None:
        """The newest frame, or None before the first."""
        return self._frames[-1] if self._frames else None

    def since(self, index: int) -> list[DetectionFrame]:
        """The frames after frame ``index`` (as many as are kept), oldest first."""
        return [f for f in self._frames if f.index > index]


class DockContactFeed:
    """The dock's end-stop switch as last reported (``context.dock_contact``).

    A report older than ``max_age_s`` (on the vehicle's clock) counts as open: a silent link
    must not confirm a docking.
    """

    def __init__(self, max_age_s: float = 1.0):
        self.max_age_s = max_age_s
        self.last: DockContactSample | None = None
        self.received = 0

    def push(self, sample: DockContactSample) -> None:
        """Take a switch report; one valid before the kept report (a late arrival) is counted but
        not kept."""
        self.received += 1
        if self.last is None or sample.t_valid >= self.last.t_valid:
            self.last = sample

    def closed(self, now: float) -> bool:
        """Whether the switch reads closed in a report no older than ``max_age_s`` at ``now``."""
        return (
            self.last is not None and self.last.closed and now - self.last.t_valid <= self.max_age_s
        )
