"""The docking station in MJCF: end stop with a contact switch, receptacle tube, funnel, face panel.

Everything is built from primitives (capsules and boxes): MuJoCo collides a mesh as its convex
hull, so a hollow funnel mesh would be solid.  Coordinates are the dock frame of the contracts
(x out of the dock, z down; origin at the docking goal, where the nose tip sits when docked),
converted to the dock body's MuJoCo (FLU-like) frame in one place, :func:`_mj`.

Geom names (faults and checks find them by prefix): ``dock_stop_*`` (end-stop ring),
``dock_tube_*`` (receptacle rods and rings), ``dock_arm_*`` (funnel arms and mouth ring),
``dock_panel_*``, ``dock_back``, ``dock_support``.  The contact switch is the touch sensor
``dock_switch`` over the end stop.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from icedock.sim.frames import fmt_vec, frd_to_flu, ned_to_mj, quat_mj_from_c_b_n

if TYPE_CHECKING:  # the scenario holds the sensors, whose dock switch names SWITCH below
    from icedock.sim.scenario import Dock

# The end stop is a square frame of four rods, edges parallel to the centre tag's: the nose (a
# 0.14 m hemisphere) rests on the four edge midpoints, and the camera sees the tag, which sits
# just behind, through the frame's 0.22 m opening.  A round or octagonal ring would cut across a
# square tag's corners and keep it from decoding.
STOP_SEGMENTS = 4
STOP_ROD_RADIUS = 0.02
STOP_APOTHEM = 0.13  # m
BACK_PLATE_X = (
    -0.03
)  # m: front of the plate carrying the centre tag, 3 cm behind the resting nose tip
PANEL_HALF = 2.0  # m: half side of the square face panel carrying the ring tags
SWITCH = "dock_switch"
DOCK_BODY = "dock"  # the body of the dock's solids (and its tags)


def _mj(p_d) -> str:
    return fmt_vec(frd_to_flu(p_d))


def _capsule(name: str, a, b, radius: float, rgba: str, friction: float = 0.3) -> str:
    return (
        f'<geom name="{name}" type="capsule" fromto="{_mj(a)} {_mj(b)}" size="{radius:.9g}" '
        f'rgba="{rgba}" friction="{friction:.9g} 0.005 0.0001"/>'
    )


def _box(name: str, lo, hi, rgba: str) -> str:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre, half = (lo + hi) / 2.0, np.abs(hi - lo) / 2.0
    return (
        f'<geom name="{name}" type="box" pos="{_mj(centre)}" size="{fmt_vec(half)}" rgba="{rgba}"/>'
    )


def _ring(
    prefix: str,
    x: float,
    radius: float,
    segments: int,
    rod: float,
    rgba: str,
    friction: float = 0.3,
    phase: float = 0.0,
) -> list[str]:
    """A polygonal ring of capsules in the plane x = const, vertices at ``radius`` from
    ``phase``."""
    ang = phase + 2.0 * np.pi * np.arange(segments + 1) / segments
    pts = [np.array([x, radius * np.cos(a), radius * np.sin(a)]) for a in ang]
    return [
        _capsule(f"{prefix}{i}", pts[i], pts[i + 1], rod, rgba, friction) for i in range(segments)
    ]


def _rods(
    prefix: str,
    start: tuple[float, float],
    end: tuple[float, float],
    count: int,
    rod: float,
    rgba: str,
    *,
    friction: float = 0.3,
    offset: float = 0.0,
) -> list[str]:
    """``count`` capsules evenly around the x axis, each from (x, radius) ``start`` to ``end``
    (``offset`` in steps of 2π / count): the tube's rods (equal radii) and the funnel's arms."""
    (x0, r0), (x1, r1) = start, end
    ang = 2.0 * np.pi * (np.arange(count) + offset) / count
    geoms = []
    for i, a in enumerate(ang):
        lateral = np.array([0.0, np.cos(a), np.sin(a)])
        geoms.append(
            _capsule(
                f"{prefix}{i}",
                [x0, 0, 0] + r0 * lateral,
                [x1, 0, 0] + r1 * lateral,
                rod,
                rgba,
                friction,
            )
        )
    return geoms


def _seat_depth(inner: float, hull_radius: float) -> float:
    """How far behind a rod's axis the nose hemisphere's centre rests on it, the rod ``inner``
    from the centre sideways (sphere and rod touch at hull radius + rod radius)."""
    return float(np.sqrt((hull_radius + STOP_ROD_RADIUS) ** 2 - inner**2))


def stop_plane_x(dock: Dock, hull_radius: float) -> float:
    """x of the end-stop ring such that the resting nose tip is exactly at the docking goal."""
    return hull_radius - _seat_depth(STOP_APOTHEM, hull_radius)


def seat_shortfall(lateral, hull_radius: float) -> float:
    """How far out of the dock (m, along x) from the goal the resting nose tip sits when the
    nose hemisphere's centre is ``lateral`` (dock y, z) off the axis.  The frame's rods face
    ±y and ±z: moved towards one, the nose rests on it at apothem − max(|y|, |z|) from its
    centre, so higher up its curve than on all four at the apothem (a centred nose)."""
    inner = max(STOP_APOTHEM - float(np.max(np.abs(lateral))), 0.0)
    return _seat_depth(inner, hull_radius) - _seat_depth(STOP_APOTHEM, hull_radius)


def tube_radius(dock: Dock, hull_radius: float) -> float:
    """Radius of the tube rods' axes: hull + clearance + rod radius."""
    return hull_radius + dock.radial_clearance + dock.rod_radius


