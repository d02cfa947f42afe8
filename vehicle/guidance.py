"""Point-to-point line-of-sight guidance over 6-D waypoints (paper III-A, Fossen 2011 §10.3).

Each waypoint is approached along the straight line from where the vehicle was when the
waypoint became active.  A reference point ("carrot") travels along that line at the
waypoint's speed, with bounded acceleration, and stops at the waypoint; the controller tracks
it with velocity feed-forward.  Because the carrot never runs ahead of the vehicle by more than
``max_lead``, a disturbance (current, contact) does not wind the reference far away, and the
approach ends without overshoot.

Yaw modes (``contracts.YawMode``):
* FACE_PATH: head along the line of sight to the waypoint while more than ``face_radius`` away
  horizontally, then turn to the waypoint's own yaw; the carrot waits while the heading error
  exceeds ``align_before_moving`` (a hovering AUV turns on the spot rather than crabbing).
* HOLD_YAW: hold the waypoint's yaw all the way (docking: the nose must stay on the cone axis).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from icedock.config import Ranged
from icedock.contracts import Push, Waypoint, YawMode, euler_to_matrix, matrix_to_euler, wrap_angle
from icedock.vehicle.control import Reference


@dataclass(frozen=True)
class GuidanceConfig(Ranged):
    """Line-of-sight tuning: the carrot's acceleration and lead, where the heading turns to the
    waypoint's own, and how slow "reached" must be."""

    acceleration: float = field(default=0.05, metadata={"min": 0.001, "unit": "m/s^2"})  # carrot's
    max_lead: float = field(
        default=1.0, metadata={"min": 0.05, "unit": "m"}
    )  # carrot ahead of vehicle at most
    face_radius: float = field(default=1.0, metadata={"min": 0.0, "unit": "m"})
    align_before_moving_deg: float = field(
        default=20.0, metadata={"min": 0.0, "max": 180.0, "unit": "deg"}
    )
    settle_speed: float = field(
        default=0.05, metadata={"min": 0.0, "unit": "m/s"}
    )  # reached only when slower


def same_waypoint(a: Waypoint, b: Waypoint) -> bool:
    """Field-wise equality (Waypoint holds arrays, so ``==`` cannot say it)."""
    return (
        np.array_equal(a.position, b.position)
        and np.array_equal(a.attitude, b.attitude)
        and (a.yaw_mode, a.tolerance_position, a.tolerance_yaw, a.speed)
        == (b.yaw_mode, b.tolerance_position, b.tolerance_yaw, b.speed)
    )


