"""Motion and forward kinematics against hand-computed positions."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kitsuke.core.motion import Motion, forward_kinematics

L_HIP, L_KNEE, L_ANKLE, L_TOE = 1, 2, 3, 4
R_HIP, R_KNEE, R_ANKLE, R_TOE = 5, 6, 7, 8


def _rv(axis, deg):
    return np.asarray(axis, dtype=float) * math.radians(deg)


def test_rest_pose_positions(synth):
    m = synth.motion(synth.skeleton())
    p = m.positions_m()
    assert p.shape == (1, 9, 3)
    expected = np.array([
        [0, 0.9, 0],
        [0.1, 0.9, 0], [0.1, 0.48, 0], [0.1, 0.06, 0], [0.1, 0.01, 0.12],
        [-0.1, 0.9, 0], [-0.1, 0.48, 0], [-0.1, 0.06, 0], [-0.1, 0.01, 0.12],
    ])
    np.testing.assert_allclose(p[0], expected, atol=1e-12)


def test_fk_hand_computed_vectorised_over_frames(synth):
    sk = synth.skeleton()
    f = 4
    rv = np.zeros((f, 9, 3))
    root = np.tile([0.0, 0.9, 0.0], (f, 1))
    # frame 1: left hip flexed 90 deg forward (about -X... +X turns -Y toward +Z)
    rv[1, L_HIP] = _rv([1, 0, 0], 90)
    # frame 2: root yawed 90 deg about +Y and moved; right knee bent 90 deg
    rv[2, 0] = _rv([0, 1, 0], 90)
    root[2] = [1.0, 0.8, -2.0]
    rv[2, R_KNEE] = _rv([1, 0, 0], -90)
    # frame 3: left hip abducted 30 deg about +Z (knee swings toward +X), knee bent 60 deg
    rv[3, L_HIP] = _rv([0, 0, 1], 30)
    rv[3, L_KNEE] = _rv([1, 0, 0], -60)
    m = synth.motion(sk, rv, root)
    rot, pos = m.world_transforms()
    assert pos.shape == (f, 9, 3) and rot.shape == (f, 9, 3, 3)

    # frame 1: Rx(90) maps (0,-1,0) -> (0,0,-1)
    np.testing.assert_allclose(pos[1, L_KNEE], [0.1, 0.9, -0.42], atol=1e-12)
    np.testing.assert_allclose(pos[1, L_ANKLE], [0.1, 0.9, -0.84], atol=1e-12)
    # toe offset (0,-0.05,0.12) -> (0, -0.12, -0.05)
    np.testing.assert_allclose(pos[1, L_TOE], [0.1, 0.78, -0.89], atol=1e-12)
    np.testing.assert_allclose(pos[1, R_ANKLE], [-0.1, 0.06, 0.0], atol=1e-12)

    # frame 2: Ry(90) maps (x,y,z) -> (z, y, -x)
    np.testing.assert_allclose(pos[2, 0], [1.0, 0.8, -2.0], atol=1e-12)
    np.testing.assert_allclose(pos[2, L_HIP], [1.0, 0.8, -2.1], atol=1e-12)
    np.testing.assert_allclose(pos[2, R_HIP], [1.0, 0.8, -1.9], atol=1e-12)
    np.testing.assert_allclose(pos[2, R_KNEE], [1.0, 0.38, -1.9], atol=1e-12)
    # knee Rx(-90) maps (0,-1,0) -> (0,0,1) in the hip frame, then Ry(90): (1,0,0)
    np.testing.assert_allclose(pos[2, R_ANKLE], [1.42, 0.38, -1.9], atol=1e-12)
    # toe: Rx(-90) (0,-0.05,0.12) -> (0, 0.12, 0.05); Ry(90) -> (0.05, 0.12, 0)
    np.testing.assert_allclose(pos[2, R_TOE], [1.47, 0.5, -1.9], atol=1e-12)

    # frame 3: Rz(30) maps (0,-1,0) -> (sin30, -cos30, 0)
    s, c = math.sin(math.radians(30)), math.cos(math.radians(30))
    knee = np.array([0.1 + 0.42 * s, 0.9 - 0.42 * c, 0.0])
    np.testing.assert_allclose(pos[3, L_KNEE], knee, atol=1e-12)
    # shank: Rx(-60) (0,-1,0) -> (0, -cos60, sin60), then Rz(30)
    shank_local = np.array([0.0, -0.5, math.sin(math.radians(60))]) * 0.42
    rz = Rotation.from_rotvec(_rv([0, 0, 1], 30)).as_matrix()
    np.testing.assert_allclose(pos[3, L_ANKLE], knee + rz @ shank_local, atol=1e-12)
    np.testing.assert_allclose(rot[3, L_ANKLE], rz @ Rotation.from_rotvec(_rv([1, 0, 0], -60)).as_matrix(), atol=1e-12)

    # frame 0 is the rest pose: untouched by the other frames
    np.testing.assert_allclose(pos[0], synth.motion(sk).positions_m()[0], atol=1e-12)


def test_fk_batch_equals_frame_by_frame(synth):
    sk = synth.skeleton()
    rng = np.random.default_rng(3)
    f = 25
    rv = rng.normal(scale=0.8, size=(f, 9, 3))
    root = rng.normal(size=(f, 3))
    m = synth.motion(sk, rv, root)
    rot, pos = m.world_transforms()
    for i in range(f):
        r1, p1 = forward_kinematics(sk.parents, m.local_rotations[i : i + 1], m.local_translations_m[i : i + 1])
        np.testing.assert_allclose(pos[i], p1[0], atol=1e-12)
        np.testing.assert_allclose(rot[i], r1[0], atol=1e-12)
    # rigid bones: every joint stays at its offset length from its parent
    for j in range(1, 9):
        d = np.linalg.norm(pos[:, j] - pos[:, sk.parents[j]], axis=1)
        np.testing.assert_allclose(d, np.linalg.norm(sk.offsets_m[j]), atol=1e-12)
    # world rotations stay orthonormal
    np.testing.assert_allclose(rot @ np.swapaxes(rot, -1, -2), np.broadcast_to(np.eye(3), rot.shape), atol=1e-12)


def test_motion_properties_and_with_rotations(synth):
    sk = synth.skeleton()
    m = synth.motion(sk, n_frames=5, frame_time_s=0.025)
    assert m.n_frames == 5
    assert m.fps == pytest.approx(40.0)
    rv = np.zeros((5, 9, 3))
    rv[:, L_HIP] = _rv([1, 0, 0], 90)
    new = m.with_rotations(Rotation.from_rotvec(rv.reshape(-1, 3)).as_matrix().reshape(5, 9, 3, 3))
    assert new.local_translations_m is m.local_translations_m
    np.testing.assert_allclose(new.positions_m()[:, L_KNEE], np.tile([0.1, 0.9, -0.42], (5, 1)), atol=1e-12)
    np.testing.assert_allclose(m.positions_m()[:, L_KNEE], np.tile([0.1, 0.48, 0.0], (5, 1)), atol=1e-12)


def test_motion_validation(synth):
    sk = synth.skeleton()
    good = synth.motion(sk, n_frames=2)
    with pytest.raises(ValueError, match="local_rotations"):
        Motion(sk, np.zeros((2, 8, 3, 3)), good.local_translations_m, 0.1)
    with pytest.raises(ValueError, match="local_translations_m"):
        Motion(sk, good.local_rotations, np.zeros((3, 9, 3)), 0.1)
    for bad in (0.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="frame_time_s"):
            Motion(sk, good.local_rotations, good.local_translations_m, bad)
