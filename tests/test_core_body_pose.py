"""Whole-body keypoints: the pelvis frame and a pose's standing counterpart."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.core.body_pose import (
    KP,
    UPRIGHT_DEG,
    BodyPose,
    body_pose_from_motion,
    legs_straightened,
    pelvis_joint,
    waist_frames,
)


def _bone(kp, a, b):
    return float(np.linalg.norm(kp[KP[b]] - kp[KP[a]]))


def test_legs_straightened_hang_below_the_hips_with_their_own_lengths(read_clip):
    clip = read_clip("bandai_walk_feminine_001")
    from kitsuke.cloth.run import corrected_pose

    kp = corrected_pose(clip.motion, clip.mapping, None).keypoints_m[0]
    stand = legs_straightened(kp)
    for s in "lr":
        for a, b in ((f"hip_{s}", f"knee_{s}"), (f"knee_{s}", f"ankle_{s}"), (f"ankle_{s}", f"toe_{s}")):
            assert abs(_bone(stand, a, b) - _bone(kp, a, b)) < 1e-12
        np.testing.assert_allclose(stand[KP[f"ankle_{s}"], [0, 2]], kp[KP[f"hip_{s}"], [0, 2]], atol=1e-12)
        assert stand[KP[f"toe_{s}"], 1] < stand[KP[f"ankle_{s}"], 1]
    untouched = [i for n, i in KP.items() if not n.startswith(("knee", "ankle", "toe"))]
    np.testing.assert_array_equal(stand[untouched], kp[untouched])
    assert np.abs(stand - kp).max() > 0.1  # mid-stride: the legs did move


def test_legs_straightened_take_given_lengths(read_clip):
    clip = read_clip("cmu_02_01_walk")
    from kitsuke.cloth.run import corrected_pose

    kp = corrected_pose(clip.motion, clip.mapping, None).keypoints_m[0]
    stand = legs_straightened(kp, {("hip_l", "knee_l"): 0.5})
    assert abs(_bone(stand, "hip_l", "knee_l") - 0.5) < 1e-12
    assert abs(_bone(stand, "hip_r", "knee_r") - _bone(kp, "hip_r", "knee_r")) < 1e-12


def _pitch_deg(v, fwd):
    """Angle of (F, 3) ``v`` from vertical toward ``fwd`` (F, 3), degrees."""
    return np.degrees(np.arctan2((v * fwd).sum(axis=1), v[:, 1]))


@pytest.mark.parametrize("stem, joint", [
    ("cmu_02_01_walk", "Hips"), ("bandai_walk_feminine_001", "Hips"),
    ("cmu_135_04_front_kick_daz", "hip"), ("cmu_05_03_side_arabesque_cc", "CC_Base_Pelvis"),
])
def test_the_pelvis_joint_is_the_thighs_common_parent(read_clip, stem, joint):
    clip = read_clip(stem)
    assert clip.motion.skeleton.names[pelvis_joint(clip.motion.skeleton, clip.mapping)] == joint


def test_the_pelvis_up_is_the_trunk_when_upright_and_pitches_less_when_the_spine_bends(read_clip):
    """The side arabesque: the trunk pitches 34° forward, its pelvis joint about 9°."""
    from kitsuke.cloth.run import corrected_pose

    clip = read_clip("cmu_05_03_side_arabesque_cc")
    pose = corrected_pose(clip.motion, clip.mapping, None)
    up = pose.pelvis_up
    assert up.shape == (pose.n_frames, 3)
    np.testing.assert_allclose(np.linalg.norm(up, axis=1), 1.0, atol=1e-12)
    k = pose.keypoints_m
    trunk = k[:, KP["neck"]] - k[:, KP["pelvis"]]
    trunk /= np.linalg.norm(trunk, axis=1, keepdims=True)
    upright = trunk[:, 1] >= np.cos(np.radians(UPRIGHT_DEG))
    apart_deg = np.degrees(np.arccos(np.clip((up * trunk).sum(axis=1), -1, 1)))
    assert np.median(apart_deg[upright]) < 8.0  # measured 6.2 (the bow 0.9, the CMU walk 1.5)
    assert apart_deg.max() > 20.0  # measured 28.5: where the spine bends, the pelvis does not follow
    fwd = waist_frames(k)[:, :, 2]
    i = int(np.argmax(_pitch_deg(trunk, fwd)))
    assert _pitch_deg(trunk, fwd)[i] - _pitch_deg(up, fwd)[i] > 15.0  # measured 34 against 9-ish
    # the skirt's frame follows it; without it, the trunk's
    assert not np.allclose(waist_frames(k, up)[i], waist_frames(k)[i], atol=0.05)


def test_a_hip_mapped_to_the_root_has_no_pelvis_joint_and_keeps_the_trunk(read_clip):
    from kitsuke.cloth.run import corrected_pose
    from kitsuke.core.mapping import find_mapping

    clip = read_clip("cmu_02_01_walk")
    mapping = find_mapping(clip.motion.skeleton, "walk", {"hip_l": "Hips", "knee_l": "LeftLeg", "ankle_l": "LeftFoot"})
    assert pelvis_joint(clip.motion.skeleton, mapping) is None
    assert corrected_pose(clip.motion, mapping, None).pelvis_up is None


def test_waist_frames_given_the_trunk_as_the_pelvis_up_are_the_trunks(read_clip):
    from kitsuke.cloth.run import corrected_pose

    clip = read_clip("bandai_kick_normal_001")
    k = corrected_pose(clip.motion, clip.mapping, None).keypoints_m
    np.testing.assert_array_equal(waist_frames(k, k[:, KP["neck"]] - k[:, KP["pelvis"]]), waist_frames(k))


def test_a_pose_keeps_its_pelvis_up_when_thinned_and_refuses_a_wrong_shape():
    kp = np.zeros((6, len(KP), 3))
    up = np.tile([0.0, 1.0, 0.0], (6, 1)) + np.arange(6)[:, None] * 1e-3
    pose = BodyPose(kp, np.ones(len(KP), bool), 1 / 120, up)
    half = pose.every(2)
    assert half.n_frames == 3 and half.frame_time_s == pytest.approx(1 / 60)
    np.testing.assert_array_equal(half.pelvis_up, up[::2])
    assert half.up_at(1) is not None and BodyPose(kp, pose.present, 1 / 120).up_at(0) is None
    with pytest.raises(ValueError, match=r"pelvis_up must be \(6, 3\)"):
        BodyPose(kp, pose.present, 1 / 120, up[:5])
    kp = kp.copy()
    kp[4, 2, 0] = np.nan  # it reached the cloth as "legs nan m long (a clip read in the wrong units?)"
    with pytest.raises(ValueError, match="keypoints_m must be finite; frame 4 is not"):
        BodyPose(kp, pose.present, 1 / 120)


@pytest.mark.parametrize("names", [
    # Rigify / MakeHuman, Unreal's UE5 mannequin, Unity's humanoid, Xsens MVN, Genesis 9, CMU's ASF
    ("spine.003", "spine.004", "upper_arm.L", "upper_arm.R", "forearm.L", "forearm.R", "hand.L", "hand.R"),
    ("DEF-spine.003", "DEF-spine.004", "DEF-upper_arm.L", "DEF-upper_arm.R", "DEF-forearm.L", "DEF-forearm.R",
     "DEF-hand.L", "DEF-hand.R"),
    ("spine_05", "neck_01", "upperarm_l", "upperarm_r", "lowerarm_l", "lowerarm_r", "hand_l", "hand_r"),
    ("UpperChest", "Neck", "LeftUpperArm", "RightUpperArm", "LeftLowerArm", "RightLowerArm", "LeftHand", "RightHand"),
    ("T8", "Neck", "LeftUpperArm", "RightUpperArm", "LeftForeArm", "RightForeArm", "LeftHand", "RightHand"),
    ("spine4", "neck1", "l_upperarm", "r_upperarm", "l_forearm", "r_forearm", "l_hand", "r_hand"),
    ("thorax", "lowerneck", "lhumerus", "rhumerus", "lradius", "rradius", "lwrist", "rwrist"),
    ("Bip01 Spine2", "Bip01 Neck", "Bip01 L UpperArm", "Bip01 R UpperArm", "Bip01 L Forearm", "Bip01 R Forearm",
     "Bip01 L Hand", "Bip01 R Hand"),  # 3ds Max's Biped
])
def test_the_upper_body_is_found_in_the_leg_mappings_other_families(names):
    """The legs were mapped in ten families, the trunk and arms in four: a Unity or Unreal rig's
    chest, neck and arms were placed from the hips, and its bow stayed upright in the kimono."""
    from kitsuke.core.body_pose import UPPER_KEYPOINTS, find_upper_joints
    from kitsuke.core.skeleton import Skeleton

    every = ("Hips",) + names + ("Head",)
    skeleton = Skeleton(every, np.arange(-1, len(every) - 1), np.zeros((len(every), 3)))
    found = find_upper_joints(skeleton)
    assert {role: every[j] for role, j in found.items()} == dict(zip(UPPER_KEYPOINTS, names, strict=True))


def test_cmus_neck_is_neck1_not_the_neck_joint_on_its_chest(read_clip):
    """CMU's Neck has a zero OFFSET from Spine1: the neck keypoint sat at the chest, 7 cm under
    the shoulders, and the collar came up to the mouth. Neck1 is 3-6 cm above the shoulders,
    as the Bandai clips' Neck is."""
    from kitsuke.core.lower_body import lower_body_from_motion

    for stem in ("cmu_02_01_walk", "bandai_walk_feminine_001"):
        clip = read_clip(stem)
        pose = body_pose_from_motion(clip.motion, lower_body_from_motion(clip.motion, clip.mapping), clip.mapping)
        kp = pose.keypoints_m
        above = kp[:, KP["neck"], 1] - 0.5 * (kp[:, KP["shoulder_l"], 1] + kp[:, KP["shoulder_r"], 1])
        assert 0.02 < float(np.median(above)) < 0.08, (stem, float(np.median(above)))


