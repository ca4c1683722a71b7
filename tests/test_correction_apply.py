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
