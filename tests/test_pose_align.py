"""Placing the skeleton in camera space, and the camera rig (tilt, height) from standing frames."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kitsuke.pose.align import SOLE_ABOVE_FLOOR_M, CameraRig, solve_translation_m
from kitsuke.render.camera import Intrinsics

K = Intrinsics.from_fov(640, 480, np.radians(55.0))


def _body(rng, n=19):
    """(n, 3) points of a person-sized cloud around the hips, camera axes."""
    return rng.normal(0.0, [0.2, 0.5, 0.1], size=(n, 3))


def _pixels(q: np.ndarray) -> np.ndarray:
    """(N, 2) K's pinhole projection of (N, 3) camera-frame points, those behind it too (the
    equations ``solve_translation_m`` solves hold there; ``Camera.project`` gives them NaN)."""
    return np.stack([K.fx_px * q[:, 0] / q[:, 2] + K.cx_px, K.fy_px * q[:, 1] / q[:, 2] + K.cy_px], 1)


def test_translation_recovered_exactly_from_projected_points():
    rng = np.random.default_rng(1)
    p = _body(rng)
    t_true = np.array([0.3, -0.2, 2.7])
    q = p + t_true
    uv = _pixels(q)
    np.testing.assert_allclose(solve_translation_m(p, uv, K), t_true, atol=1e-9)


def test_zero_weight_ignores_an_outlier():
    rng = np.random.default_rng(2)
    p = _body(rng)
    t_true = np.array([-0.4, 0.1, 3.2])
    q = p + t_true
    uv = _pixels(q)
    uv[3] += 150.0
    w = np.ones(len(p))
    assert np.abs(solve_translation_m(p, uv, K, w) - t_true).max() > 0.01
    w[3] = 0.0
    np.testing.assert_allclose(solve_translation_m(p, uv, K, w), t_true, atol=1e-9)


def test_too_few_points_or_behind_the_camera_is_an_error():
    with pytest.raises(ValueError, match="at least two"):
        solve_translation_m(np.zeros((3, 3)), np.full((3, 2), np.nan), K)
    p = np.array([[0.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.2, 0.0, 0.0]])
    # pixels of points behind the camera (z = -2): the mirrored solution is refused
    q = p + [0.0, 0.0, -2.0]
    uv = _pixels(q)
    with pytest.raises(ValueError, match="behind the camera"):
        solve_translation_m(p - [0.0, 0.0, 4.0], uv, K)


def test_world_and_render_camera_agree():
    """A world point seen by the rig's render camera lands where the camera frame put it."""
    rig = CameraRig(K, Rotation.from_euler("x", 8.0, degrees=True), 1.2)
    rng = np.random.default_rng(3)
    cam_pts = _body(rng) + [0.0, 0.0, 2.5]
    world = rig.to_world(cam_pts)
    np.testing.assert_allclose(rig.camera().to_camera(world), cam_pts, atol=1e-12)
    # Y up: a point lower in the image (larger camera y) is lower in the world
    lower = rig.to_world(np.array([[0.0, 0.5, 2.5], [0.0, -0.5, 2.5]]))
    assert lower[0, 1] < lower[1, 1]


def _standing_frames(truth: CameraRig, toe_rise_m: float = 0.01, glitch_m: float = 0.0):
    """Ten frames of someone standing 2.5 m in front of ``truth``'s camera: (10, 2, 3) ankles'
    midpoint and neck, (10, 4, 3) heels then toes, camera frame; the toes ``toe_rise_m`` above
    the heels; frame 0's soles ``glitch_m`` under the floor (a bad landmark)."""
    to_cam = truth.camera()
    rng = np.random.default_rng(4)
    frames_j, frames_s = [], []
    for f in range(10):
        sway = rng.normal(0.0, 0.01, 3) * [1, 0, 1]
        ankles, neck = np.array([0.0, 0.08, -2.5]) + sway, np.array([0.0, 1.45, -2.5]) + sway
        soles = np.array([[0.1, SOLE_ABOVE_FLOOR_M, -2.45], [-0.1, SOLE_ABOVE_FLOOR_M, -2.45],
                          [0.1, SOLE_ABOVE_FLOOR_M + toe_rise_m, -2.3], [-0.1, SOLE_ABOVE_FLOOR_M + toe_rise_m, -2.3]])
        if f == 0:
            soles[:, 1] -= glitch_m
        frames_j.append(to_cam.to_camera(np.stack([ankles, neck])))
        frames_s.append(to_cam.to_camera(soles))
    return np.array(frames_j), np.array(frames_s)