class LineOfSight:
    """Tracks one waypoint at a time; :meth:`reference` is called at the controller's rate."""

    def __init__(self, cfg: GuidanceConfig = GuidanceConfig()):
        self.cfg = cfg
        self.waypoint: Waypoint | None = None
        self._start = np.zeros(3)
        self._s = 0.0  # carrot's arc length along the line
        self._speed = 0.0

    def set_waypoint(self, wp: Waypoint, position: np.ndarray) -> None:
        """Start tracking ``wp`` from the vehicle's current (estimated) ``position``."""
        if self.waypoint is not None and same_waypoint(wp, self.waypoint):
            return  # the same command again (trees re-send it every tick): keep the carrot
        self.waypoint = wp
        self._start = np.asarray(position, float).copy()
        self._s = 0.0
        self._speed = 0.0

    def _require_waypoint(self) -> Waypoint:
        if self.waypoint is None:
            raise RuntimeError("line-of-sight guidance has no waypoint (set_waypoint() first)")
        return self.waypoint

    def _desired_yaw(self, position: np.ndarray, yaw: float) -> float:
        wp = self._require_waypoint()
        to_wp = wp.position[:2] - position[:2]
        if wp.yaw_mode is YawMode.FACE_PATH and np.linalg.norm(to_wp) > self.cfg.face_radius:
            return float(np.arctan2(to_wp[1], to_wp[0]))
        return float(wp.attitude[2])

    def reference(self, position: np.ndarray, c_b_n: np.ndarray, dt: float) -> Reference:
        """Advance the carrot by ``dt`` and return the controller's reference for it."""
        wp = self._require_waypoint()
        yaw = matrix_to_euler(c_b_n)[2]
        yaw_d = self._desired_yaw(position, yaw)
        line = wp.position - self._start
        length = float(np.linalg.norm(line))
        unit = line / length if length > 1e-9 else np.zeros(3)
        aligned = abs(wrap_angle(yaw_d - yaw)) < np.deg2rad(self.cfg.align_before_moving_deg)
        # the carrot's speed: accelerate to cruise, brake to stop at the end, wait while turning
        remaining = length - self._s
        target = (
            min(wp.speed, np.sqrt(2.0 * self.cfg.acceleration * max(remaining, 0.0)))
            if aligned
            else 0.0
        )
        along_vehicle = float((position - self._start) @ unit)
        if self._s - along_vehicle > self.cfg.max_lead:
            target = 0.0
        step = self.cfg.acceleration * dt
        self._speed = float(np.clip(target, self._speed - step, self._speed + step))
        self._s = min(length, self._s + self._speed * dt)
        roll_d, pitch_d = wp.attitude[0], wp.attitude[1]
        return Reference(
            position=self._start + self._s * unit,
            c_ref_n=euler_to_matrix(roll_d, pitch_d, yaw_d),
            velocity_n=self._speed * unit if self._s < length else np.zeros(3),
        )

    def reached(self, position: np.ndarray, c_b_n: np.ndarray, velocity_n: np.ndarray) -> bool:
        """Within the waypoint's position and yaw tolerances and settled (on the given state)."""
        wp = self.waypoint
        if wp is None:
            return False
        yaw_err = wrap_angle(matrix_to_euler(c_b_n)[2] - wp.attitude[2])
        return bool(
            np.linalg.norm(position - wp.position) < wp.tolerance_position
            and abs(yaw_err) < wp.tolerance_yaw
            and np.linalg.norm(velocity_n) < self.cfg.settle_speed
        )


class GuidanceService:
    """What guidance leaves command: a waypoint (line of sight), a hold, or a push.

    Everything is judged on the vehicle's estimate, read through ``localization.estimate()``.
    The runtime asks :meth:`reference` for the controller's reference at its rate.
    """

    def __init__(self, localization, cfg: GuidanceConfig = GuidanceConfig()):
        self.loc = localization
        self.los = LineOfSight(cfg)
        self.active: Waypoint | None = None
        self.pushing: Push | None = None

    def go_to(self, waypoint: Waypoint) -> None:
        """Track ``waypoint`` from the estimated position (sent again, it keeps its progress)."""
        self.pushing = None
        self.active = waypoint
        self.los.set_waypoint(waypoint, self.loc.estimate().position)

    def hold(self) -> None:
        """Hold the estimated position and heading, level, as a slow HOLD_YAW waypoint."""
        est = self.loc.estimate()
        yaw = matrix_to_euler(est.c_b_n)[2]
        self.go_to(
            Waypoint(est.position.copy(), np.array([0.0, 0.0, yaw]), YawMode.HOLD_YAW, speed=0.1)
        )

    def push(self, command: Push) -> None:
        """Push along the command's axis, open loop in surge; replaces any waypoint."""
        self.pushing = command
        self.active = None

    def reached(self) -> bool:
        """Whether the active waypoint is reached, on the estimate (never while pushing)."""
        if self.pushing is not None:
            return False
        est = self.loc.estimate()
        return self.los.reached(est.position, est.c_b_n, est.c_b_n @ est.velocity_b)

    def reference(self, position: np.ndarray, c_b_n: np.ndarray, dt: float) -> Reference:
        """The controller's reference: line of sight to the waypoint, or the push's axis."""
        p = self.pushing
        if p is None:
            return self.los.reference(position, c_b_n, dt)
        along = float((position - p.origin) @ p.direction)
        target = p.origin + along * p.direction  # on the axis, where the vehicle is along it
        return Reference(
            position=target, c_ref_n=euler_to_matrix(0.0, 0.0, p.heading), surge_force=p.surge_force
        )
