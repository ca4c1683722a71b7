"""Lower-body mapping: families on the real clips, synthetic names, user maps, errors."""

import numpy as np
import pytest

from kitsuke.core.mapping import (
    REQUIRED_ROLES,
    find_mapping,
    leg_length_m,
    parse_map_argument,
)
from kitsuke.core.skeleton import Skeleton
from kitsuke.errors import KitsukeInputError

# knee joint name per family, from SOURCES.md
KNEE_NAMES = {
    "cgspeed/mixamo": ("LeftLeg", "RightLeg"),
    "daz": ("lShin", "rShin"),
    "character-creator": ("CC_Base_L_Calf", "CC_Base_R_Calf"),
    "bandai": ("LowerLeg_L", "LowerLeg_R"),
}


def test_real_clips_map_to_expected_family(read_clip, clip_info, clip_stem):
    stem = clip_stem
    clip = read_clip(stem)
    family = clip_info[stem][3]
    assert clip.mapping.family == family
    names = clip.mapping.names(clip.motion.skeleton)
    assert (names["knee_l"], names["knee_r"]) == KNEE_NAMES[family]
    assert all(r in clip.mapping.joints for r in REQUIRED_ROLES)
    sk = clip.motion.skeleton
    for s in "lr":
        hip, knee, ankle = (clip.mapping.joints[f"{p}_{s}"] for p in ("hip", "knee", "ankle"))
        assert sk.is_ancestor(hip, knee) and sk.is_ancestor(knee, ankle)
    assert len(set(clip.mapping.joints.values())) == len(clip.mapping.joints)  # no joint plays two roles


def test_synthetic_cgspeed_names(synth):
    sk = synth.skeleton()
    m = find_mapping(sk, "synthetic")
    assert m.family == "cgspeed/mixamo"
    assert m.joints == {
        "hip_l": 1, "knee_l": 2, "ankle_l": 3, "toe_l": 4,
        "hip_r": 5, "knee_r": 6, "ankle_r": 7, "toe_r": 8,
    }
    assert leg_length_m(sk, m.joints) == pytest.approx(0.84, abs=1e-12)


def test_mixamo_namespaced_names(synth):
    sk = synth.skeleton(prefix="mixamorig:")
    assert sk.names[1] == "mixamorig:LeftUpLeg"
    m = find_mapping(sk, "mixamo.bvh")
    assert m.family == "cgspeed/mixamo"
    assert m.names(sk)["hip_l"] == "mixamorig:LeftUpLeg"
    assert m.names(sk)["toe_r"] == "mixamorig:RightToeBase"


@pytest.mark.parametrize(("family", "left", "right"), [
    ("blender", ("thigh.L", "shin.L", "foot.L", "toe.L"), ("thigh.R", "shin.R", "foot.R", "toe.R")),
    ("unreal", ("thigh_l", "calf_l", "foot_l", "ball_l"), ("thigh_r", "calf_r", "foot_r", "ball_r")),
    ("unity/xsens", ("LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToes"),
     ("RightUpperLeg", "RightLowerLeg", "RightFoot", "RightToes")),
    ("daz-genesis9", ("l_thigh", "l_shin", "l_foot", "l_toes"), ("r_thigh", "r_shin", "r_foot", "r_toes")),
    ("cmu-asf", ("lfemur", "ltibia", "lfoot", "ltoes"), ("rfemur", "rtibia", "rfoot", "rtoes")),
    ("cgspeed/mixamo", tuple(f"mixamorig1_Left{p}" for p in ("UpLeg", "Leg", "Foot", "ToeBase")),
     tuple(f"mixamorig1_Right{p}" for p in ("UpLeg", "Leg", "Foot", "ToeBase"))),
    # a Rigify rig's deforming bones, as its BVH export names them
    ("blender", ("DEF-thigh.L", "DEF-shin.L", "DEF-foot.L", "DEF-toe.L"),
     ("DEF-thigh.R", "DEF-shin.R", "DEF-foot.R", "DEF-toe.R")),
    # 3ds Max's Biped (names with spaces, or underscores), MotionBuilder's HumanIK character
    ("3dsmax-biped", ("Bip01 L Thigh", "Bip01 L Calf", "Bip01 L Foot", "Bip01 L Toe0"),
     ("Bip01 R Thigh", "Bip01 R Calf", "Bip01 R Foot", "Bip01 R Toe0")),
    ("3dsmax-biped", ("Bip001_L_Thigh", "Bip001_L_Calf", "Bip001_L_Foot", "Bip001_L_Toe0"),
     ("Bip001_R_Thigh", "Bip001_R_Calf", "Bip001_R_Foot", "Bip001_R_Toe0")),
    ("cgspeed/mixamo", tuple(f"Character1_Left{p}" for p in ("UpLeg", "Leg", "Foot", "ToeBase")),
     tuple(f"Character1_Right{p}" for p in ("UpLeg", "Leg", "Foot", "ToeBase"))),
])
def test_other_common_rigs_map_by_their_names(synth, family, left, right):
    """Each of these rigs was refused ("no leg joints found"), left to a hand-written --map."""
    m = find_mapping(synth.skeleton(names=("pelvis", *left, *right)), "rig.bvh")
    assert m.family == family
    assert m.joints == {"hip_l": 1, "knee_l": 2, "ankle_l": 3, "toe_l": 4, "hip_r": 5, "knee_r": 6, "ankle_r": 7,
                        "toe_r": 8}


