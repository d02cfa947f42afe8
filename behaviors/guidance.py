"""Guidance leaves: they write waypoint commands and end when the estimate says they are reached.

Every leaf here is a BT.CPP StatefulAction: ``on_start`` sends the command, ``on_running``
returns SUCCESS once ``context.guidance.reached()`` (judged on the estimate, never on truth) and
FAILURE when the leaf's own ``timeout_s`` has passed on the executive's clock; a halt (a
reactive parent, a Timeout above it) leaves the vehicle holding its pose.

Positions may be given in the navigation frame (NED) or, with ``frame: dock``, in the dock
frame the vehicle is told (x along the cone axis out of the dock, z down; yaw 0 faces the dock)
— so a mission can say "5 m in front of the dock" and survive a re-surveyed dock.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from icedock.behaviors.node import ActionNode, BoundRef, BtNode, NodeArgs, Status
from icedock.behaviors.ports import Choice, Float, List, Port, Vector, input_port
from icedock.behaviors.registry import register
from icedock.contracts import PoseEstimate, Waypoint, YawMode, matrix_to_euler

FRAMES = ("nav", "dock")


def _common_ports(timeout_default: float) -> tuple[Port, Port, Port, Port]:
    return (
        input_port(
            "speed",
            Float(min=0.01, max=2.0),
            default=0.3,
            unit="m/s",
            description="cruise speed along the line of sight",
        ),
        input_port(
            "tolerance_m",
            Float(min=0.01),
            default=0.1,
            unit="m",
            description="reached within this distance",
        ),
        input_port(
            "tolerance_yaw_deg",
            Float(min=0.1, max=180.0),
            default=2.0,
            unit="deg",
            description="reached within this yaw error",
        ),
        input_port(
            "timeout_s",
            Float(min=0.0),
            default=timeout_default,
            unit="s",
            description="FAILURE if not reached by then",
        ),
    )


class _GuidanceLeaf(ActionNode):
    """Sends one or more waypoints in turn; SUCCESS after the last, FAILURE on timeout."""

    SERVICES = ("localization", "guidance", "dock")
    # the ports that place the leaf's waypoints when they are given in the mission (none: it
    # makes them from the estimate), which are checked against the water the vehicle is told
    PLACE_PORTS: ClassVar[tuple[str, ...]] = ()

    def __init__(self, args: NodeArgs, children: Sequence[BtNode] = ()) -> None:
        super().__init__(args, children)
        # a waypoint the mission places outside the told water is an error at its line when
        # the tree is built: written in the file, or passed as a SubTree call's literal (set
        # in the subtree's blackboard before it builds); one another node writes, when the
        # leaf starts
        told = getattr(self.context, "area", None) is not None
        if told and self.PLACE_PORTS and all(self._known(p) for p in self.PLACE_PORTS):
            why = self._outside_area(self.positions())
            if why is not None:
                raise self.error(why)

    def _known(self, port: str) -> bool:
        value = self._inputs.get(port)
        return value.__class__ is not BoundRef or value.key in self.scope

    def _outside_area(self, positions: Sequence[np.ndarray]) -> str | None:
        """Why one of the waypoints is outside the area the run is told of (None: they are
        all in it, or no area is told).  One placed in the dock frame may be outside by what
        the told dock pose may be off, 4σ of its survey at the waypoint's range."""
        area = getattr(self.context, "area", None)
        if area is None:
            return None
        dock = self.context.dock if self.get_input("frame") == "dock" else None
        for i, p in enumerate(positions):
            margin = 0.0
            if dock is not None:
                reach = float(np.hypot(*(p[:2] - np.asarray(dock.position, float)[:2])))
                # its survey's σ, where the dock service tells them (DockPose does)
                sigma_p, sigma_a = (
                    getattr(dock, k, 0.0) for k in ("sigma_position", "sigma_angle")
                )
                margin = 4.0 * (sigma_p + reach * sigma_a)
            why = area.outside(p, margin)
            if why is not None:
                where = ", ".join(f"{round(x, 3) + 0.0:g}" for x in p)
                told = ""
                if dock is not None:
                    off = f", which may be {margin:.2g} m off there" if margin > 0.0 else ""
                    told = f" (placed by the dock pose it is told{off})"
                refs = [v.key for v in self._inputs.values() if v.__class__ is BoundRef]
                source = f" (from {', '.join('{' + k + '}' for k in refs)})" if refs else ""
                return f"waypoint {i + 1}{source}: NED [{where}] m{told} is outside {why}"
        return None

    def waypoints(self) -> list[Waypoint]:
        raise NotImplementedError

    def positions(self) -> list[np.ndarray]:
        """The NED positions of the waypoints the ports place (:attr:`PLACE_PORTS`)."""
        raise NotImplementedError

    def _waypoint(
        self,
        position_n: npt.ArrayLike,
        yaw: float,
        yaw_mode: YawMode,
        roll: float = 0.0,
        pitch: float = 0.0,
    ) -> Waypoint:
        return Waypoint(
            position=np.asarray(position_n, float),
            attitude=np.array([roll, pitch, yaw]),
            yaw_mode=yaw_mode,
            tolerance_position=self.get_input("tolerance_m"),
            tolerance_yaw=np.deg2rad(self.get_input("tolerance_yaw_deg")),
            speed=self.get_input("speed"),
        )

    def _to_nav(
        self, position: npt.ArrayLike, yaw_deg: float, frame: str
    ) -> tuple[np.ndarray, float]:
        if frame == "dock":
            dock = self.context.dock
            return dock.to_nav(position), dock.docked_heading + np.deg2rad(yaw_deg)
        return np.asarray(position, float), float(np.deg2rad(yaw_deg))

    def estimate(self) -> PoseEstimate:
        """The vehicle's current estimate (``context.localization``)."""
        return self.context.localization.estimate()

    def on_start(self) -> Status:
        self._queue = self.waypoints()
        why = self._outside_area([w.position for w in self._queue]) if self.PLACE_PORTS else None
        if why is not None:  # an entry another node wrote: a value the port cannot take
            return self.fault(why)
        self._started = self.context.clock.now()
        self.context.guidance.go_to(self._queue[0])
        return Status.RUNNING

    def on_running(self) -> Status:
        if self.context.guidance.reached():
            self._queue.pop(0)
            if not self._queue:
                return Status.SUCCESS
            self.context.guidance.go_to(self._queue[0])
        if self.waited(self._started, 1000.0 * self.get_input("timeout_s")):
            self.context.guidance.hold()
            return Status.FAILURE
        return Status.RUNNING

    def on_halted(self) -> None:
        self.context.guidance.hold()


