"""Canonical lower body and the body heading."""

import math
import re

import numpy as np
import pytest

from kitsuke.core.lower_body import (
    ANKLE,
    HEEL,
    HIP,
    KNEE,
    LOWER_JOINTS,
    PELVIS,
    TOE,
    LowerBody,
    floor_axes,
    heading_angle_rad,
    heading_frames,
    lower_body_from_motion,
)
from kitsuke.core.mapping import find_mapping


def test_lower_body_slots_from_synthetic_motion(synth):
    sk = synth.skeleton()
    rv = np.zeros((3, 9, 3))
    rv[1, 1] = [math.pi / 2, 0, 0]  # left hip flexed
    m = synth.motion(sk, rv)
    lb = lower_body_from_motion(m, find_mapping(sk, "s"))
    world = m.positions_m()
    assert lb.positions_m.shape == (3, 11, 3) and lb.n_frames == 3
    assert lb.frame_time_s == m.frame_time_s
    for slot, joint in [(HIP["l"], 1), (KNEE["l"], 2), (ANKLE["l"], 3), (TOE["l"], 4),
                        (HIP["r"], 5), (KNEE["r"], 6), (ANKLE["r"], 7), (TOE["r"], 8)]:
        np.testing.assert_array_equal(lb.positions_m[:, slot], world[:, joint])
    # no heel joint: the slot copies the ankle and is marked absent
    np.testing.assert_array_equal(lb.positions_m[:, HEEL["l"]], world[:, 3])
    np.testing.assert_array_equal(lb.positions_m[:, HEEL["r"]], world[:, 7])
    expected_present = [True] * 11
    expected_present[HEEL["l"]] = expected_present[HEEL["r"]] = False
    assert lb.present.tolist() == expected_present
    np.testing.assert_allclose(lb.positions_m[:, PELVIS], 0.5 * (world[:, 1] + world[:, 5]))
    np.testing.assert_allclose(lb.joint("knee_l")[1], [0.1, 0.9, -0.42], atol=1e-12)
    assert LOWER_JOINTS[KNEE["r"]] == "knee_r"


def test_lower_body_rejects_bad_shape():
    with pytest.raises(ValueError):
        LowerBody(np.zeros((4, 10, 3)), np.ones(10, bool), 0.1)


@pytest.mark.parametrize("change, said", [
    ("nan", "frame 2 is not"), ("present", "present must be (11,) bool"), ("time", "frame_time_s must be a positive number"),
])
def test_lower_body_refuses_nan_a_wrong_present_and_a_time_not_positive(change, said):
    """All three were taken: NaN went into the corrector as "cannot convert float NaN to integer"."""
    positions, present, dt = np.zeros((4, 11, 3)), np.ones(11, bool), 0.1
    if change == "nan":
        positions[2, 3, 1] = np.nan
    elif change == "present":
        present = np.ones(5, bool)
    else:
        dt = -1.0
    with pytest.raises(ValueError, match=re.escape(said)):
        LowerBody(positions, present, dt)


def _hips(lat_xz: np.ndarray) -> np.ndarray:
    """Positions with the left hip at +lat/2 and the right at -lat/2 (per frame)."""
    f = len(lat_xz)
    p = np.zeros((f, 11, 3))
    p[:, HIP["l"], 0], p[:, HIP["l"], 2] = 0.5 * lat_xz[:, 0], 0.5 * lat_xz[:, 1]
    p[:, HIP["r"], 0], p[:, HIP["r"], 2] = -0.5 * lat_xz[:, 0], -0.5 * lat_xz[:, 1]
    p[:, :, 1] = 0.9
    return p