def test_a_user_map_names_a_joint_as_the_automatic_match_does(synth):
    """``--map toe_l=LeftToeBase`` on a ``mixamorig1:`` rig was "not in the skeleton"."""
    sk = synth.skeleton(prefix="mixamorig1:")
    m = find_mapping(sk, "x.bvh", {"toe_l": "LeftToeBase", "toe_r": "mixamorig1:RightToeBase"})
    assert m.joints["toe_l"] == 4 and m.joints["toe_r"] == 8


def test_names_match_case_insensitively(synth):
    names = tuple(n.upper() for n in synth.names())
    m = find_mapping(synth.skeleton(names=names), "upper.bvh")
    assert m.family == "cgspeed/mixamo"
    assert m.joints["ankle_r"] == 7


def test_user_map_for_unknown_names(synth):
    names = ("root", "a1", "a2", "a3", "a4", "b1", "b2", "b3", "b4")
    sk = synth.skeleton(names=names)
    with pytest.raises(KitsukeInputError, match=r"no leg joints found for .* give them with --map hip_l=JointName"):
        find_mapping(sk, "odd.bvh")
    user = {"hip_l": "a1", "knee_l": "a2", "ankle_l": "a3", "hip_r": "b1", "knee_r": "b2", "ankle_r": "b3", "toe_l": "a4"}
    m = find_mapping(sk, "odd.bvh", user)
    assert m.family == "user"
    assert m.joints == {"hip_l": 1, "knee_l": 2, "ankle_l": 3, "toe_l": 4, "hip_r": 5, "knee_r": 6, "ankle_r": 7}


def test_user_map_overrides_automatic_match(synth):
    sk = synth.skeleton()
    # swap the sides by hand: the user's word wins over the names
    user = {"hip_l": "RightUpLeg", "knee_l": "RightLeg", "ankle_l": "RightFoot", "toe_l": "RightToeBase"}
    m = find_mapping(sk, "x.bvh", user)
    assert m.family == "cgspeed/mixamo+user"
    assert m.joints["hip_l"] == 5 and m.joints["knee_l"] == 6 and m.joints["toe_l"] == 8
    assert m.joints["hip_r"] == 5  # right side still from the names


def test_user_map_errors(synth):
    sk = synth.skeleton()
    with pytest.raises(KitsukeInputError, match="unknown role 'thigh_l'") as e:
        find_mapping(sk, "x.bvh", {"thigh_l": "LeftUpLeg"})
    assert str(e.value).startswith("x.bvh:")
    with pytest.raises(KitsukeInputError, match="'LeftKnee'.*not in the skeleton"):
        find_mapping(sk, "x.bvh", {"knee_l": "LeftKnee"})
    # knee mapped onto a joint not below the hip
    with pytest.raises(KitsukeInputError, match="not below") as e:
        find_mapping(sk, "x.bvh", {"knee_l": "RightLeg"})
    assert "RightLeg" in str(e.value)


def test_missing_legs_raise(synth):
    sk = Skeleton(("Hips", "Spine", "Head"), np.array([-1, 0, 1]), np.array([[0, 0, 0], [0, 0.2, 0], [0, 0.5, 0]]))
    with pytest.raises(KitsukeInputError) as e:
        find_mapping(sk, "upper_body.bvh")
    assert str(e.value).startswith("upper_body.bvh: ")
    for role in REQUIRED_ROLES:
        assert role in str(e.value)


def test_one_leg_missing_names_the_missing_roles(synth):
    names = list(synth.names())
    names[5:9] = ["Tail1", "Tail2", "Tail3", "Tail4"]
    with pytest.raises(KitsukeInputError) as e:
        find_mapping(synth.skeleton(names=tuple(names)), "oneleg.bvh")
    msg = str(e.value)
    assert "hip_r" in msg and "knee_r" in msg and "ankle_r" in msg and "hip_l" not in msg