YAW_MODE = input_port(
    "yaw_mode",
    Choice(tuple(m.value for m in YawMode)),
    default="face_path",
    description="face_path: head along the line of sight, then take yaw_deg;"
    " hold_yaw: hold yaw_deg all the way",
)
_YAW = Float(min=-360.0, max=360.0)
_YAW_TEXT = "heading (in the dock frame: relative to facing the dock)"
_TILT = Float(min=-30.0, max=30.0)
# GoToWaypoint's pose by component, in the order of its ``pose`` port
_POSE_PORTS = ("x", "y", "z", "roll_deg", "pitch_deg", "yaw_deg")
# each pose component's type, the same for a port, a ``pose`` and a path's row: a depth, a
# heading within a turn, a tilt the vehicle can hold
_POSE_TYPES = {
    "x": Float(),
    "y": Float(),
    "z": Float(min=0.0),
    "roll_deg": _TILT,
    "pitch_deg": _TILT,
    "yaw_deg": _YAW,
}


def _pose_vector(names: tuple[str, ...]) -> Vector:
    return Vector(fields=tuple((n, _POSE_TYPES[n]) for n in names))


def _listed(names: list[str]) -> str:
    return ", ".join(f"'{n}'" for n in names)


FRAME = input_port(
    "frame",
    Choice(FRAMES),
    default="nav",
    description="nav: NED; dock: x, y in the dock frame (x out of the dock), yaw 0 facing the"
    " dock; z is a depth in either frame",
)


