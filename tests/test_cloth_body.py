"""The collision body: radii from girths, presets and scaling, capsule endpoints from keypoints."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kitsuke.cloth.body import (
    BODY_PRESETS,
    CAPSULE,
    CAPSULES,
    BodyMeasures,
    CollisionBody,
    body_measures,
    pose_leg_length_m,
)
from kitsuke.core.body_pose import KEYPOINTS, KP, BodyPose
from kitsuke.errors import KitsukeInputError

LENGTHS = ("height_m", "leg_length_m", "hip_m", "waist_m", "thigh_m", "calf_m")


def _standing() -> np.ndarray:
    """(17, 3) a person standing at the origin facing +Z, left hip at +X, metres."""
    at = {
        "pelvis": (0, 0.9, 0), "hip_l": (0.09, 0.9, 0), "hip_r": (-0.09, 0.9, 0),
        "knee_l": (0.09, 0.5, 0.01), "knee_r": (-0.09, 0.5, 0.01),
        "ankle_l": (0.09, 0.1, 0), "ankle_r": (-0.09, 0.1, 0),
        "toe_l": (0.1, 0.03, 0.12), "toe_r": (-0.1, 0.03, 0.12),
        "chest": (0, 1.2, 0), "neck": (0, 1.45, 0),
        "shoulder_l": (0.18, 1.4, 0), "shoulder_r": (-0.18, 1.4, 0),
        "elbow_l": (0.25, 1.12, 0), "elbow_r": (-0.25, 1.12, 0),
        "wrist_l": (0.3, 0.88, 0.03), "wrist_r": (-0.3, 0.88, 0.03),
    }
    return np.array([at[k] for k in KEYPOINTS], dtype=float)


def test_radii_are_girths_over_two_pi_in_capsule_order():
    m = body_measures("M")
    body = CollisionBody.from_measures(m)
    assert body.radii_m.shape == (len(CAPSULES),)
    two_pi = 2 * math.pi
    assert body.radii_m[CAPSULE["thigh_l"]] == body.radii_m[CAPSULE["thigh_r"]] == pytest.approx(0.46 / two_pi)
    assert body.radii_m[CAPSULE["shank_r"]] == pytest.approx(0.35 / two_pi)
    assert body.radii_m[CAPSULE["torso"]] == pytest.approx(0.68 / two_pi)
    # the fixed sizes are those of the 1.6 m, 0.92 m hip preset itself
    for name, r in (("pelvis", 0.105), ("foot_l", 0.035), ("upper_arm_r", 0.042), ("forearm_l", 0.033)):
        assert body.radii_m[CAPSULE[name]] == pytest.approx(r)


def test_presets_grow_from_s_to_l_and_an_unknown_one_is_refused():
    s, m, l_ = (body_measures(n) for n in "SML")
    for f in LENGTHS:
        assert getattr(s, f) < getattr(m, f) < getattr(l_, f), f
    assert [f.name for f in fields(BodyMeasures)] == ["name", *LENGTHS]
    with pytest.raises(KitsukeInputError, match="--body XL") as e:
        body_measures("XL")
    assert ", ".join(BODY_PRESETS) in str(e.value)


def test_scaling_multiplies_every_length_and_radius():
    m = body_measures("S")
    big = m.scaled(1.25)
    assert big.name == "S"
    for f in LENGTHS:
        assert getattr(big, f) == pytest.approx(1.25 * getattr(m, f))
    np.testing.assert_allclose(CollisionBody.from_measures(big).radii_m,
                               1.25 * CollisionBody.from_measures(m).radii_m, rtol=1e-12)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="scale factor must be positive"):
            m.scaled(bad)


def test_leg_length_is_the_median_over_frames_and_legs():
    kp = np.repeat(_standing()[None], 3, axis=0)
    # left thigh (0.3, -0.4, 0) = 0.5 m, shank 0.3, 0.4, 0.5 m; right 0.35 + 0.5 = 0.85 m every frame
    for f, shank in enumerate((0.3, 0.4, 0.5)):
        kp[f, KP["knee_l"]] = kp[f, KP["hip_l"]] + [0.3, -0.4, 0.0]
        kp[f, KP["ankle_l"]] = kp[f, KP["knee_l"]] + [0.0, -shank, 0.0]
        kp[f, KP["knee_r"]] = kp[f, KP["hip_r"]] + [0.0, -0.35, 0.0]
        kp[f, KP["ankle_r"]] = kp[f, KP["knee_r"]] + [0.0, 0.0, -0.5]
    pose = BodyPose(kp, np.ones(17, dtype=bool), 1 / 30)
    assert pose_leg_length_m(pose) == pytest.approx(0.85)  # median of 0.8, 0.9, 1.0, 0.85 x 3
    body = CollisionBody.for_pose(pose, "L")
    assert body.measures.leg_length_m == pytest.approx(0.85)
    assert body.measures.height_m == pytest.approx(1.70 * 0.85 / 0.86)
    assert CollisionBody.for_pose(pose, "L", scale_to_pose=False).measures == body_measures("L")


def test_endpoints_on_a_standing_pose():
    kp = _standing()
    body = CollisionBody.from_measures(body_measures("M"))
    ends = body.endpoints_m(kp)
    assert ends.shape == (len(CAPSULES), 2, 3)
    for i, (name, a, b, _) in enumerate(CAPSULES):
        if name not in ("pelvis", "torso"):  # limbs run keypoint to keypoint
            np.testing.assert_array_equal(ends[i], [kp[KP[a]], kp[KP[b]]], err_msg=name)
    # torso: from 10 cm above the pelvis centre to the neck
    np.testing.assert_allclose(ends[CAPSULE["torso"]], [[0, 1.0, 0], kp[KP["neck"]]], atol=1e-12)
    # pelvis: across the hips (right to left), 2 cm under the centre, its stadium's
    # perimeter 2 L + 2 pi r the hip circumference
    p0, p1 = ends[CAPSULE["pelvis"]]
    np.testing.assert_allclose((p0 + p1) / 2, [0, 0.88, 0], atol=1e-12)
    assert p1[0] > p0[0] and p0[1] == p1[1] and p0[2] == p1[2]
    r = body.radii_m[CAPSULE["pelvis"]]
    assert 2 * np.linalg.norm(p1 - p0) + 2 * math.pi * r == pytest.approx(0.92)


def test_endpoints_turn_with_the_body_and_take_any_leading_shape():
    kp = _standing()
    body = CollisionBody.from_measures(body_measures("M"))
    rot = Rotation.from_euler("yxz", [130.0, 25.0, -10.0], degrees=True)  # turned, leaning
    shift = np.array([0.4, 0.05, -1.2])
    moved = body.endpoints_m(rot.apply(kp) + shift)
    np.testing.assert_allclose(moved, rot.apply(body.endpoints_m(kp).reshape(-1, 3)).reshape(-1, 2, 3) + shift,
                               atol=1e-12)
    many = np.stack([np.stack([kp, rot.apply(kp) + shift])] * 3)  # (3, 2, 17, 3)
    out = body.endpoints_m(many)
    assert out.shape == (3, 2, len(CAPSULES), 2, 3)
    np.testing.assert_allclose(out[2, 1], moved, atol=1e-12)


def test_a_narrow_hip_keeps_a_short_pelvis_capsule():
    # Below a 0.14 m hip the stadium rule gives under 2 cm: the capsule keeps 2 cm.
    tiny = BodyMeasures("custom", 1.6, 0.81, 0.10, 0.68, 0.46, 0.35)
    ends = CollisionBody.from_measures(tiny).endpoints_m(_standing())
    assert np.linalg.norm(ends[CAPSULE["pelvis"], 1] - ends[CAPSULE["pelvis"], 0]) == pytest.approx(0.02)


@pytest.mark.parametrize("scale", [0.01, 10.0])
def test_legs_of_no_persons_size_are_refused_naming_the_units(scale):
    """A cm clip read as mm has 8 mm legs: one line that points at --units, not a mesh error later."""
    kp = np.broadcast_to(_standing() * scale, (4, 17, 3)).copy()
    pose = BodyPose(kp, np.ones(17, dtype=bool), 1 / 30)
    with pytest.raises(KitsukeInputError, match=r"pose: legs .* m long, not a person's 0.3-1.5 m .*--units"):
        CollisionBody.for_pose(pose, "M")
    assert CollisionBody.for_pose(pose, "M", scale_to_pose=False).measures == body_measures("M")


def test_the_torso_and_pelvis_follow_the_pelvis_up_and_a_frame_given_is_the_same():
    """With the pelvis's own up tilted 20° forward (a source that knows it) the torso starts
    10 cm along that up, not along the trunk, and the pelvis capsule sits 2 cm under the centre
    along it; the waist frame built beforehand (the cloth's step) gives the same ends."""
    from kitsuke.core.body_pose import waist_frames

    kp = _standing()
    body = CollisionBody.from_measures(body_measures("M"))
    up = np.array([0.0, math.cos(math.radians(20.0)), math.sin(math.radians(20.0))])
    ends = body.endpoints_m(kp, up)
    pelvis = kp[KP["pelvis"]]
    np.testing.assert_allclose(ends[CAPSULE["torso"], 0], pelvis + 0.10 * up, atol=1e-12)
    np.testing.assert_allclose(ends[CAPSULE["pelvis"]].mean(axis=0), pelvis - 0.02 * up, atol=1e-12)
    assert np.abs(ends[CAPSULE["torso"], 0] - body.endpoints_m(kp)[CAPSULE["torso"], 0]).max() > 0.03
    np.testing.assert_array_equal(body.endpoints_m(kp, up, waist=waist_frames(kp, up)), ends)
    np.testing.assert_array_equal(body.endpoints_m(kp, up, waist=waist_frames(kp)), body.endpoints_m(kp))  # it decides


def test_the_leg_capsules_are_the_thighs_and_shanks():
    """The capsules whose surface the legs-outside measure samples: both thighs and both shanks."""
    from kitsuke.cloth.body import LEG_CAPSULES

    assert [CAPSULES[i][0] for i in LEG_CAPSULES] == ["thigh_l", "thigh_r", "shank_l", "shank_r"]