def free_radius(dock: Dock, hull_radius: float) -> float:
    """How far the hull's axis can move off the tube's axis among its rods: furthest towards
    the gap between two neighbours, where it touches both.  With the rods' axes at R, π/n
    either side of that direction, the hull's axis at d touches them when
    d² − 2 R d cos(π/n) + R² = (hull + rod)², which gives d a little beyond the clearance
    (31.3 mm for the basin's 30 mm and 12 rods)."""
    r, reach = tube_radius(dock, hull_radius), hull_radius + dock.rod_radius
    half = r * np.cos(np.pi / dock.tube_rods)
    return float(half - np.sqrt(half**2 - r**2 + reach**2))


def dock_body(dock: Dock, hull_radius: float, tag_geoms: str = "") -> str:
    """The dock's static ``<body>`` with its geoms, the switch site, and ``tag_geoms`` (in the
    dock frame)."""
    metal, frame, panel = "0.6 0.6 0.62 1", "0.3 0.3 0.32 1", "0.85 0.85 0.85 1"
    x_stop = stop_plane_x(dock, hull_radius)
    r_tube = tube_radius(dock, hull_radius)
    x_tube_end = dock.tube_length
    x_mouth = dock.tube_length + dock.funnel_length
    r_mouth = dock.entrance_diameter / 2.0
    vertex_radius = STOP_APOTHEM / np.cos(np.pi / STOP_SEGMENTS)
    # light grey: seen around the centre tag, the frame continues its white quiet zone
    geoms = _ring(
        "dock_stop_",
        x_stop,
        vertex_radius,
        STOP_SEGMENTS,
        STOP_ROD_RADIUS,
        "0.9 0.9 0.9 1",
        phase=np.pi / 4,
    )
    geoms += _rods(
        "dock_tube_rod",
        (x_stop, r_tube),
        (x_tube_end, r_tube),
        dock.tube_rods,
        dock.rod_radius,
        metal,
    )
    geoms += _ring("dock_tube_ring_back", x_stop, r_tube, dock.tube_rods, dock.rod_radius, metal)
    geoms += _ring(
        "dock_tube_ring_front", x_tube_end, r_tube, dock.tube_rods, dock.rod_radius, metal
    )
    geoms += _rods(
        "dock_arm_",
        (x_tube_end, r_tube),
        (x_mouth, r_mouth),
        dock.arms,
        dock.arm_radius,
        metal,
        friction=dock.arm_friction,
        offset=0.5,
    )
    geoms += _ring(
        "dock_arm_mouth", x_mouth, r_mouth, dock.arms, dock.arm_radius, metal, dock.arm_friction
    )
    # face panel with a square opening around the mouth, just behind the mouth ring
    h, o, t = PANEL_HALF, r_mouth + 0.06, 0.02
    xp = x_mouth - dock.arm_radius
    geoms += [
        _box("dock_panel_top", [xp - t, -h, -h], [xp, h, -o], panel),
        _box("dock_panel_bottom", [xp - t, -h, o], [xp, h, h], panel),
        _box("dock_panel_port", [xp - t, -h, -o], [xp, -o, o], panel),
        _box("dock_panel_starboard", [xp - t, o, -o], [xp, h, o], panel),
        _box("dock_back", [BACK_PLATE_X - 0.02, -0.3, -0.3], [BACK_PLATE_X, 0.3, 0.3], panel),
        _box(
            "dock_support",
            [BACK_PLATE_X - 0.99, -0.1, -0.1],
            [BACK_PLATE_X - 0.02, 0.1, 0.1],
            frame,
        ),
    ]
    # group 4: sites of that group are hidden in renders by default
    switch_site = (
        f'<site name="{SWITCH}" type="box" group="4" pos="{_mj([x_stop, 0, 0])}" '
        'size="0.06 0.16 0.16" rgba="0 1 0 0.2"/>'
    )
    body = "\n      ".join(geoms)
    pose = (
        f'pos="{fmt_vec(ned_to_mj(dock.position))}" '
        f'quat="{fmt_vec(quat_mj_from_c_b_n(dock.c_d_n))}"'
    )
    return f"""
  <body name="{DOCK_BODY}" {pose}>
      {body}
      {switch_site}
      {tag_geoms}
  </body>"""


def switch_sensor() -> str:
    """The end-stop switch's ``<touch>`` sensor (for ``<sensor>``): it sums the contact normal
    forces, N, over the switch site."""
    return f'<touch name="{SWITCH}" site="{SWITCH}"/>'