def test_rig_from_a_standing_person_seen_by_a_tilted_camera():
    """Camera 1.1 m high pitched 12° down at someone standing 2.5 m away: tilt and height back."""
    truth = CameraRig(K, Rotation.from_euler("x", -12.0, degrees=True), 1.1)
    frames_j, frames_s = _standing_frames(truth)
    rig = CameraRig.calibrate(K, frames_j, frames_s)
    up = rig.to_world(frames_j[0])  # ankles' midpoint and neck: vertical again
    tilt_deg = np.degrees(np.arccos((up[1] - up[0])[1] / np.linalg.norm(up[1] - up[0])))
    assert tilt_deg < 0.5
    assert abs(rig.height_m - 1.1) < 0.01
    np.testing.assert_allclose(rig.to_world(frames_s[0])[:2, 1], SOLE_ABOVE_FLOOR_M, atol=0.01)
    # a photo of someone moving: no tilt taken from the legs
    level = CameraRig.calibrate(K, frames_j, frames_s, standing=False)
    assert level.level.magnitude() == 0.0


def test_one_usable_point_is_too_few_and_weights_scale_squared_residuals():
    """Two points with weight 0 and one NaN leave one: refused. With weights 0.3 and 1 the
    solution is least squares with each point's two residuals times sqrt(weight)."""
    rng = np.random.default_rng(3)
    p = _body(rng, 4)
    t_true = np.array([0.2, 0.1, 2.5])
    q = p + t_true
    uv = _pixels(q)
    with pytest.raises(ValueError, match="at least two visible landmarks"):
        solve_translation_m(p, uv, K, np.array([0.0, 0.0, 1.0, np.nan]))
    uv[0] += [40.0, -25.0]  # one point off: the weights decide how far it pulls
    w = np.array([0.3, 1.0, 1.0, 1.0])
    du, dv = uv[:, 0] - K.cx_px, uv[:, 1] - K.cy_px
    a = np.zeros((8, 3))
    a[:4, 0], a[:4, 2], a[4:, 1], a[4:, 2] = K.fx_px, -du, K.fy_px, -dv
    b = np.concatenate([du * p[:, 2] - K.fx_px * p[:, 0], dv * p[:, 2] - K.fy_px * p[:, 1]])
    s = np.sqrt(np.concatenate([w, w]))
    expect, *_ = np.linalg.lstsq(a * s[:, None], b * s, rcond=None)
    np.testing.assert_allclose(solve_translation_m(p, uv, K, w), expect, atol=1e-12)


def test_a_rolled_and_pitched_camera_is_levelled_and_a_steeper_one_is_not():
    """Rolled 8° and pitched 12° down (rotations that do not commute): the person stands upright
    again in the world. Tilted 45°, past MAX_TILT_RAD, the legs are not taken for vertical."""
    truth = CameraRig(K, Rotation.from_euler("xz", [-12.0, 8.0], degrees=True), 1.1)
    j, s = _standing_frames(truth)
    rig = CameraRig.calibrate(K, j, s)
    up = rig.to_world(j[0])
    assert np.degrees(np.arccos((up[1] - up[0])[1] / np.linalg.norm(up[1] - up[0]))) < 0.5
    assert abs(rig.height_m - 1.1) < 0.01
    steep = CameraRig(K, Rotation.from_euler("x", -45.0, degrees=True), 1.1)
    assert CameraRig.calibrate(K, *_standing_frames(steep)).level.magnitude() == 0.0


def test_the_floor_is_under_the_lowest_sole_and_one_bad_frame_does_not_move_it():
    """Toes 5 cm above the heels: the heels stand on the floor. One frame's soles 30 cm under it
    (a bad landmark) leave the median height."""
    truth = CameraRig(K, Rotation.from_euler("x", -12.0, degrees=True), 1.1)
    rig = CameraRig.calibrate(K, *_standing_frames(truth, toe_rise_m=0.05, glitch_m=0.3))
    assert abs(rig.height_m - 1.1) < 0.005


def test_a_fit_with_landmarks_behind_the_camera_is_refused():
    """The points project exactly, but one of them lies behind the camera at the solution."""
    rng = np.random.default_rng(6)
    p = _body(rng)
    p[0, 2] -= 2.6  # 10 cm behind the camera once placed 2.5 m away
    t_true = np.array([0.1, 0.0, 2.5])
    q = p + t_true
    uv = _pixels(q)
    with pytest.raises(ValueError, match="behind the camera"):
        solve_translation_m(p, uv, K)
