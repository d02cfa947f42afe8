"""The one place that converts between MuJoCo's frames and icedock's (NED / FRD / OpenCV).

MuJoCo's world has z up.  icedock's MuJoCo world is **NWU** (x north, y west, z up) with its
origin at the navigation frame's origin, so NED → MuJoCo is a rotation of 180° about north:
``T = diag(1, -1, -1)`` (a proper rotation, T = Tᵀ = T⁻¹).  Bodies are modelled **FLU** (x
forward, y port, z up), so FRD → MuJoCo body is the same ``T``.  Hence

    p_mj = T p_ned,        C_b^n (FRD→NED) = T R_mj T,        v_b(FRD) = T v_b(FLU).

MuJoCo cameras look along their −z with +y up; an OpenCV camera looks along +z with +y
down: camera(OpenCV) = ``T`` · camera(MuJoCo) as well.

MuJoCo stores quaternions as (w, x, y, z); scipy as (x, y, z, w).  Use these helpers rather
than converting by hand anywhere else.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

T = np.diag([1.0, -1.0, -1.0])


def ned_to_mj(p_ned: npt.ArrayLike) -> np.ndarray:
    """A NED vector (or rows of them) in MuJoCo's NWU world; also MuJoCo → NED (T = T⁻¹)."""
    return np.asarray(p_ned, dtype=float) * np.array([1.0, -1.0, -1.0])


mj_to_ned = ned_to_mj  # T is its own inverse


def frd_to_flu(v: npt.ArrayLike) -> np.ndarray:
    """An FRD body vector (or rows of them) in the FLU MuJoCo body; also FLU → FRD."""
    return np.asarray(v, dtype=float) * np.array([1.0, -1.0, -1.0])


flu_to_frd = frd_to_flu


def quat_mj_to_matrix(q_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix of a MuJoCo quaternion (w, x, y, z; scipy's order is x, y, z, w)."""
    w, x, y, z = q_wxyz
    return Rotation.from_quat([x, y, z, w]).as_matrix()


def matrix_to_quat_mj(r: np.ndarray) -> np.ndarray:
    """MuJoCo quaternion (w, x, y, z) of a rotation matrix, as MJCF's ``quat`` wants it."""
    x, y, z, w = Rotation.from_matrix(r).as_quat()
    return np.array([w, x, y, z])


def c_b_n_from_mj(r_mj: np.ndarray) -> np.ndarray:
    """C_b^n (FRD body → NED) from a MuJoCo body rotation (FLU body → NWU world)."""
    return T @ r_mj @ T


def mj_from_c_b_n(c_b_n: np.ndarray) -> np.ndarray:
    """MuJoCo body rotation (FLU → NWU) from C_b^n (FRD → NED)."""
    return T @ c_b_n @ T


def quat_mj_from_c_b_n(c_b_n: np.ndarray) -> np.ndarray:
    """MuJoCo body quaternion (FLU → NWU) of C_b^n (FRD → NED), for MJCF poses and ``qpos``."""
    return matrix_to_quat_mj(mj_from_c_b_n(c_b_n))


def c_b_n_from_quat_mj(q_wxyz: np.ndarray) -> np.ndarray:
    """C_b^n (FRD → NED) of a MuJoCo body quaternion: :func:`quat_mj_from_c_b_n` inverted."""
    return c_b_n_from_mj(quat_mj_to_matrix(q_wxyz))


def mj_camera_from_opencv(c_c_n: np.ndarray) -> np.ndarray:
    """MuJoCo camera orientation in the MuJoCo world from an OpenCV camera's C_c^n.

    ``c_c_n`` maps camera (OpenCV) axes to NED; MuJoCo wants camera(MuJoCo) axes in NWU:
    R = T · C_c^n · T_cam with T_cam = diag(1, -1, -1) flipping y and z of the camera.
    """
    return T @ c_c_n @ T


def mj_from_tag(c_m_p: np.ndarray) -> np.ndarray:
    """MuJoCo geom orientation for a tag from C_m^p (tag frame → parent, NED or FRD).

    The tag frame (x right, y up, z towards the viewer) is used *as* the geom's own frame, so
    only the parent side converts: R = T · C_m^p.
    """
    return T @ c_m_p


def fmt_vec(v) -> str:
    """Format a vector for MJCF attributes."""
    return " ".join(f"{x:.9g}" for x in np.ravel(v))