def test_zero_length_thigh_raises_naming_joint(synth):
    sk = synth.skeleton()
    off = sk.offsets_m.copy()
    off[2] = 0.0  # left knee on the hip
    bad = Skeleton(sk.names, sk.parents, off)
    with pytest.raises(KitsukeInputError, match="LeftLeg: zero-length bone from LeftUpLeg"):
        find_mapping(bad, "zero.bvh")


def test_parse_map_argument():
    assert parse_map_argument("hip_l=A, knee_l = B,,") == {"hip_l": "A", "knee_l": "B"}
    with pytest.raises(KitsukeInputError, match="--map"):
        parse_map_argument("hip_l")
    with pytest.raises(KitsukeInputError):
        parse_map_argument("hip_l=")
    with pytest.raises(KitsukeInputError, match="hip_l given twice"):  # the last one won, unsaid
        parse_map_argument("hip_l=A,knee_l=B,hip_l=C")
    for empty in ("", ",,,", " , "):  # a map that names nothing is a mistake, not the automatic mapping
        with pytest.raises(KitsukeInputError, match="no role=JointName pairs"):
            parse_map_argument(empty)


def test_a_leg_joint_whose_name_is_used_twice_is_refused(synth):
    """Two joints named LeftFoot: which one is the ankle cannot be told by name, so it is not guessed."""
    names = list(synth.names())
    names[8] = "LeftFoot"  # the right toe renamed as the left ankle
    sk = synth.skeleton(names=tuple(names))
    with pytest.raises(KitsukeInputError, match=r"clip.bvh: joint LeftFoot: named twice in the hierarchy, and it is the ankle_l"):
        find_mapping(sk, "clip.bvh", {"hip_r": "RightUpLeg", "knee_r": "RightLeg", "ankle_r": "RightFoot",
                                      "hip_l": "LeftUpLeg", "knee_l": "LeftLeg", "ankle_l": "LeftFoot"})


def test_the_first_candidate_name_wins(synth):
    """``LeftToeBase`` comes before ``LeftToe`` among the cgspeed toe names: a rig with both (the
    second below the first) maps the toe to the base."""
    base = synth.skeleton()
    names = (*base.names, "LeftToe", "RightToe")
    parents = np.concatenate([base.parents, [4, 8]])
    offsets = np.concatenate([base.offsets_m, [[0.0, 0.0, 0.05], [0.0, 0.0, 0.05]]])
    sk = Skeleton(names, parents, offsets)
    m = find_mapping(sk, "toes.bvh")
    assert m.names(sk)["toe_l"] == "LeftToeBase" and m.joints["toe_r"] == 8


@pytest.mark.parametrize("role, joint, said", [
    ("toe_l", "RightToeBase", "RightToeBase (toe_l) is not below LeftFoot (ankle_l)"),
    ("heel_l", "RightToeBase", "heel joint RightToeBase is not below the ankle"),
])
def test_a_user_mapped_foot_joint_on_the_other_leg_is_refused(synth, role, joint, said):
    with pytest.raises(KitsukeInputError) as e:
        find_mapping(synth.skeleton(), "x.bvh", {role: joint})
    assert said in str(e.value)


def test_a_user_name_two_joints_match_is_refused_not_guessed(synth):
    """``ankle_l=LeftFoot`` where the rig has ``a:LeftFoot`` and ``b:LeftFoot`` (no joint named
    ``LeftFoot`` itself): which one is meant cannot be told."""
    base = synth.skeleton()
    names = list(base.names)
    names[3] = "a:LeftFoot"
    sk = Skeleton((*names, "b:LeftFoot"), np.concatenate([base.parents, [4]]),
                  np.concatenate([base.offsets_m, [[0.0, 0.0, 0.05]]]))
    with pytest.raises(KitsukeInputError, match="joint map names 'LeftFoot' for ankle_l, matches 2 joints"):
        find_mapping(sk, "x.bvh", {"ankle_l": "LeftFoot"})


def test_families_tied_on_a_partial_rig_keep_the_first(synth):
    """A left leg named as cgspeed's and a right one as Daz's: each family finds three of the six
    required joints, and the first in ``FAMILIES`` (cgspeed) is the one the user's map completes."""
    names = ("Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "rThigh", "rShin", "rFoot", "rToe")
    sk = synth.skeleton(names=names)
    m = find_mapping(sk, "mixed.bvh", {"hip_r": "rThigh", "knee_r": "rShin", "ankle_r": "rFoot"})
    assert m.family == "cgspeed/mixamo+user"
    assert m.joints["hip_l"] == 1 and m.joints["toe_l"] == 4 and m.joints["ankle_r"] == 7
