"""Tags, rendered camera and turbidity, each in a small standalone MuJoCo scene (sim.camera_rig).

Tolerances come from the optics, not from the runs:
* corners: the detector's RMS error must stay below 0.5 px, the common bearing assumption for
  sub-pixel detectors, and its mean shift below 0.2 px; the *inward* pull along each corner's
  diagonal (which a mean over the four corners cancels, and which does not average out over
  frames) must be the detector model's b(s) within 0.1 px — the estimator undoes it;
* principal point: a half-pixel convention error (OpenCV's (W−1)/2 vs MuJoCo's W/2) is 0.5 px;
  the check must resolve a tenth of that;
* fog: 8-bit images quantise each of the black and white levels to ±½ of 1/255, so a measured
  contrast ratio can differ from the model by 2/255 (two steps over a 255-level difference).
"""

import os
import tempfile

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2
import mujoco
import numpy as np
import pytest
from icedock.contracts import C_B_C, CameraModel, DetectorModel, outward, quad_size
from icedock.sim import camera_rig as rig
from icedock.sim.camera import RenderedCamera, camera_mjcf, check_renderable
from icedock.sim.frames import fmt_vec, mj_camera_from_opencv, mj_to_ned, ned_to_mj
from icedock.sim.tags import (
    CENTRE_TAG_SIZE,
    DICTIONARY,
    PIXELS_PER_MODULE,
    QUIET_MODULES,
    RING_TAG_SIZE,
    tag_image,
    tag_texture_path,
)
from icedock.sim.turbidity import CONTRAST_THRESHOLD, apply_visibility, contrast, fog_for_visibility

CAMERA = CameraModel()


def make_camera(tags, extra_geoms="", visibility=None, camera=CAMERA):
    model = mujoco.MjModel.from_xml_string(rig.rig_mjcf(tags, camera, extra_geoms=extra_geoms))
    return (
        model,
        mujoco.MjData(model),
        RenderedCamera(model, rig.CAMERA_NAME, camera, visibility=visibility),
    )


def view(model, data, cam, tag, distance, yaw_deg=0.0, roll_deg=0.0, aim_offset=(0.0, 0.0)):
    """Camera ``distance`` from the tag centre, ``yaw_deg`` off its normal, aimed near it."""
    a = np.deg2rad(yaw_deg)
    camera_n = tag.position + distance * np.array([-np.cos(a), np.sin(a), 0.0])
    target_n = tag.position + np.array([0.0, *aim_offset])
    p_b, c_b_n = rig.look_at(camera_n, target_n, np.deg2rad(roll_deg), cam.camera)
    rig.place(model, data, p_b, c_b_n)
    return p_b, c_b_n, cam.detect(cam.render(data))


def ids(observations):
    return sorted(o.tag_id for o in observations)


# --------------------------------------------------------------------------- tags
def test_textures_go_to_the_users_cache_and_never_into_the_package(tmp_path, monkeypatch):
    """An installed package may be read-only (an audit's run failed writing into
    site-packages): the textures go to the user's cache, or the temporary folder when that
    cannot be written."""
    monkeypatch.delenv("ICEDOCK_BUILD_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    path = tag_texture_path(3)
    assert path.parent == tmp_path / "cache" / "icedock" / "tags"
    blocked = tmp_path / "a_file"
    blocked.write_text("")  # a folder below a file cannot be made, even by root
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocked))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    path = tag_texture_path(3)
    assert path.parent == tmp_path / "tmp" / "icedock" / "tags"
    np.testing.assert_array_equal(cv2.imread(str(path), cv2.IMREAD_GRAYSCALE), tag_image(3))


def test_texture_decodes_and_has_its_quiet_zone(tmp_path):
    image = cv2.imread(str(tag_texture_path(42, tmp_path)), cv2.IMREAD_GRAYSCALE)
    np.testing.assert_array_equal(image, tag_image(42))
    q = QUIET_MODULES * PIXELS_PER_MODULE
    inner = np.zeros(image.shape, bool)
    inner[q:-q, q:-q] = True
    assert (image[~inner] == 255).all()  # quiet zone white
    assert (image[q, q:-q] == 0).all() and (
        image[q:-q, -q - 1] == 0
    ).all()  # black border inside it
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(DICTIONARY))
    _, found, _ = detector.detectMarkers(image)
    assert found.ravel().tolist() == [42]