def test_first_keeps_the_first_frames():
    kp = np.arange(5 * len(KP) * 3, dtype=float).reshape(5, len(KP), 3)
    up = np.tile([0.0, 1.0, 0.0], (5, 1)) + np.arange(5)[:, None] * 1e-3
    pose = BodyPose(kp, np.ones(len(KP), bool), 1 / 30, up)
    np.testing.assert_array_equal(pose.first(3).keypoints_m, kp[:3])
    np.testing.assert_array_equal(pose.first(3).pelvis_up, up[:3])
    assert pose.first(None) is pose


@pytest.mark.parametrize("feet_y, floor", [(-0.4, -0.4), (0.1, 0.0), (-0.25, 0.0), (0.3, 0.3)])
def test_the_framed_floor_is_zero_unless_the_feet_stand_far_off_it(feet_y, floor):
    """The lowest toe or ankle's median height: within FLOOR_OFF_M (0.25 m) either side of 0 the
    picture's floor is 0, further off it is where the feet stand."""
    from kitsuke.core.body_pose import feet_height_m, floor_framed_m

    kp = np.zeros((3, len(KP), 3))
    kp[:, :, 1] = 1.0
    for j in ("toe_l", "toe_r", "ankle_l", "ankle_r"):
        kp[:, KP[j], 1] = feet_y + 0.05
    kp[:, KP["toe_r"], 1] = feet_y  # the lowest
    kp[1, KP["toe_r"], 1] = feet_y - 1.0  # one frame's glitch: the median leaves it
    assert feet_height_m(kp) == pytest.approx(feet_y)
    assert floor_framed_m(kp) == pytest.approx(floor)


