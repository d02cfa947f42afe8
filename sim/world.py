"""MJCF worlds: water, vehicle, and the basin (or the ice-covered lake) with its dock and tags.

Worlds are generated from the scenario (there is no hand-written XML to drift from it); the
geometry helpers live beside them (``dock.py``, ``tags.py``, ``camera.py``, ``lake.py``).
"""

from __future__ import annotations

import numpy as np
from icedock.contracts import CameraModel
from icedock.sim import dock as dock_mjcf
from icedock.sim.camera import camera_mjcf
from icedock.sim.frames import fmt_vec, ned_to_mj
from icedock.sim.lake import ice_draft, lake_mjcf
from icedock.sim.scenario import Realisation
from icedock.sim.tags import tag_asset, tag_geom
from icedock.sim.turbidity import background_asset
from icedock.sim.vehicle_body import actuators_xml, body_xml
from icedock.vehicle.params import VehicleParams

TIMESTEP = 0.002  # s: 500 Hz physics
CAMERA = "front"
WALL = 0.3  # m, thickness of floor and walls
LAKE_VIEW_EXTENT = 20.0  # m: a lake's rendering scale (fog, clipping) is the basin's


def _mujoco(
    worldbody: str,
    actuators: str,
    assets: str = "",
    visual: str = "",
    sensors: str = "",
    statistic: str = "",
) -> str:
    # MuJoCo's own fluid model is off (density 0): the Fossen terms are applied by HydroBody.
    option = (
        f'<option timestep="{TIMESTEP}" gravity="0 0 -9.81" density="0" viscosity="0" '
        'integrator="implicitfast"/>'
    )
    return f"""<mujoco model="icedock">
  <compiler angle="radian" autolimits="true"/>
  {option}
  {statistic}
  <visual>{visual}<quality shadowsize="0"/></visual>
  <asset>{assets}</asset>
  <worldbody>{worldbody}
  </worldbody>
  <actuator>
{actuators}
  </actuator>
  <sensor>{sensors}</sensor>
</mujoco>"""


def open_water(params: VehicleParams, position_ned=(0.0, 0.0, 5.0), c_b_n=np.eye(3)) -> str:
    """The vehicle alone in unbounded water (for model checks and benchmarks)."""
    return _mujoco(body_xml(params, position_ned, c_b_n), actuators_xml(params))


def _basin_geoms(length: float, width: float, depth: float) -> str:
    """Floor and four walls as boxes (real geometry for DVL beams, camera and contacts)."""
    n, e, d, t = length / 2.0, width / 2.0, depth, WALL
    top = 1.0  # walls stand 1 m above the surface
    boxes = {
        "basin_floor": ((-n - t, -e - t, d), (n + t, e + t, d + t)),
        "basin_wall_north": ((n, -e - t, -top), (n + t, e + t, d)),
        "basin_wall_south": ((-n - t, -e - t, -top), (-n, e + t, d)),
        "basin_wall_east": ((-n, e, -top), (n, e + t, d)),
        "basin_wall_west": ((-n, -e - t, -top), (n, -e, d)),
    }
    out = []
    for name, corners in boxes.items():
        lo, hi = (np.asarray(c, float) for c in corners)
        material = "floor" if name == "basin_floor" else "wall"
        out.append(
            f'<geom name="{name}" type="box" pos="{fmt_vec(ned_to_mj((lo + hi) / 2))}" '
            f'size="{fmt_vec(np.abs(hi - lo) / 2)}" material="{material}"/>'
        )
    return "\n    ".join(out)


def _hanger(dock, draft: float) -> str:
    """The post a dock under the ice hangs from: up from its support to the ice's underside."""
    x = dock_mjcf.BACK_PLATE_X - 0.5
    bottom = dock.to_nav([x, 0.0, -0.1])
    top = np.array([*bottom[:2], draft])
    return (
        f'\n    <geom name="dock_hanger" type="capsule" fromto="{fmt_vec(ned_to_mj(bottom))} '
        f'{fmt_vec(ned_to_mj(top))}" size="0.04" rgba="0.3 0.3 0.32 1"/>'
    )


def basin_world(
    world: Realisation, truth: VehicleParams, camera: CameraModel = CameraModel()
) -> str:
    """The scenario's basin, dock and true tags, with the vehicle (truth parameters) at its
    start."""
    sc = world.scenario
    b = sc.basin
    tags = world.true_tags
    assets = (
        "".join(tag_asset(i) for i in sorted({t.tag_id for t in tags}))
        + background_asset()
        + '<texture name="floor_grid" type="2d" builtin="checker" rgb1="0.55 0.55 0.5" '
        'rgb2="0.4 0.42 0.4" width="512" height="512"/>'
        + '<material name="floor" texture="floor_grid" texrepeat="10 10" texuniform="false"/>'
        + '<material name="wall" rgba="0.7 0.72 0.72 1"/>'
    )
    tag_geoms = "\n    ".join(
        tag_geom(t.tag_id, t.size, t.position, t.c_m_n, name=f"tag_{t.tag_id}") for t in tags
    )
    hull_radius = truth.diameter / 2.0
    sun = (
        '<light name="sun" directional="true" pos="0 0 10" dir="0 0.2 -1" diffuse="0.4 0.4 0.4" '
        'specular="0 0 0"/>'
    )
    if sc.lake is None:
        water = _basin_geoms(b.length, b.width, b.depth)
        extent, centre_depth = max(b.length, b.width, b.depth), b.depth / 2
    else:
        lake_assets, water = lake_mjcf(sc.lake)
        assets += lake_assets
        water += _hanger(sc.dock, ice_draft(sc.lake))
        extent, centre_depth = LAKE_VIEW_EXTENT, sc.dock.position[2]
    worldbody = f"""
    {sun}
    {water}
    {dock_mjcf.dock_body(sc.dock, hull_radius)}
    {tag_geoms}
    {body_xml(truth, world.start_position, world.start_c_b_n, extra=camera_mjcf(CAMERA, camera))}"""
    visual = (
        f'<global offwidth="{camera.width}" offheight="{camera.height}"/>'
        '<headlight ambient="0.45 0.45 0.45" diffuse="0.4 0.4 0.4" specular="0 0 0"/>'
        '<map znear="0.01" zfar="3"/>'
    )
    # a fixed extent, so fog (a multiple of it) and clipping planes do not depend on layout details
    statistic = (
        f'<statistic extent="{extent:.9g}" center="{fmt_vec(ned_to_mj([0, 0, centre_depth]))}"/>'
    )
    return _mujoco(
        worldbody, actuators_xml(truth), assets, visual, dock_mjcf.switch_sensor(), statistic
    )