@register
class GoToWaypoint(_GuidanceLeaf):
    """Go to a 6-D waypoint (paper III-A) and succeed when the estimate says it is reached.

    The pose is given either by component (``x``, ``y``, ``z``, ``roll_deg``, ``pitch_deg``,
    ``yaw_deg``, each a literal or a ``{key}``) or whole as ``pose`` — a 6-D literal or a
    ``{key}`` another node wrote (BT.CPP's "1;2;3;0;0;90" too), so one entry can carry a goal
    from the node that plans it to the node that flies it."""

    PORTS = (
        input_port(
            "x",
            _POSE_TYPES["x"],
            default=None,
            unit="m",
            description="north (or dock x); x, y, z or pose",
        ),
        input_port("y", _POSE_TYPES["y"], default=None, unit="m", description="east (or dock y)"),
        input_port("z", _POSE_TYPES["z"], default=None, unit="m", description="depth"),
        input_port(
            "yaw_deg", _POSE_TYPES["yaw_deg"], default=0.0, unit="deg", description=_YAW_TEXT
        ),
        input_port(
            "roll_deg", _POSE_TYPES["roll_deg"], default=0.0, unit="deg", description="roll"
        ),
        input_port(
            "pitch_deg", _POSE_TYPES["pitch_deg"], default=0.0, unit="deg", description="pitch"
        ),
        input_port(
            "pose",
            _pose_vector(_POSE_PORTS),
            default=None,
            unit="m, m, m, deg, deg, deg",
            description="[x, y, z, roll_deg, pitch_deg, yaw_deg] in one, instead of the six ports",
        ),
        YAW_MODE,
        FRAME,
        *_common_ports(timeout_default=120.0),
    )

    PLACE_PORTS = ("pose", *_POSE_PORTS, "frame")

    @classmethod
    def check_given(cls, given: Collection[str]) -> list[str]:
        """The pose comes one way: ``pose``, or ``x``, ``y`` and ``z`` (with the angles)."""
        if "pose" in given:
            both = [k for k in _POSE_PORTS if k in given]
            if both:
                return [f"parameters 'pose' and {_listed(both)}: give the pose one way, not both"]
            return []
        return [
            f"missing required parameter '{k}' (or 'pose': [x, y, z, roll_deg, pitch_deg, yaw_deg])"
            for k in "xyz"
            if k not in given
        ]

    def _placed(self) -> tuple[np.ndarray, float, list[float]]:
        """The ports' pose: NED position (``z`` stays a depth in the dock frame too), heading
        (rad), and the pose as given."""
        pose = self.get_input("pose")
        if pose is None:
            pose = [self.get_input(k) for k in _POSE_PORTS]
        x, y, z, _, _, yaw_deg = pose
        p, yaw = self._to_nav([x, y, z], yaw_deg, self.get_input("frame"))
        p[2] = z  # depth stays a depth in either frame
        return p, yaw, list(pose)

    def positions(self) -> list[np.ndarray]:
        return [self._placed()[0]]

    def waypoints(self) -> list[Waypoint]:
        """The ports' one waypoint, in the navigation frame."""
        p, yaw, pose = self._placed()
        yaw_mode = YawMode(self.get_input("yaw_mode"))
        return [self._waypoint(p, yaw, yaw_mode, np.deg2rad(pose[3]), np.deg2rad(pose[4]))]