def test_a_clip_never_upright_still_gets_a_pelvis_up(read_clip):
    """Every frame bowed past UPRIGHT_DEG: the pelvis's up is taken over all of them, not NaN."""
    from kitsuke.core.body_pose import pelvis_up_from_motion
    from kitsuke.core.lower_body import lower_body_from_motion

    clip = read_clip("bandai_bow_normal_001")
    kp = body_pose_from_motion(clip.motion, lower_body_from_motion(clip.motion, clip.mapping)).keypoints_m.copy()
    kp[:, KP["neck"]] = kp[:, KP["pelvis"]] + [0.0, 0.1, 0.5]  # the trunk 79° off vertical throughout
    up = pelvis_up_from_motion(clip.motion, clip.mapping, kp)
    assert np.isfinite(up).all()
    np.testing.assert_allclose(np.linalg.norm(up, axis=1), 1.0, atol=1e-12)


def test_straightened_toes_point_forward_26_degrees_down():
    """Hips 0.2 m apart facing +Z (the left hip at +X): each toe ahead of its ankle along +Z,
    26° below level, whatever way the toes pointed before."""
    kp = np.zeros((len(KP), 3))
    for s, x in (("l", 0.1), ("r", -0.1)):
        kp[KP[f"hip_{s}"]] = [x, 0.9, 0.0]
        kp[KP[f"knee_{s}"]] = [x, 0.5, 0.1]
        kp[KP[f"ankle_{s}"]] = [x, 0.1, 0.0]
        kp[KP[f"toe_{s}"]] = [x + 0.1, 0.05, -0.1]  # pointing out and back
    stand = legs_straightened(kp)
    for s in "lr":
        foot = stand[KP[f"toe_{s}"]] - stand[KP[f"ankle_{s}"]]
        assert foot[0] == pytest.approx(0.0, abs=1e-12) and foot[2] > 0
        assert np.degrees(np.arctan2(-foot[1], foot[2])) == pytest.approx(np.degrees(np.arctan2(0.44, 0.9)), abs=1e-9)
        assert np.degrees(np.arctan2(0.44, 0.9)) == pytest.approx(26.0, abs=0.1)


