"""Whole-body keypoints: the pelvis frame and a pose's standing counterpart."""

from __future__ import annotations

import numpy as np

from kitsuke.core.body_pose import KP, legs_straightened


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
