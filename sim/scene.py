"""The static scene as the compiled MuJoCo model has it, in NED: for drawing, not for physics.

The recording draws the basin and the dock from the model the physics runs on, so what a user
sees is what the vehicle collided with, not a second description that could drift from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from icedock.sim import frames

_KINDS = {
    mujoco.mjtGeom.mjGEOM_BOX: "box",
    mujoco.mjtGeom.mjGEOM_CAPSULE: "capsule",
    mujoco.mjtGeom.mjGEOM_CYLINDER: "cylinder",
    mujoco.mjtGeom.mjGEOM_SPHERE: "sphere",
}


@dataclass(frozen=True)
class Shape:
    """One geom: ``size`` is MuJoCo's (box: half sizes; capsule, cylinder: radius, half length
    along the local z axis; sphere: radius)."""

    name: str
    body: str
    kind: str
    position: np.ndarray  # m, NED, the geom's centre
    c_g_n: np.ndarray  # geom frame → NED
    size: np.ndarray
    rgba: np.ndarray  # 0..1


def static_shapes(model: mujoco.MjModel, data: mujoco.MjData, moving_body: int) -> list[Shape]:
    """Every box, capsule, cylinder and sphere geom not on ``moving_body`` (the vehicle) or below
    it, at the pose ``data`` was forwarded to.  Tag plates are included (their names start with
    ``tag_``); callers that draw tags themselves skip them."""
    out = []
    for g in range(model.ngeom):
        body = int(model.geom_bodyid[g])
        if _descends_from(model, body, moving_body) or int(model.geom_type[g]) not in _KINDS:
            continue
        out.append(
            Shape(
                name=mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom_{g}",
                body=mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or "world",
                kind=_KINDS[int(model.geom_type[g])],
                position=frames.mj_to_ned(data.geom_xpos[g]),
                c_g_n=frames.T @ data.geom_xmat[g].reshape(3, 3),
                size=model.geom_size[g].copy(),
                rgba=_rgba(model, g),
            )
        )
    return out


def _descends_from(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = int(model.body_parentid[body])
    return False


def _rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    """The geom's colour, its material's when it has one (MuJoCo draws the material's)."""
    material = int(model.geom_matid[g])
    return (model.mat_rgba[material] if material >= 0 else model.geom_rgba[g]).copy()


@dataclass(frozen=True)
class Terrain:
    """A heightfield geom as a triangle mesh in NED (the lake's bottom), for drawing."""

    name: str
    vertices: np.ndarray  # (rows · cols, 3) m, NED
    triangles: np.ndarray  # (2 (rows − 1)(cols − 1), 3) vertex indices


def terrains(model: mujoco.MjModel, data: mujoco.MjData) -> list[Terrain]:
    """Every heightfield geom as the compiled model has it: MuJoCo's samples (rescaled to
    [0, 1]) times the elevation size, on the grid its half sizes span, placed by the geom."""
    out = []
    for g in np.flatnonzero(model.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD):
        h = int(model.geom_dataid[g])
        rows, cols = int(model.hfield_nrow[h]), int(model.hfield_ncol[h])
        rx, ry, ez, _ = model.hfield_size[h]
        adr = int(model.hfield_adr[h])
        z = model.hfield_data[adr : adr + rows * cols].reshape(rows, cols) * ez
        y, x = np.meshgrid(np.linspace(-ry, ry, rows), np.linspace(-rx, rx, cols), indexing="ij")
        local = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
        world = data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T
        k = np.arange(rows * cols).reshape(rows, cols)
        a, b, c, d = k[:-1, :-1].ravel(), k[:-1, 1:].ravel(), k[1:, 1:].ravel(), k[1:, :-1].ravel()
        out.append(
            Terrain(
                mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g)) or f"geom_{g}",
                frames.mj_to_ned(world),
                np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])]),
            )
        )
    return out
