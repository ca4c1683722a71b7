"""Correction written back into joint rotations: FK of the result matches the corrector."""

import numpy as np
import pytest

from kitsuke.core.lower_body import lower_body_from_motion
from kitsuke.correction.apply import apply_to_motion, corrected_joints
from kitsuke.correction.baselines import make_corrector
from kitsuke.correction.profile import load_profile
from kitsuke.source.bvh import read_bvh
from tests.paths import MOCAP


@pytest.mark.parametrize("name", ["bandai_kick_normal_001.bvh", "cmu_05_05_leg_above_hip_cc.bvh",
                                  "cmu_135_04_front_kick_daz.bvh", "cmu_02_01_walk.bvh"])
@pytest.mark.parametrize("method", ["paper", "clamp"])
def test_fk_of_applied_motion_equals_corrected_positions(name, method):
    clip = read_bvh(MOCAP / name)
    lower = lower_body_from_motion(clip.motion, clip.mapping)
    result = make_corrector(method, load_profile()).correct(lower)
    fixed = apply_to_motion(clip.motion, clip.mapping, result)
    again = lower_body_from_motion(fixed, clip.mapping)
    assert np.abs(again.positions_m - result.positions_m).max() < 1e-9
    # Only the hip and knee joints' rotations change, and only on changed frames.
    changed_joints = set(corrected_joints(clip.mapping).values())
    diff = np.any(fixed.local_rotations != clip.motion.local_rotations, axis=(2, 3))
    assert set(np.flatnonzero(diff.any(axis=0))) <= changed_joints
    assert not diff[~result.changed].any()
    # Bone lengths of the whole skeleton are kept.
    p0, p1 = clip.motion.positions_m(), fixed.positions_m()
    par = clip.motion.skeleton.parents
    for j in range(1, len(par)):
        l0 = np.linalg.norm(p0[:, j] - p0[:, par[j]], axis=1)
        l1 = np.linalg.norm(p1[:, j] - p1[:, par[j]], axis=1)
        assert np.abs(l0 - l1).max() < 1e-9


def test_a_correction_of_another_length_is_refused(read_clip):
    """A result for one frame fewer than the motion: refused up front, not an IndexError inside."""
    from dataclasses import replace

    clip = read_clip("bandai_bow_normal_001")
    lower = lower_body_from_motion(clip.motion, clip.mapping)
    short = replace(lower, positions_m=lower.positions_m[:-1])
    result = make_corrector("none", load_profile()).correct(short)
    with pytest.raises(ValueError, match="differ in frame count"):
        apply_to_motion(clip.motion, clip.mapping, result)


def test_a_floor_fix_raises_the_root_and_turns_the_ankle(read_clip):
    """The uncorrected bow with a fix of its own: a 3 cm lift on frame 5 moves every joint up
    3 cm there, and a left-foot turn on frame 7 moves the left toe about its ankle, nothing else."""
    from kitsuke.core.lower_body import ANKLE, TOE
    from kitsuke.correction.floor import FloorFix

    clip = read_clip("bandai_bow_normal_001")
    lower = lower_body_from_motion(clip.motion, clip.mapping)
    result = make_corrector("none", load_profile()).correct(lower)
    lift = np.zeros(clip.motion.n_frames)
    lift[5] = 0.03
    turns = np.zeros((clip.motion.n_frames, 2, 3))
    turns[7, 0] = [0.3, 0.0, 0.0]
    fixed = apply_to_motion(clip.motion, clip.mapping, result, FloorFix(lift, turns))
    p0, p1 = clip.motion.positions_m(), fixed.positions_m()
    np.testing.assert_allclose(p1[5] - p0[5], np.tile([0.0, 0.03, 0.0], (p0.shape[1], 1)), atol=1e-9)
    after = lower_body_from_motion(fixed, clip.mapping).positions_m
    np.testing.assert_allclose(after[7, ANKLE["l"]], lower.positions_m[7, ANKLE["l"]], atol=1e-9)
    assert np.linalg.norm(after[7, TOE["l"]] - lower.positions_m[7, TOE["l"]]) > 0.01
    others = [f for f in range(clip.motion.n_frames) if f not in (5, 7)]
    np.testing.assert_allclose(p1[others], p0[others], atol=1e-9)
