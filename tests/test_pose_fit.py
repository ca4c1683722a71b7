"""Landmarks -> a skeleton of fixed bone lengths, and its two views (lower body, keypoints)."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.core.body_pose import KP
from kitsuke.core.lower_body import ANKLE, HEEL, HIP, KNEE, PELVIS, TOE
from kitsuke.pose.fit import (
    BONES,
    CHEST_SHARE,
    J,
    SkeletonFit,
    body_keypoints,
    bone_lengths_m,
    joints_from_landmarks,
    lower_body_row,
)
from kitsuke.pose.mediapipe_pose import LM


@pytest.fixture(scope="module")
def real_landmarks(observations):
    return observations["basketball1"].camera_m


def test_joints_read_off_the_landmarks(real_landmarks):
    lm = real_landmarks
    j = joints_from_landmarks(lm)
    np.testing.assert_allclose(j[J["knee_l"]], lm[LM["knee_l"]])
    np.testing.assert_allclose(j[J["pelvis"]], 0.5 * (lm[LM["hip_l"]] + lm[LM["hip_r"]]))
    neck = 0.5 * (lm[LM["shoulder_l"]] + lm[LM["shoulder_r"]])
    np.testing.assert_allclose(j[J["neck"]], neck)
    np.testing.assert_allclose(j[J["chest"]], j[J["pelvis"]] + CHEST_SHARE * (neck - j[J["pelvis"]]))


def test_lengths_are_kept_whatever_the_landmarks_do(real_landmarks):
    """Noisy frames (bones +-3 cm): the fitted skeleton's bones never change length."""
    rng = np.random.default_rng(5)
    frames = real_landmarks + rng.normal(0.0, 0.015, size=(40, 33, 3))
    fit = SkeletonFit.calibrate(frames[:10])
    assert fit.frames == 10
    measured = bone_lengths_m(joints_from_landmarks(frames))
    assert np.ptp(measured, axis=0).max() > 0.03
    for lm in frames[10:]:
        np.testing.assert_allclose(bone_lengths_m(fit.follow(lm)), fit.lengths_m, atol=1e-12)
    # left and right equal; the median of the calibration frames
    k_l, k_r = BONES.index(("hip_l", "knee_l")), BONES.index(("hip_r", "knee_r"))
    assert fit.lengths_m[k_l] == fit.lengths_m[k_r]
    want = 0.5 * (np.median(measured[:10, k_l]) + np.median(measured[:10, k_r]))
    assert fit.lengths_m[k_l] == pytest.approx(want)
    assert 0.6 < fit.leg_length_m() < 1.1


def test_follow_points_each_bone_where_the_landmarks_do(real_landmarks):
    fit = SkeletonFit.calibrate(real_landmarks[None])
    lm = real_landmarks.copy()
    lm[LM["ankle_l"]] += [0.3, -0.2, 0.1]  # a kick
    joints, measured = fit.follow(lm), joints_from_landmarks(lm)
    a, b = J["knee_l"], J["ankle_l"]
    d_fit = (joints[b] - joints[a]) / np.linalg.norm(joints[b] - joints[a])
    d_lm = (measured[b] - measured[a]) / np.linalg.norm(measured[b] - measured[a])
    np.testing.assert_allclose(d_fit, d_lm, atol=1e-12)
    np.testing.assert_allclose(joints[J["pelvis"]], measured[J["pelvis"]])


def test_calibration_refuses_bad_frames(real_landmarks):
    with pytest.raises(ValueError, match="must be"):
        SkeletonFit.calibrate(np.zeros((0, 33, 3)))
    flat = real_landmarks.copy()
    flat[LM["knee_l"]] = flat[LM["hip_l"]]
    flat[LM["knee_r"]] = flat[LM["hip_r"]]
    with pytest.raises(ValueError, match="hip_l->knee_l"):
        SkeletonFit.calibrate(flat[None])
    nan = real_landmarks.copy()
    nan[:, :] = np.nan
    with pytest.raises(ValueError, match="without a length"):
        SkeletonFit.calibrate(nan[None])


def test_lower_body_and_keypoints_views(real_landmarks):
    joints = SkeletonFit.calibrate(real_landmarks[None]).follow(real_landmarks)
    lower = lower_body_row(joints)
    for s in "lr":
        np.testing.assert_array_equal(lower[HIP[s]], joints[J[f"hip_{s}"]])
        np.testing.assert_array_equal(lower[KNEE[s]], joints[J[f"knee_{s}"]])
        np.testing.assert_array_equal(lower[ANKLE[s]], joints[J[f"ankle_{s}"]])
        np.testing.assert_array_equal(lower[HEEL[s]], joints[J[f"heel_{s}"]])
        np.testing.assert_array_equal(lower[TOE[s]], joints[J[f"toe_{s}"]])
    np.testing.assert_array_equal(lower[PELVIS], joints[J["pelvis"]])
    kp = body_keypoints(joints)
    np.testing.assert_array_equal(kp[KP["wrist_r"]], joints[J["wrist_r"]])
    moved = lower.copy()
    moved[KNEE["r"]] += 0.1
    kp2 = body_keypoints(joints, moved)
    np.testing.assert_array_equal(kp2[KP["knee_r"]], moved[KNEE["r"]])
    np.testing.assert_array_equal(kp2[KP["shoulder_l"]], kp[KP["shoulder_l"]])
    moved[PELVIS] += 0.05  # the corrected pelvis and toes are the keypoints' too, not the skeleton's
    moved[TOE["l"]] += [0.0, 0.02, 0.03]
    kp3 = body_keypoints(joints, moved)
    np.testing.assert_array_equal(kp3[KP["pelvis"]], moved[PELVIS])
    np.testing.assert_array_equal(kp3[KP["toe_l"]], moved[TOE["l"]])


def test_a_bone_whose_landmarks_coincide_points_straight_down(real_landmarks):
    """Knee and ankle landmarks at one point: the shank hangs its calibrated length along +y
    (down in MediaPipe's camera frame)."""
    fit = SkeletonFit.calibrate(real_landmarks[None])
    lm = real_landmarks.copy()
    lm[LM["ankle_r"]] = lm[LM["knee_r"]]
    joints = fit.follow(lm)
    shank = fit.lengths_m[BONES.index(("knee_r", "ankle_r"))]
    np.testing.assert_allclose(joints[J["ankle_r"]] - joints[J["knee_r"]], [0.0, shank, 0.0], atol=1e-12)


@pytest.mark.parametrize("shape", [(2, 32, 3), (33, 3), (2, 33, 2)])
def test_calibration_refuses_landmarks_of_another_shape(shape):
    with pytest.raises(ValueError, match=r"landmarks_m must be \(F>0, 33, 3\)"):
        SkeletonFit.calibrate(np.zeros(shape))
