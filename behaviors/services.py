"""What leaves may ask of the vehicle: the services the runtime puts in the node Context.

Leaves see these and the contracts, never the simulator: the same leaves run on a real vehicle
whose middleware implements the same services.  Each node class names the services it uses
(``SERVICES``); the executive checks them when it builds the tree (:func:`check`), so a missing
or wrong service is an error naming the node and the service before anything runs, not an
``AttributeError`` in the middle of a mission.

=================  ===========================================================================
``clock``          :class:`~icedock.behaviors.clock.Clock`: the time, and nothing else
``localization``   :class:`Localization`: the estimate (``icedock.estimation``)
``guidance``       :class:`Guidance`: waypoint, hold and push commands (``icedock.vehicle``)
``dock``           :class:`Dock`: the dock pose the vehicle is told
                   (:class:`~icedock.contracts.DockPose`)
``detections``     :class:`Detections`: each camera frame's tags (``icedock.vehicle.feeds``)
``dock_contact``   :class:`DockContact`: the end-stop switch as the dock reports it
``body``           :class:`Body`: the vehicle's nose tip and hull radius (nominal)
``area``           :class:`Area`: the water the vehicle is told it operates in (optional: the
                   guidance leaves refuse a waypoint outside it where a run gives one)
=================  ===========================================================================
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
from icedock.behaviors.clock import Clock
from icedock.config import did_you_mean
from icedock.contracts import PoseEstimate, Push, Waypoint


@runtime_checkable
class Localization(Protocol):
    """The estimate the leaves judge everything on (never the truth)."""

    def estimate(self) -> PoseEstimate:
        """The current estimate of pose, velocity and their covariance."""


@runtime_checkable
class Guidance(Protocol):
    """Where the leaves' commands go (the vehicle's guidance and control)."""

    def go_to(self, waypoint: Waypoint) -> None:
        """Make ``waypoint`` the active command (sending the same one again keeps its progress)."""

    def hold(self) -> None:
        """Hold the current estimated pose (the safe command after a halt)."""

    def push(self, command: Push) -> None:
        """Thrust along an axis with an open-loop surge force (the finishing stage)."""

    def reached(self) -> bool:
        """Whether the active waypoint is reached, judged on the vehicle's estimate."""


@runtime_checkable
class Dock(Protocol):
    """The dock pose the vehicle is told, and conversions between NED and the dock frame."""

    position: np.ndarray  # the docking goal, NED
    yaw: float
    c_d_n: np.ndarray
    docked_heading: float

    def to_nav(self, p_d: npt.ArrayLike) -> np.ndarray:
        """A point of the dock frame in NED."""

    def to_dock(self, p_n: npt.ArrayLike) -> np.ndarray:
        """A NED point in the dock frame."""


class Frame(Protocol):
    """One camera frame of :class:`Detections` (``icedock.vehicle.feeds.DetectionFrame``)."""

    @property
    def index(self) -> int:
        """1, 2, ... in arrival order."""

    def has(self, tag_id: int) -> bool:
        """Whether the tag ``tag_id`` was decoded in the frame."""


@runtime_checkable
class Detections(Protocol):
    """The camera's recent frames, for checkers that judge per frame rather than per tick."""

    count: int

    @property
    def latest(self) -> Frame | None:
        """The newest frame, or None before the first (MarkerVisibility starts from it)."""

    def since(self, index: int) -> Sequence[Frame]:
        """The camera frames after frame ``index``, oldest first."""


@runtime_checkable
class DockContact(Protocol):
    """The dock's end-stop switch, as the dock reports it over its link."""

    def closed(self, now: float) -> bool:
        """Whether the end-stop switch is reported closed (a stale report is open)."""


@runtime_checkable
class Body(Protocol):
    """What the vehicle's software knows of its own shape (nominal)."""

    nose_b: np.ndarray
    hull_radius: float


@runtime_checkable
class Area(Protocol):
    """The water the vehicle is told it operates in (:class:`~icedock.contracts.OperatingArea`)."""

    def outside(self, p_ned: npt.ArrayLike) -> str | None:
        """None for a NED point in the area, else why not (for a message)."""


PROTOCOLS: dict[str, type] = {
    "clock": Clock,
    "localization": Localization,
    "guidance": Guidance,
    "dock": Dock,
    "detections": Detections,
    "dock_contact": DockContact,
    "body": Body,
    "area": Area,
}


def problem(context: Any, names: Iterable[str]) -> str | None:
    """Why ``context`` cannot serve a node that uses the services ``names``, or None: every
    missing service and every wrong one, together."""
    names = list(names)
    missing = [n for n in names if getattr(context, n, None) is None]
    why = []
    if missing:
        why.append(
            f"needs the service{'s' if len(missing) > 1 else ''}"
            f" {', '.join(repr(m) for m in missing)}, which this run does not "
            f"provide (vehicle nodes run under `icedock run`, not `icedock tick`)"
        )
    for n in names:
        given = getattr(context, n, None)
        if given is not None and not isinstance(given, PROTOCOLS[n]):
            why.append(
                f"needs a {PROTOCOLS[n].__name__} as service '{n}', but its"
                f" {type(given).__name__} lacks {', '.join(_lacking(given, PROTOCOLS[n]))}"
            )
    return "; ".join(why) or None


def misspelt(names: Iterable[str]) -> list[str]:
    """``'x' (did you mean 'y'?)`` for each of ``names`` that is no service but close to one: a
    misspelt keyword argument.  Other names stay allowed, as a run's own context entries for
    its own nodes (a test's ``trace``)."""
    return [
        f"{n!r}{hint}" for n in names if n not in PROTOCOLS and (hint := did_you_mean(n, PROTOCOLS))
    ]


def _lacking(obj: Any, protocol: type) -> list[str]:
    members = [m for m in vars(protocol) if not m.startswith("_")] + list(
        getattr(protocol, "__annotations__", {})
    )
    return sorted({m for m in members if not hasattr(obj, m)})
