"""A standalone camera scene — tags on a wall, the camera on a mocap "vehicle" body placed by
NED pose — for the camera's tests, benchmark and tuning without the basin, dock or vehicle.
"""

from __future__ import annotations

import mujoco
import numpy as np
from icedock.contracts import CameraModel, TagPrior, euler_to_matrix, tag_corners
from icedock.sim.camera import camera_mjcf
from icedock.sim.frames import fmt_vec, ned_to_mj, quat_mj_from_c_b_n
from icedock.sim.tags import THICKNESS, tag_asset, tag_geom
from icedock.sim.turbidity import background_asset

CAMERA_NAME = "front"
WALL_NORTH = 12.0  # m, the wall's face, facing south (towards −north)
DEPTH = 2.0  # m, depth of the camera's line of sight to the wall centre

# A tag on the wall as seen by a viewer looking north: x right = east, y up = −down, z = −north.
C_M_N_WALL = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])


def wall_tag(tag_id: int, size: float, east: float = 0.0, depth: float = DEPTH) -> TagPrior:
    """A tag on the wall face at (``WALL_NORTH``, ``east``, ``depth``)."""
    return TagPrior(
        tag_id=tag_id, size=size, position=np.array([WALL_NORTH, east, depth]), c_m_n=C_M_N_WALL
    )


def rig_mjcf(
    tags: list[TagPrior],
    camera: CameraModel = CameraModel(),
    wall_rgb=(0.45, 0.45, 0.45),
    extra_geoms: str = "",
) -> str:
    """MJCF: a grey wall just behind the tags, the tags, the water background and the rig.

    The headlight is the only light (ambient + diffuse = 1 on a surface facing the camera, so
    white renders at 255 without clipping), specular off so that it cannot glare.
    """
    assets = "".join(tag_asset(i) for i in sorted({t.tag_id for t in tags})) + background_asset()
    geoms = "".join(
        tag_geom(t.tag_id, t.size, t.position, t.c_m_n, name=f"tag{k}") for k, t in enumerate(tags)
    )
    wall_centre = ned_to_mj([WALL_NORTH + THICKNESS + 0.001 + 0.05, 0.0, DEPTH])
    wall = (
        f'<geom name="wall" type="box" size="0.05 20 20" pos="{fmt_vec(wall_centre)}" '
        f'rgba="{fmt_vec(wall_rgb)} 1"/>'
    )
    return f"""<mujoco model="camera_rig">
  <statistic extent="10" center="{fmt_vec(ned_to_mj([WALL_NORTH / 2, 0, DEPTH]))}"/>
  <visual>
    <global offwidth="{camera.width}" offheight="{camera.height}"/>
    <headlight ambient="0.5 0.5 0.5" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
  </visual>
  <asset>{assets}</asset>
  <worldbody>
    {wall}
    {geoms}{extra_geoms}
    <body name="vehicle" mocap="true">{camera_mjcf(CAMERA_NAME, camera)}</body>
  </worldbody>
</mujoco>"""


def look_at(
    camera_n: np.ndarray,
    target_n: np.ndarray,
    roll: float = 0.0,
    camera: CameraModel = CameraModel(),
):
    """Vehicle pose (p_b^n, C_b^n) that puts the camera at ``camera_n`` looking at ``target_n``."""
    los = np.asarray(target_n, float) - np.asarray(camera_n, float)
    c_b_n = euler_to_matrix(
        roll, -np.arctan2(los[2], np.hypot(los[0], los[1])), np.arctan2(los[1], los[0])
    )
    return np.asarray(camera_n, float) - c_b_n @ np.array(camera.position_b), c_b_n


def place(model: mujoco.MjModel, data: mujoco.MjData, p_b_n: np.ndarray, c_b_n: np.ndarray) -> None:
    """Move the rig's vehicle body to the NED pose and update the kinematics."""
    data.mocap_pos[0] = ned_to_mj(p_b_n)
    data.mocap_quat[0] = quat_mj_from_c_b_n(c_b_n)
    mujoco.mj_forward(model, data)


def true_pixels(
    tag: TagPrior, p_b_n: np.ndarray, c_b_n: np.ndarray, camera: CameraModel = CameraModel()
) -> np.ndarray:
    """Where the contracts say the tag's corners project, in tag_corners() order (4, 2)."""
    corners_n = tag.position + tag_corners(tag.size) @ tag.c_m_n.T
    camera_n = p_b_n + c_b_n @ np.array(camera.position_b)
    return camera.project((corners_n - camera_n) @ c_b_n @ camera.c_b_c.T)
