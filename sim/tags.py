"""AprilTag 36h11 markers for the MuJoCo world: textures made at build time, MJCF to place them.

Textures come from OpenCV's own dictionary (the detector's ground truth), never from downloaded
assets, and are cached as PNGs in the user's cache folder (never inside the installed package,
which may be read-only; nothing is committed).

Orientation (the "mirrored texture" problem).  MuJoCo maps a 2-D texture onto a box by
projecting it along the geom's z axis (object-linear texgen), so *every* face shows the
image, and only the +z face shows it un-mirrored to a viewer looking down −z.  A tag is
therefore a thin box whose geom frame **is** the tag frame ``m`` of the contracts (x right,
y up, z out of the tag towards the viewer) and whose +z face is flush with the tag's plane;
``tests/test_sim_tags_camera.py`` renders one and checks it decodes to its id with the
corners in :func:`icedock.contracts.tag_corners` order.  The other faces (−z shows a mirror
image, the rims show the white quiet zone) face the wall or are edge-on.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from icedock.sim.frames import fmt_vec, matrix_to_quat_mj, mj_from_tag, ned_to_mj

DICTIONARY = cv2.aruco.DICT_APRILTAG_36h11
BORDER_MODULES = 1  # the black border of a 36h11 tag, in modules
QUIET_MODULES = 2  # white margin around the black square; the detector needs ≥ 1
PIXELS_PER_MODULE = (
    32  # texels per module: not magnified until the 0.30 m centre tag is < 0.65 m away
)
THICKNESS = 0.002  # m, of the tag plate

# Tag sizes (black-square side) for the default camera, 640×480 px, 60° HFOV, fx = 554 px.
# The detector first misses these renders at 14–22 px (more the more oblique); design for 32.
RING_TAG_SIZE = 0.70  # m: 39 px at 10 m head-on, still ≥ 32 px at 10 m up to 34° off-axis
CENTRE_TAG_SIZE = 0.30  # m: 33 px at 5 m; at 0.5 m 333 px, inside 480 px with ±6 cm to spare


def _modules_black() -> int:
    """Modules across the black square: the data bits plus the black border on both sides."""
    return cv2.aruco.getPredefinedDictionary(DICTIONARY).markerSize + 2 * BORDER_MODULES


def texture_side(size: float) -> float:
    """Side (m) of the whole textured square, quiet zone included, for a black square ``size``."""
    return size * (_modules_black() + 2 * QUIET_MODULES) / _modules_black()


def tag_image(tag_id: int) -> np.ndarray:
    """Gray uint8 image of tag ``tag_id`` with its white quiet zone, top row first."""
    dictionary = cv2.aruco.getPredefinedDictionary(DICTIONARY)
    if not 0 <= tag_id < len(dictionary.bytesList):
        raise ValueError(f"tag id {tag_id} is not in 36h11 (0..{len(dictionary.bytesList) - 1})")
    marker = cv2.aruco.generateImageMarker(
        dictionary, tag_id, _modules_black() * PIXELS_PER_MODULE, borderBits=BORDER_MODULES
    )
    q = QUIET_MODULES * PIXELS_PER_MODULE
    return cv2.copyMakeBorder(marker, q, q, q, q, cv2.BORDER_CONSTANT, value=255)


def cache_dirs() -> list[Path]:
    """Where generated textures may go, in order: ``$ICEDOCK_BUILD_DIR/tags`` if set, else the
    user's cache (``$XDG_CACHE_HOME`` or ``~/.cache``, then ``icedock/tags``); the system's
    temporary folder last, for an account with no writable home."""
    root = os.environ.get("ICEDOCK_BUILD_DIR")
    if root:
        return [Path(root) / "tags"]
    cache = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return [Path(cache) / "icedock" / "tags", Path(tempfile.gettempdir()) / "icedock" / "tags"]


def tag_texture_path(tag_id: int, directory: Path | None = None) -> Path:
    """PNG of tag ``tag_id``, written on first use (the content depends only on the id).

    Raises OSError, naming every folder tried, when none can be written."""
    name = f"tag36h11_{tag_id:03d}_q{QUIET_MODULES}_p{PIXELS_PER_MODULE}.png"
    folders = [Path(directory)] if directory is not None else cache_dirs()
    for folder in folders:
        path = folder / name
        if path.exists():
            return path
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.png")  # atomic against parallel builders
            if not cv2.imwrite(str(tmp), tag_image(tag_id)):
                raise OSError(f"cannot write {tmp}")
            tmp.replace(path)
            return path
        except OSError:
            continue
    tried = ", ".join(str(f) for f in folders)
    raise OSError(f"cannot write the tag textures in any of {tried} (set $ICEDOCK_BUILD_DIR)")


@dataclass(frozen=True)
class TagMjcf:
    """MJCF for one tag: ``asset`` goes inside ``<asset>``, ``geom`` inside a body."""

    asset: str
    geom: str


def tag_material_name(tag_id: int) -> str:
    """Name of tag ``tag_id``'s texture and material, which all its geoms share."""
    return f"tag36h11_{tag_id}"


def tag_asset(tag_id: int, directory: Path | None = None) -> str:
    """``<texture>`` + ``<material>`` for tag ``tag_id`` (one per id, shared by its geoms).

    Matte (no specular, no reflectance) so that a light behind the camera cannot wash out the
    black modules; the lighting itself is the scene's business.
    """
    name = tag_material_name(tag_id)
    return (
        f'<texture name="{name}" type="2d" file="{tag_texture_path(tag_id, directory)}"/>'
        f'<material name="{name}" texture="{name}" texrepeat="1 1" '
        'specular="0" shininess="0" reflectance="0"/>'
    )


def tag_geom(
    tag_id: int, size: float, position: np.ndarray, c_m_p: np.ndarray, name: str | None = None
) -> str:
    """``<geom>`` of a tag with black-square side ``size`` (m), centred at ``position``.

    ``position`` (p_m) and ``c_m_p`` (C_m^p: tag frame → parent) are in the parent's icedock
    frame: NED for a tag in ``<worldbody>``, FRD-style (the dock frame d, z down) for a tag in
    a body — both map to MuJoCo by the same ``T`` (see :mod:`icedock.sim.frames`).  The plate
    lies behind the tag plane, so the textured face is exactly at ``position``.
    """
    r_mj = mj_from_tag(c_m_p)
    centre = ned_to_mj(position) - r_mj[:, 2] * THICKNESS / 2.0
    half = texture_side(size) / 2.0
    return (
        f'<geom name="{name or f"tag{tag_id}"}" type="box" '
        f'size="{fmt_vec([half, half, THICKNESS / 2.0])}" '
        f'pos="{fmt_vec(centre)}" quat="{fmt_vec(matrix_to_quat_mj(r_mj))}" '
        f'material="{tag_material_name(tag_id)}" contype="0" conaffinity="0" group="1"/>'
    )


def tag_mjcf(
    tag_id: int, size: float, position: np.ndarray, c_m_p: np.ndarray, name: str | None = None
) -> TagMjcf:
    """Both snippets for one tag; see :func:`tag_asset` and :func:`tag_geom`."""
    return TagMjcf(asset=tag_asset(tag_id), geom=tag_geom(tag_id, size, position, c_m_p, name))
