"""Turbid water as MuJoCo fog, parameterised by the visibility distance V.

V is the range at which a black-on-white target's contrast has fallen to ``CONTRAST_THRESHOLD``
(2 %, Koschmieder's threshold).  MuJoCo's classic renderer uses OpenGL's *linear* fog: a
fragment at eye distance d keeps the fraction

    f(d) = (d_end − d) / (d_end − d_start),  clamped to [0, 1],

of its colour and takes (1 − f) of the fog colour.  Black and white parts of a tag at the same
range get the same fog share, so their difference — the target's contrast relative to its
inherent contrast — is multiplied by f:  C(d) = f(d).  Real water attenuates contrast as
C(d) = exp(−σ d) with σ = ln(1/0.02)/V from d = 0 on; a convex curve, so among linear ramps
that reach 2 % at V and never exceed the inherent contrast the one closest to it everywhere
starts at d_start = 0.  Then C(V) = 1 − V/d_end = 0.02 gives d_end = V / 0.98.

MuJoCo stores fogstart/fogend as multiples of the model extent ``stat.extent``.  Fog colours
only geometry; the background (cleared to black) must be a skybox, which at its distance
(0.7 · zfar) is entirely fog-coloured: :func:`background_asset` provides one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from icedock.sim.frames import fmt_vec

if TYPE_CHECKING:  # no run-time import: importing mujoco fixes its GL backend (MUJOCO_GL)
    import mujoco

CONTRAST_THRESHOLD = 0.02  # contrast at the visibility distance
WATER_RGB = (0.22, 0.38, 0.40)  # greenish-blue coastal/basin water, the colour the fog takes


@dataclass(frozen=True)
class Fog:
    """OpenGL linear fog in metres: full contrast up to ``start``, none from ``end`` on."""

    start: float  # m, range where the contrast starts to fall
    end: float  # m, range where the contrast reaches zero


def fog_for_visibility(visibility: float) -> Fog:
    """Linear fog with contrast 1 at zero range and ``CONTRAST_THRESHOLD`` at ``visibility``."""
    if visibility <= 0.0:
        raise ValueError(f"visibility must be > 0 m, got {visibility}")
    return Fog(start=0.0, end=visibility / (1.0 - CONTRAST_THRESHOLD))


def contrast(fog: Fog, distance: float) -> float:
    """Apparent/inherent contrast of a target at ``distance`` under ``fog`` (OpenGL linear fog)."""
    return min(1.0, max(0.0, (fog.end - distance) / (fog.end - fog.start)))


def apply_visibility(model: mujoco.MjModel, visibility: float, water_rgb=WATER_RGB) -> Fog:
    """Set a compiled model's fog for ``visibility`` (m); returns the fog in metres.

    Takes effect in renderers (OpenGL contexts) made afterwards; the render flag ``mjRND_FOG``
    switches it on (``RenderedCamera.set_visibility`` does both).
    """
    fog = fog_for_visibility(visibility)
    model.vis.map.fogstart = fog.start / model.stat.extent
    model.vis.map.fogend = fog.end / model.stat.extent
    model.vis.rgba.fog[:] = (*water_rgb, 1.0)
    model.vis.rgba.haze[:] = (*water_rgb, 1.0)  # the horizon haze over an infinite floor, if any
    return fog


def background_asset(water_rgb=WATER_RGB) -> str:
    """``<texture type="skybox">`` (inside ``<asset>``) for the fog to blend the background into."""
    rgb = fmt_vec(water_rgb)
    return (
        f'<texture name="icedock_water" type="skybox" builtin="flat" rgb1="{rgb}" rgb2="{rgb}" '
        'width="16" height="16"/>'
    )