def test_rendered_tag_at_3m_decodes_with_corners_in_contract_order():
    """(a) Head-on the first corner is the viewer's top-left; rolled, the order follows the tag."""
    tag = rig.wall_tag(7, CENTRE_TAG_SIZE)
    model, data, cam = make_camera([tag])
    for roll in (0.0, 90.0, -140.0):
        p_b, c_b_n, seen = view(model, data, cam, tag, 3.0, roll_deg=roll)
        assert ids(seen) == [7]
        # a mirrored or rotated corner order would be off by the tag's side, ~55 px here
        np.testing.assert_allclose(seen[0].pixels, rig.true_pixels(tag, p_b, c_b_n), atol=1.0)
        np.testing.assert_allclose(np.linalg.norm(seen[0].bearings, axis=1), 1.0)
    _, _, seen = view(model, data, cam, tag, 3.0)
    tl, tr, br, bl = seen[0].pixels
    assert tl[0] < tr[0] and bl[0] < br[0] and tl[1] < bl[1] and tr[1] < br[1]


# --------------------------------------------------------------------------- camera
def test_camera_pose_in_mujoco_matches_the_contracts():
    model, data, cam = make_camera([])
    p_b, c_b_n = rig.look_at([1.0, 2.0, 3.0], [5.0, -1.0, 4.0], roll=0.3)
    rig.place(model, data, p_b, c_b_n)
    np.testing.assert_allclose(
        mj_to_ned(data.cam_xpos[0]), p_b + c_b_n @ np.array(CAMERA.position_b), atol=1e-9
    )
    c_c_n = c_b_n @ C_B_C.T
    np.testing.assert_allclose(
        data.cam_xmat[0].reshape(3, 3), mj_camera_from_opencv(c_c_n), atol=1e-9
    )
    assert model.cam_fovy[0] == pytest.approx(np.rad2deg(CAMERA.vfov))


def test_point_straight_ahead_projects_to_the_principal_point():
    """(b) The centroid of a sphere on the optical axis is (cx, cy) = ((W−1)/2, (H−1)/2)."""
    sphere = '<geom type="sphere" size="0.05" pos="0 0 0" rgba="1 1 1 1" name="dot"/>'
    model, data, cam = make_camera([], extra_geoms=sphere)
    p_b, c_b_n = rig.look_at([0.0, 0.0, rig.DEPTH], [1.0, 0.0, rig.DEPTH])
    rig.place(model, data, p_b, c_b_n)
    axis_n = p_b + c_b_n @ np.array(CAMERA.position_b) + c_b_n @ np.array([3.0, 0.0, 0.0])
    model.geom_pos[model.geom("dot").id] = ned_to_mj(axis_n)
    mujoco.mj_forward(model, data)
    gray = cv2.cvtColor(cam.render(data), cv2.COLOR_RGB2GRAY).astype(float)
    gray[gray < 60] = 0.0  # the grey wall far behind
    v, u = np.mgrid[: gray.shape[0], : gray.shape[1]]
    centroid = np.array([(u * gray).sum(), (v * gray).sum()]) / gray.sum()
    np.testing.assert_allclose(centroid, [CAMERA.cx, CAMERA.cy], atol=0.05)


@pytest.mark.parametrize("distance", [1.0, 2.0, 3.5, 5.0])
def test_corner_reprojection_error(distance):
    """(b) Detected vs projected true corners over angles, rolls and image positions."""
    tag = rig.wall_tag(3, CENTRE_TAG_SIZE)
    model, data, cam = make_camera([tag])
    errors, pull = [], []
    for yaw, roll, aim in [
        (0, 0, (0, 0)),
        (30, 15, (0.1, -0.05)),
        (-45, -20, (-0.1, 0.08)),
        (50, 40, (0.05, 0.1)),
    ]:
        aim = tuple(distance * np.array(aim))  # moves the tag across the image
        p_b, c_b_n, seen = view(model, data, cam, tag, distance, yaw, roll, aim)
        assert ids(seen) == [3], (yaw, roll)
        true = rig.true_pixels(tag, p_b, c_b_n)
        errors.append(seen[0].pixels - true)
        pull.append(
            -np.sum(errors[-1] * outward(true), axis=1).mean()
            - DetectorModel().corner_bias(quad_size(true))
        )
    errors = np.concatenate(errors)
    assert np.sqrt(np.mean(errors**2)) <= 0.5
    assert np.abs(errors.mean(axis=0)).max() <= 0.2
    # the model is a mean over orientations: one view's pull ranges 0.04–0.2 px (least with the
    # edges on the pixel grid)
    assert abs(np.mean(pull)) <= 0.1, pull