@register
class FollowPath(_GuidanceLeaf):
    """Go through a list of waypoints [x, y, z, yaw_deg] in turn; succeed after the last."""

    PORTS = (
        input_port(
            "waypoints",
            List(_pose_vector(("x", "y", "z", "yaw_deg"))),
            unit="m, m, m, deg",
            description="[[x, y, z, yaw_deg], ...]",
        ),
        YAW_MODE,
        FRAME,
        *_common_ports(timeout_default=600.0),
    )

    PLACE_PORTS = ("waypoints", "frame")

    @classmethod
    def check_static(cls, params: Mapping[str, Any], n_children: int) -> list[str]:
        """An empty path is refused before the run: there would be nothing to go to."""
        if "waypoints" in params and not params["waypoints"]:
            return ["parameter 'waypoints': the path needs at least one waypoint"]
        return []

    def _placed(self) -> list[tuple[np.ndarray, float]]:
        """The path in the navigation frame, (position, heading); each point keeps its ``z``
        as a depth."""
        out, frame = [], self.get_input("frame")
        for x, y, z, yaw_deg in self.get_input("waypoints"):
            p, yaw = self._to_nav([x, y, z], yaw_deg, frame)
            p[2] = z
            out.append((p, yaw))
        return out

    def positions(self) -> list[np.ndarray]:
        return [p for p, _ in self._placed()]

    def waypoints(self) -> list[Waypoint]:
        """The path's waypoints, in turn."""
        yaw_mode = YawMode(self.get_input("yaw_mode"))
        return [self._waypoint(p, yaw, yaw_mode) for p, yaw in self._placed()]


@register
class HoldPosition(ActionNode):
    """Hold the estimated pose for duration_s, then succeed."""

    SERVICES = ("guidance",)

    PORTS = (input_port("duration_s", Float(min=0.0), unit="s", description="how long to hold"),)

    def on_start(self) -> Status:
        """Command the hold and start the timer; duration_s 0 succeeds in this tick."""
        self._started = self.context.clock.now()
        self.context.guidance.hold()
        return self.on_running()

    def on_running(self) -> Status:
        """SUCCESS once duration_s has passed on the executive's clock."""
        return (
            Status.SUCCESS
            if self.waited(self._started, 1000.0 * self.get_input("duration_s"))
            else Status.RUNNING
        )


@register
class BackOut(_GuidanceLeaf):
    """Reverse out along the dock axis by distance_m, nose still facing the dock (hold yaw)."""

    PORTS = (
        input_port(
            "distance_m",
            Float(min=0.1, max=20.0),
            default=2.0,
            unit="m",
            description="how far to back out",
        ),
        *_common_ports(timeout_default=60.0),
    )

    def waypoints(self) -> list[Waypoint]:
        """A point distance_m out along the told dock axis from the estimated position, at the same
        depth, the nose still facing the dock."""
        dock = self.context.dock
        est = self.estimate()
        target = est.position + self.get_input("distance_m") * dock.c_d_n[:, 0] * np.array(
            [1.0, 1.0, 0.0]
        )
        return [self._waypoint(target, dock.docked_heading, YawMode.HOLD_YAW)]


@register
class Surface(_GuidanceLeaf):
    """Rise to the surface where the vehicle is, holding its heading; succeed near the surface."""

    PORTS = (
        input_port(
            "depth_m",
            Float(min=0.0, max=5.0),
            default=0.3,
            unit="m",
            description="counts as surfaced shallower than this",
        ),
        *_common_ports(timeout_default=120.0),
    )

    def waypoints(self) -> list[Waypoint]:
        """The point at depth 0 above the estimated position, keeping the current heading."""
        est = self.estimate()
        target = np.array([est.position[0], est.position[1], 0.0])
        return [self._waypoint(target, matrix_to_euler(est.c_b_n)[2], YawMode.HOLD_YAW)]

    def on_running(self) -> Status:
        """SUCCESS, holding, once shallower than depth_m (before the waypoint at the surface is
        reached); otherwise as any guidance leaf, with its timeout."""
        if self.estimate().position[2] < self.get_input("depth_m"):
            self.context.guidance.hold()
            return Status.SUCCESS
        return super().on_running()