def test_upper_joints_the_source_lacks_are_placed_and_marked_absent():
    """A lower body alone (no upper joints, no toes in the source): the neck, shoulders and wrists
    are placed in the pelvis frame (the left ones on the left, +X here) and marked not present,
    as are the toes; a chest the source has tilts the placed neck with it."""
    from kitsuke.core.body_pose import body_pose_from_lower
    from kitsuke.core.lower_body import ANKLE, HIP, KNEE, PELVIS, TOE, LowerBody

    pos = np.zeros((2, 11, 3))
    pos[:, PELVIS] = [0.0, 0.9, 0.0]
    for s, x in (("l", 0.1), ("r", -0.1)):
        pos[:, HIP[s]], pos[:, KNEE[s]], pos[:, ANKLE[s]] = [x, 0.9, 0.0], [x, 0.5, 0.0], [x, 0.1, 0.0]
        pos[:, TOE[s]] = [x, 0.05, 0.12]
    present = np.ones(11, dtype=bool)
    present[[TOE["l"], TOE["r"]]] = False
    pose = body_pose_from_lower(LowerBody(pos, present, 0.1))
    placed = ("chest", "neck", "shoulder_l", "shoulder_r", "elbow_l", "elbow_r", "wrist_l", "wrist_r")
    assert not pose.present[[KP[r] for r in placed]].any() and not pose.present[[KP["toe_l"], KP["toe_r"]]].any()
    assert pose.present[[KP["hip_l"], KP["knee_r"], KP["ankle_l"]]].all()
    assert pose.keypoints_m[0, KP["wrist_l"], 0] > 0.2 and pose.keypoints_m[0, KP["wrist_r"], 0] < -0.2
    np.testing.assert_allclose(pose.keypoints_m[0, KP["neck"]], [0.0, 0.9 + 0.52, 0.0], atol=1e-12)
    leaning = body_pose_from_lower(LowerBody(pos, present, 0.1), {"chest": pos[:, PELVIS] + [0.0, 0.3, 0.3]})
    assert leaning.present[KP["chest"]] and leaning.keypoints_m[0, KP["neck"], 2] > 0.3  # tilted 45° forward


def test_upper_families_tied_on_a_rig_keep_the_first():
    """Chest and neck named as cgspeed's, the shoulders as Daz's: two joints each, and the first
    family in ``UPPER_FAMILIES`` is the one taken (the order they are written in decides)."""
    from kitsuke.core.body_pose import UPPER_FAMILIES, find_upper_joints
    from kitsuke.core.skeleton import Skeleton

    assert list(UPPER_FAMILIES)[:2] == ["cgspeed/mixamo", "daz"]
    names = ("Hips", "Spine2", "Neck1", "lShldrBend", "rShldrBend")
    sk = Skeleton(names, np.array([-1, 0, 1, 1, 1]), np.array([[0, 1, 0], [0, 0.3, 0], [0, 0.2, 0],
                                                              [0.15, 0.15, 0], [-0.15, 0.15, 0]], dtype=float))
    assert find_upper_joints(sk) == {"chest": 1, "neck": 2}