def test_ring_tag_spans_32px_and_is_detected_at_10m():
    """(c) Ring tag: ≥ 32 px at 10 m in the default camera, detected head-on and obliquely."""
    assert CAMERA.fx * RING_TAG_SIZE / 10.0 >= 32.0
    tag = rig.wall_tag(11, RING_TAG_SIZE)
    model, data, cam = make_camera([tag])
    for yaw in (0.0, 30.0, -30.0):
        assert ids(view(model, data, cam, tag, 10.0, yaw)[2]) == [11], yaw


@pytest.mark.parametrize("distance", [0.5, 1.0, 2.0, 3.5, 5.0])
def test_centre_tag_is_detected_from_half_a_metre_to_5m(distance):
    """(c) Centre tag over the whole final approach, head-on and 20° off the dock axis."""
    tag = rig.wall_tag(0, CENTRE_TAG_SIZE)
    model, data, cam = make_camera([tag])
    for yaw in (0.0, 20.0):
        assert ids(view(model, data, cam, tag, distance, yaw)[2]) == [0], yaw


def test_unrenderable_intrinsics_are_refused():
    for bad in (CameraModel(fy=600.0), CameraModel(cx=320.0), CameraModel(dist=(0.1, 0, 0, 0, 0))):
        with pytest.raises(ValueError):
            check_renderable(bad)
        with pytest.raises(ValueError):
            camera_mjcf("c", bad)


# --------------------------------------------------------------------------- turbidity
def test_fog_mapping_reaches_threshold_at_visibility():
    fog = fog_for_visibility(6.0)
    assert contrast(fog, 0.0) == 1.0
    assert contrast(fog, 6.0) == pytest.approx(CONTRAST_THRESHOLD)
    model = mujoco.MjModel.from_xml_string(rig.rig_mjcf([]))
    apply_visibility(model, 6.0)
    assert model.vis.map.fogend * model.stat.extent == pytest.approx(fog.end, rel=1e-6)
    assert model.vis.map.fogstart == 0.0


@pytest.mark.parametrize("depth", [1.0, 3.0, 5.5])
def test_rendered_contrast_follows_the_fog_model(depth):
    """Black/white plates: (white − black) with fog over without is C(depth).

    OpenGL's fog coordinate is the eye-space depth along the optical axis, so the plates
    sit 15° off-axis at the given depth to show it is depth, not range, that counts.
    """
    visibility = 6.0
    east = depth * np.tan(np.deg2rad(15.0))
    plates = "".join(
        '<geom type="box" size="0.01 0.15 0.15" '
        f'pos="{fmt_vec(ned_to_mj([depth, east + dy, rig.DEPTH]))}" rgba="{c} {c} {c} 1"/>'
        for dy, c in ((-0.2, 1), (0.2, 0))
    )
    model = mujoco.MjModel.from_xml_string(rig.rig_mjcf([], extra_geoms=plates))
    data = mujoco.MjData(model)
    rig.place(model, data, *rig.look_at([0.0, 0.0, rig.DEPTH], [1.0, 0.0, rig.DEPTH]))
    px = np.round(
        CAMERA.project(np.array([[east - 0.2, 0.0, depth], [east + 0.2, 0.0, depth]]))
    ).astype(int)

    def white_minus_black(visibility):
        cam = RenderedCamera(model, rig.CAMERA_NAME, CAMERA, visibility=visibility)
        gray = cv2.cvtColor(cam.render(data), cv2.COLOR_RGB2GRAY).astype(float)
        cam.close()
        return gray[px[0, 1], px[0, 0]] - gray[px[1, 1], px[1, 0]]

    clear = white_minus_black(None)
    assert clear > 250
    assert white_minus_black(visibility) / clear == pytest.approx(
        contrast(fog_for_visibility(visibility), depth), abs=2 / 255
    )


def test_tag_seen_at_0_6_visibility_lost_at_1_2():
    """(d) V = 6 m, ring tag: 7.2 m is inside the clear-water detection range (10 m)."""
    visibility = 6.0
    tag = rig.wall_tag(5, RING_TAG_SIZE)
    model, data, cam = make_camera([tag])
    assert ids(view(model, data, cam, tag, 1.2 * visibility)[2]) == [5]
    cam.set_visibility(visibility)
    assert ids(view(model, data, cam, tag, 0.6 * visibility)[2]) == [5]
    assert ids(view(model, data, cam, tag, 1.2 * visibility)[2]) == []
