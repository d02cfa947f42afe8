"""An ice-covered lake in MJCF: a heightfield bottom and an ice sheet with one hole.

The lake replaces the basin's box when a scenario has a ``lake`` section
(``sim/scenarios/lake_under_ice.yaml``), in the spirit of the paper's Abisko field site: the
dock hangs under the ice beside the hole the vehicle was deployed through.

* **The bottom** is a MuJoCo heightfield, so the DVL's beams (``mujoco.mj_ray``) and contacts
  meet real geometry.  Its depth is the lake's mean depth plus a smooth relief (a few seeded
  plane waves, 60–250 m long, of standard deviation ``relief_m``) and a steep-walled trough,
  ``depth_m · exp(−(r/radius_m)⁴)``, deeper than the DVL's range, where bottom lock is lost
  (its beams, 25° off the vertical, would meet a Gaussian's sloping walls within range).  The
  shape is the lake's own (``terrain_seed``), not the run's: a lake is the same lake on every
  run.
* **The ice** is four boxes around the hole, from its freeboard above the water line down to
  the draft (0.9 of the thickness, floating ice): the vehicle cannot surface.  The water line
  in the hole is the NED origin's depth 0, so the pressure under the ice is hydrostatic from it
  and the pressure sensor needs nothing new.
"""

from __future__ import annotations

import numpy as np
from icedock.sim.frames import fmt_vec, ned_to_mj
from icedock.sim.scenario import Lake

ICE_DENSITY_RATIO = 0.9  # draft / thickness of floating fresh-water ice
WAVES = 6  # plane waves summed for the bottom's relief
FLAT_SPAN_M = 1e-3  # a flat bottom's heightfield range: flat to a millimetre


def grid(lake: Lake) -> tuple[np.ndarray, np.ndarray]:
    """The heightfield's sample points, north (rows) and east (columns), m."""
    (n0, n1), (e0, e1) = lake.north_m, lake.east_m
    rows = int(round((n1 - n0) / lake.cell_m)) + 1
    cols = int(round((e1 - e0) / lake.cell_m)) + 1
    return np.linspace(n0, n1, rows), np.linspace(e0, e1, cols)


def bottom_depth(lake: Lake, north: np.ndarray, east: np.ndarray) -> np.ndarray:
    """Depth of the bottom, m, at the points (north, east) (broadcast together)."""
    rng = np.random.default_rng(lake.terrain_seed)
    north, east = np.broadcast_arrays(np.asarray(north, float), np.asarray(east, float))
    relief = np.zeros(north.shape)
    for _ in range(WAVES):
        heading = rng.uniform(0.0, np.pi)
        wavelength = rng.uniform(60.0, 250.0)
        phase = rng.uniform(0.0, 2.0 * np.pi)
        along = north * np.cos(heading) + east * np.sin(heading)
        relief += np.sin(2.0 * np.pi * along / wavelength + phase)
    depth = lake.depth_m + lake.relief_m * relief / np.sqrt(WAVES / 2.0)  # relief_m: its 1σ
    t = lake.trough
    r2 = (north - t.centre[0]) ** 2 + (east - t.centre[1]) ** 2
    trough = t.depth_m * np.exp(-((r2 / t.radius_m**2) ** 2))
    return np.maximum(np.maximum(depth, trough), lake.min_depth_m)


def lake_mjcf(lake: Lake) -> tuple[str, str]:
    """(assets, geoms): the heightfield asset with the bed's and the ice's materials, and the
    bottom's geom with the ice's boxes around the hole.  MuJoCo rescales elevation data to span
    [0, 1], so it is given so (0 at the deepest point, 1 at the shallowest, scaled by their
    difference) and the geom is placed so that elevation 0 is at the deepest point's depth."""
    north, east = grid(lake)
    depth = bottom_depth(lake, north[:, None], east[None, :])
    # a flat bottom (no relief, no trough) spans nothing: MuJoCo needs an elevation range
    deepest, span = float(depth.max()), max(float(np.ptp(depth)), FLAT_SPAN_M)
    elevation = ((deepest - depth) / span).T  # rows along east, columns along north
    values = " ".join(f"{v:.6f}" for v in elevation.ravel())
    rx, ry = (north[-1] - north[0]) / 2.0, (east[-1] - east[0]) / 2.0
    assets = (
        f'<hfield name="lake_bottom" nrow="{len(east)}" ncol="{len(north)}" '
        f'size="{rx:.9g} {ry:.9g} {span:.9g} 1" elevation="{values}"/>'
        '<texture name="lake_bed" type="2d" builtin="checker" rgb1="0.42 0.40 0.32" '
        'rgb2="0.36 0.35 0.28" width="512" height="512"/>'
        '<material name="lake_bed" texture="lake_bed" texrepeat="40 40"/>'
        '<material name="ice" rgba="0.85 0.9 0.95 1"/>'
    )
    centre = ned_to_mj([(north[0] + north[-1]) / 2.0, (east[0] + east[-1]) / 2.0, deepest])
    geoms = [
        f'<geom name="lake_bottom" type="hfield" hfield="lake_bottom" pos="{fmt_vec(centre)}" '
        'material="lake_bed"/>'
    ]
    draft = ice_draft(lake)
    top = draft - lake.ice_thickness_m  # NED z of the ice's upper face (its freeboard)
    (n0, n1), (e0, e1) = lake.north_m, lake.east_m
    hn, he = lake.hole_centre
    h = lake.hole_size_m / 2.0
    pieces = {  # (north range, east range): around the hole
        "ice_south": ((n0, hn - h), (e0, e1)),
        "ice_north": ((hn + h, n1), (e0, e1)),
        "ice_west": ((hn - h, hn + h), (e0, he - h)),
        "ice_east": ((hn - h, hn + h), (he + h, e1)),
    }
    for name, ((a, b), (c, d)) in pieces.items():
        lo, hi = np.array([a, c, top]), np.array([b, d, draft])
        geoms.append(
            f'<geom name="{name}" type="box" pos="{fmt_vec(ned_to_mj((lo + hi) / 2.0))}" '
            f'size="{fmt_vec(np.abs(hi - lo) / 2.0)}" material="ice"/>'
        )
    return assets, "\n    ".join(geoms)


def ice_draft(lake: Lake) -> float:
    """Depth of the ice's underside, m."""
    return ICE_DENSITY_RATIO * lake.ice_thickness_m
