"""Pinhole camera: look_at, project, and the OpenGL matrices agree with each other."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kitsuke.render.camera import Camera, Intrinsics

K = Intrinsics(fx_px=500.0, fy_px=480.0, cx_px=330.0, cy_px=235.0, width_px=640, height_px=480)


def oblique_camera() -> Camera:
    return Camera.look_at(K, eye_m=[1.2, 1.6, 2.5], target_m=[0.1, 0.9, -0.2], near_m=0.1, far_m=20)


def test_look_at_puts_target_on_principal_point_and_eye_at_origin():
    cam = oblique_camera()
    np.testing.assert_allclose(cam.to_camera([[1.2, 1.6, 2.5]]), 0.0, atol=1e-12)
    np.testing.assert_allclose(cam.project([[0.1, 0.9, -0.2]]), [[330.0, 235.0]], atol=1e-9)
    np.testing.assert_allclose(cam.centre_m, [1.2, 1.6, 2.5], atol=1e-12)
    r = cam.rotation.as_matrix()
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_look_at_orientation_up_is_image_top_and_x_is_right():
    cam = Camera.look_at(K, eye_m=[0, 1, 3], target_m=[0, 1, 0])  # looking down -Z
    centre, above, right = cam.project([[0, 1, 0], [0, 1.2, 0], [0.2, 1, 0]])
    assert above[1] < centre[1] - 10 and above[0] == pytest.approx(centre[0])
    assert right[0] > centre[0] + 10 and right[1] == pytest.approx(centre[1])
    # 0.2 m at 3 m: fx * 0.2 / 3 pixels
    assert right[0] - centre[0] == pytest.approx(500 * 0.2 / 3)
    assert centre[1] - above[1] == pytest.approx(480 * 0.2 / 3)


def test_project_matches_k_r_t_and_nan_behind():
    rng = np.random.default_rng(0)
    rot = Rotation.from_rotvec([0.1, -0.3, 0.05])
    cam = Camera(K, rot, np.array([0.1, -0.2, 3.0]))
    pts = rng.uniform(-1, 1, (50, 3))
    pc = rot.as_matrix() @ pts.T + cam.translation_m[:, None]
    uv = (K.matrix @ pc)[:2] / pc[2]
    np.testing.assert_allclose(cam.project(pts), uv.T, rtol=1e-12)
    np.testing.assert_allclose(cam.depth_m(pts), pc[2], rtol=1e-12)
    behind = cam.project([[0.0, 0.0, -10.0]])  # camera z of this point is negative
    assert np.isnan(behind).all()


def _gl_pixels(cam: Camera, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixel (image convention) and window depth through the GL matrices."""
    h = np.c_[pts, np.ones(len(pts))]
    clip = (cam.projection_matrix() @ cam.view_matrix() @ h.T).T
    ndc = clip[:, :3] / clip[:, 3:]
    u = (ndc[:, 0] + 1) / 2 * cam.width_px - 0.5
    v = (1 - ndc[:, 1]) / 2 * cam.height_px - 0.5  # row 0 = top
    return np.c_[u, v], (ndc[:, 2] + 1) / 2


def test_opengl_matrices_agree_with_project_and_depth_linearises():
    cam = oblique_camera()
    rng = np.random.default_rng(1)
    pts = np.array([0.1, 0.9, -0.2]) + rng.uniform(-0.8, 0.8, (200, 3))
    uv_gl, window_depth = _gl_pixels(cam, pts)
    np.testing.assert_allclose(uv_gl, cam.project(pts), atol=1e-7)
    assert np.all((window_depth > 0) & (window_depth < 1))
    np.testing.assert_allclose(cam.linearise_depth(window_depth), cam.depth_m(pts), rtol=1e-5)
    assert cam.linearise_depth(np.array([1.0]))[0] == np.inf
    # near and far planes map to window depth 0 and 1
    np.testing.assert_allclose(cam.linearise_depth(np.array([0.0, 1 - 1e-12])), [0.1, 20.0],
                               rtol=1e-3)


def test_from_fov_and_bad_arguments():
    k = Intrinsics.from_fov(640, 480, np.radians(60))
    assert k.fy_px == pytest.approx(240 / np.tan(np.radians(30)))
    assert (k.cx_px, k.cy_px) == (319.5, 239.5)
    with pytest.raises(ValueError, match="near_m"):
        Camera(K, near_m=0.0)
    with pytest.raises(ValueError, match="parallel"):
        Camera.look_at(K, [0, 2, 0], [0, 0, 0], up=[0, 1, 0])
    with pytest.raises(ValueError, match="eye and target must differ"):  # was a division by zero, NaN
        Camera.look_at(K, [0, 1, 2], [0, 1, 2])
    for fov in (0.0, np.pi, -0.1):
        with pytest.raises(ValueError, match="fov_y_rad"):
            Intrinsics.from_fov(640, 480, fov)


def test_a_point_on_the_camera_plane_projects_to_nothing():
    """z = 0 in the camera's frame is no pixel (a division by zero gave ±inf), as behind it."""
    cam = Camera(K)
    uv = cam.project(np.array([[0.3, 0.1, 0.0], [0.3, 0.1, -1.0], [0.3, 0.1, 1.0]]))
    assert np.isnan(uv[:2]).all() and np.isfinite(uv[2]).all()
