"""The shared contracts: frame conversions round-trip, the camera projects as OpenCV does."""

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from icedock.contracts import (
    C_B_C,
    CameraModel,
    euler_to_matrix,
    matrix_to_euler,
    rotvec_to_matrix,
    tag_corners,
    wrap_angle,
)
from icedock.sim import frames
from scipy.spatial.transform import Rotation

angles = st.tuples(
    st.floats(-np.pi + 1e-3, np.pi - 1e-3),
    st.floats(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3),
    st.floats(-np.pi + 1e-3, np.pi - 1e-3),
)


@given(angles)
def test_euler_round_trip(rpy):
    c = euler_to_matrix(*rpy)
    np.testing.assert_allclose(c @ c.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(wrap_angle(matrix_to_euler(c) - np.array(rpy)), 0.0, atol=1e-9)


@given(angles)
def test_euler_formulas_match_scipy(rpy):
    roll, pitch, yaw = rpy
    np.testing.assert_allclose(
        euler_to_matrix(*rpy),
        Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix(),
        atol=1e-12,
    )


@given(st.tuples(*[st.floats(-3.0, 3.0)] * 3))
def test_rotation_vectors_match_scipy(v):
    np.testing.assert_allclose(
        rotvec_to_matrix(np.array(v)), Rotation.from_rotvec(v).as_matrix(), atol=1e-12
    )


def test_a_turned_camera_mounting_turns_what_it_sees():
    # turned 1° to starboard (about body z), a point dead ahead appears 1° to the left
    turned = CameraModel(mount_rotvec_b=(0.0, 0.0, np.deg2rad(1.0)))
    p_c = turned.c_b_c @ np.array([10.0, 0.0, 0.0])
    assert np.rad2deg(np.arctan2(p_c[0], p_c[2])) == pytest.approx(-1.0, abs=1e-9)
    np.testing.assert_array_equal(CameraModel().c_b_c, C_B_C)


def test_euler_convention_is_fossen_zyx():
    # yaw 90°: body x (forward) points east; pitch +30°: nose up, so forward has −z (up) in NED
    np.testing.assert_allclose(euler_to_matrix(0, 0, np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(
        euler_to_matrix(0, np.deg2rad(30), 0) @ [1, 0, 0], [np.cos(np.pi / 6), 0, -0.5], atol=1e-12
    )
    # roll +90°: starboard (body y) points down
    np.testing.assert_allclose(euler_to_matrix(np.pi / 2, 0, 0) @ [0, 1, 0], [0, 0, 1], atol=1e-12)


@given(angles, st.tuples(*[st.floats(-50, 50)] * 3))
def test_mujoco_frames_round_trip(rpy, p):
    c = euler_to_matrix(*rpy)
    np.testing.assert_allclose(frames.mj_to_ned(frames.ned_to_mj(p)), p, atol=1e-12)
    np.testing.assert_allclose(
        frames.c_b_n_from_quat_mj(frames.quat_mj_from_c_b_n(c)), c, atol=1e-9
    )
    # a body-fixed vector maps the same way through either frame pair
    v_frd = np.array([0.3, -1.2, 0.7])
    r_mj = frames.mj_from_c_b_n(c)
    np.testing.assert_allclose(
        frames.mj_to_ned(r_mj @ frames.frd_to_flu(v_frd)), c @ v_frd, atol=1e-12
    )


def test_mujoco_world_is_north_west_up():
    np.testing.assert_allclose(frames.ned_to_mj([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])
    # MuJoCo quaternion order is (w, x, y, z): identity attitude in NED is identity in MuJoCo too
    np.testing.assert_allclose(frames.quat_mj_from_c_b_n(np.eye(3)), [1, 0, 0, 0], atol=1e-12)


def test_camera_extrinsic_looks_forward():
    # the optical axis (camera z) is body forward; image right is starboard, image down is down
    np.testing.assert_allclose(C_B_C @ [1, 0, 0], [0, 0, 1])
    np.testing.assert_allclose(C_B_C @ [0, 1, 0], [1, 0, 0])
    np.testing.assert_allclose(C_B_C @ [0, 0, 1], [0, 1, 0])


def test_point_ahead_projects_to_principal_point():
    cam = CameraModel.from_fov(640, 480, 60.0)
    np.testing.assert_allclose(cam.project(C_B_C @ np.array([5.0, 0.0, 0.0])), [[cam.cx, cam.cy]])
    assert cam.fx == pytest.approx(320.0 / np.tan(np.deg2rad(30.0)))


@given(st.floats(-0.5, 0.5), st.floats(-0.4, 0.4), st.floats(0.5, 20.0))
@settings(max_examples=50)
def test_projection_matches_opencv_and_bearings_invert_it(x, y, z):
    cam = CameraModel.from_fov(640, 480, 60.0)
    p_c = np.array([[x * z, y * z, z]])
    ours = cam.project(p_c)
    theirs, _ = cv2.projectPoints(p_c, np.zeros(3), np.zeros(3), cam.matrix, np.zeros(5))
    np.testing.assert_allclose(ours, theirs.reshape(-1, 2), atol=1e-9)
    np.testing.assert_allclose(cam.bearings(ours), p_c / np.linalg.norm(p_c), atol=1e-12)


def test_tag_corner_order_matches_opencv_square_convention():
    # OpenCV's SOLVEPNP_IPPE_SQUARE object points:
    # (-s/2, s/2), (s/2, s/2), (s/2, -s/2), (-s/2, -s/2)
    s = 0.6
    corners = tag_corners(s)
    np.testing.assert_allclose(
        corners[:, :2], [[-s / 2, s / 2], [s / 2, s / 2], [s / 2, -s / 2], [-s / 2, -s / 2]]
    )
    # seen by a camera facing the tag (tag z towards the camera), they run clockwise in the image
    c_m_c = Rotation.from_euler(
        "x", np.pi
    ).as_matrix()  # tag y up ↔ image y down, tag z ↔ −camera z
    pix = CameraModel().project((c_m_c @ corners.T).T + [0.0, 0.0, 4.0])
    assert (
        pix[0, 0] < pix[1, 0] and pix[0, 1] < pix[3, 1]
    )  # top-left is left of top-right, above bottom-left
    signed_area = 0.5 * np.sum(
        pix[:, 0] * np.roll(pix[:, 1], -1) - np.roll(pix[:, 0], -1) * pix[:, 1]
    )
    assert signed_area > 0  # clockwise on screen (image y down)
