"""A small tank for the sensor tests (until the lead's basin lands): the vehicle in open water
with a floor and, optionally, a wall north of it, all plain box geoms."""

from __future__ import annotations

import numpy as np
from icedock.sim.frames import fmt_vec, ned_to_mj
from icedock.sim.simulator import Simulator
from icedock.sim.world import open_water
from icedock.vehicle.params import load_params


def box(name: str, centre_ned, half_sizes) -> str:
    return (
        f'<geom name="{name}" type="box" pos="{fmt_vec(ned_to_mj(centre_ned))}" '
        f'size="{fmt_vec(half_sizes)}" rgba=".5 .5 .5 1"/>'
    )


def tank(
    position_ned=(0.0, 0.0, 2.0),
    c_b_n=np.eye(3),
    floor_depth: float = 8.0,
    wall_north: float | None = None,
    extra_geoms: str = "",
) -> Simulator:
    """A Simulator with the vehicle at rest (nominal parameters) over a floor at ``floor_depth``."""
    geoms = extra_geoms + box("floor", (0.0, 0.0, floor_depth + 0.5), (50.0, 50.0, 0.5))
    if wall_north is not None:
        geoms += box(
            "wall_north",
            (wall_north + 0.5, 0.0, floor_depth / 2.0),
            (0.5, 50.0, floor_depth / 2.0 + 1.0),
        )
    params = load_params()
    xml = open_water(params, position_ned, c_b_n).replace(
        "</worldbody>", geoms + "\n  </worldbody>"
    )
    return Simulator(xml, params)


def noise_free(config_type, **fields):
    """A sensor configuration with ``fields`` set beyond their ranges: the σ of 0 that tests of
    a sensor's geometry need and no scenario may set (the estimator cannot weigh a sensor that
    claims no noise), so the constructor's range check is passed by."""
    config = config_type()
    for name, value in fields.items():
        object.__setattr__(config, name, value)
    return config