def test_heading_synthetic_rest_pose_faces_plus_z(synth):
    sk = synth.skeleton()
    lb = lower_body_from_motion(synth.motion(sk), find_mapping(sk, "s"))
    lat, fwd = heading_frames(lb.positions_m)
    np.testing.assert_allclose(lat, [[1, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(fwd, [[0, 0, 1]], atol=1e-12)
    assert heading_angle_rad(lb.positions_m)[0] == pytest.approx(0.0)


def test_heading_rotating_body_and_tilted_pelvis():
    ang = np.linspace(0, 2 * math.pi, 17)
    lat_xz = 0.2 * np.stack([np.cos(ang), -np.sin(ang)], axis=1)
    p = _hips(lat_xz)
    p[:, HIP["l"], 1] += 0.05  # a raised hip: Y is dropped before normalising
    lat, fwd = heading_frames(p)
    np.testing.assert_allclose(lat[:, [0, 2]], lat_xz / 0.2, atol=1e-12)
    assert np.all(lat[:, 1] == 0) and np.all(fwd[:, 1] == 0)
    np.testing.assert_allclose(fwd, np.cross(lat, [0.0, 1.0, 0.0]), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(fwd, axis=1), 1.0, atol=1e-12)
    # forward azimuth atan2(fx, fz): lateral (cos a, -sin a) -> forward (sin a, cos a)
    h = heading_angle_rad(p)
    np.testing.assert_allclose(np.angle(np.exp(1j * (h - ang))), 0.0, atol=1e-12)


def test_degenerate_hips_keep_previous_heading():
    lat_xz = np.array([[0.2, 0.0], [0.0, 0.2], [0.0, 0.0], [1e-6, -1e-6], [-0.2, 0.0], [0.0, 0.0]])
    p = _hips(lat_xz)
    p[2, HIP["l"], 1] = 1.2  # one hip straight above the other: the pelvis on its side
    lat, fwd = heading_frames(p)
    np.testing.assert_allclose(lat[:, [0, 2]], [[1, 0], [0, 1], [0, 1], [0, 1], [-1, 0], [-1, 0]], atol=1e-12)
    np.testing.assert_allclose(fwd[2], [-1, 0, 0], atol=1e-12)


def test_degenerate_hips_before_any_defined_frame_use_plus_x():
    lat_xz = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, -0.3]])
    lat, fwd = heading_frames(_hips(lat_xz))
    np.testing.assert_allclose(lat, [[1, 0, 0], [1, 0, 0], [0, 0, -1]], atol=1e-12)
    np.testing.assert_allclose(fwd[0], [0, 0, 1], atol=1e-12)


def test_floor_axes_on_one_pose_and_on_a_batch():
    """The rule the render and the BVH reader share with ``heading_frames``: one pose (3,) or any
    batch (..., 3); a pelvis on its side (hips level in plan) +X and +Z, marked undefined."""
    lat, fwd, ok = floor_axes(np.array([0.1, 0.9, 0.3]), np.array([-0.1, 0.7, 0.3]))
    np.testing.assert_allclose(lat, [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(fwd, [0, 0, 1], atol=1e-12)
    assert ok.shape == () and bool(ok)
    hip_l = np.array([[[0.0, 0.9, 0.2], [0.0, 1.2, 0.0]]])  # (1, 2, 3): facing -X; on its side
    lat, fwd, ok = floor_axes(hip_l, np.array([0.0, 0.9, 0.0]))
    np.testing.assert_allclose(lat, [[[0, 0, 1], [1, 0, 0]]], atol=1e-12)
    np.testing.assert_allclose(fwd, [[[-1, 0, 0], [0, 0, 1]]], atol=1e-12)
    assert ok.tolist() == [[True, False]]
    np.testing.assert_allclose(np.cross(lat, [0.0, 1.0, 0.0]), fwd, atol=1e-12)  # forward = lateral x up


def test_min_width_threshold():
    p = _hips(np.array([[0.3, 0.0], [0.0, 0.05]]))
    lat, _ = heading_frames(p, min_width_m=0.1)
    np.testing.assert_allclose(lat[1], [1, 0, 0], atol=1e-12)
    lat, _ = heading_frames(p)
    np.testing.assert_allclose(lat[1], [0, 0, 1], atol=1e-12)


@pytest.mark.parametrize("stem", ["cmu_02_01_walk", "bandai_walk_feminine_001"])
def test_walk_heading_agrees_with_direction_of_travel(read_clip, stem):
    clip = read_clip(stem)
    lb = lower_body_from_motion(clip.motion, clip.mapping)
    _, fwd = heading_frames(lb.positions_m)
    # travel over half a second (one step), so the gait's sway averages out
    k = max(1, round(0.5 * clip.motion.fps))
    pel = lb.positions_m[:, PELVIS]
    v = pel[k:] - pel[:-k]
    v[:, 1] = 0.0
    speed = np.linalg.norm(v, axis=1) / (k * clip.motion.frame_time_s)
    assert speed.min() > 0.3, "a walk keeps moving"
    f = fwd[k:] + fwd[:-k]
    cos = np.sum(v * f, axis=1) / (np.linalg.norm(v, axis=1) * np.linalg.norm(f, axis=1))
    assert cos.mean() > 0.9
    assert np.percentile(cos, 5) > 0.8


@pytest.mark.parametrize("shape", [(4, 10, 3), (4, 11, 2), (11, 3)])
def test_positions_of_another_shape_are_refused(shape):
    from kitsuke.core.lower_body import LowerBody

    with pytest.raises(ValueError, match="positions_m must be"):
        LowerBody(np.zeros(shape), np.ones(11, dtype=bool), 0.1)


@pytest.mark.parametrize("dt", [0.0, -0.1, math.inf, math.nan])
def test_a_frame_time_must_be_a_positive_number_of_seconds(dt):
    from kitsuke.core.lower_body import LowerBody

    with pytest.raises(ValueError, match="frame_time_s must be a positive number"):
        LowerBody(np.zeros((2, 11, 3)), np.ones(11, dtype=bool), dt)
