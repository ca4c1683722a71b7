"""Skeleton: validation, lookup, hierarchy queries, chain lengths."""

import numpy as np
import pytest

from kitsuke.core.skeleton import Skeleton


def test_synthetic_skeleton_basics(synth):
    sk = synth.skeleton()
    assert sk.n_joints == 9
    assert sk.index("Hips") == 0
    assert sk.index("LeftFoot") == 3
    assert sk.index("RightToeBase") == 8
    assert sk.children(0) == [1, 5]
    assert sk.children(2) == [3]
    assert sk.children(4) == []
    assert sk.parents.dtype == np.int64 and sk.offsets_m.dtype == np.float64


def test_index_missing_raises_keyerror(synth):
    with pytest.raises(KeyError):
        synth.skeleton().index("LeftKnee")


def test_is_ancestor(synth):
    sk = synth.skeleton()
    assert sk.is_ancestor(0, 4)
    assert sk.is_ancestor(1, 3)
    assert sk.is_ancestor(3, 3)  # a joint counts as its own ancestor
    assert not sk.is_ancestor(3, 1)
    assert not sk.is_ancestor(1, 7)  # left hip is not above the right knee


def test_chain_length(synth):
    sk = synth.skeleton()
    assert sk.chain_length_m(1, 3) == pytest.approx(synth.THIGH + synth.SHIN, abs=1e-12)
    assert sk.chain_length_m(2, 3) == pytest.approx(synth.SHIN, abs=1e-12)
    assert sk.chain_length_m(3, 4) == pytest.approx(np.hypot(0.05, 0.12), abs=1e-12)
    assert sk.chain_length_m(0, 3) == pytest.approx(0.1 + 0.84, abs=1e-12)
    assert sk.chain_length_m(2, 2) == 0.0
    with pytest.raises(ValueError, match="not below"):
        sk.chain_length_m(1, 7)


def test_shape_mismatch_rejected():
    with pytest.raises(ValueError, match="shapes disagree"):
        Skeleton(("a", "b"), np.array([-1, 0]), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="shapes disagree"):
        Skeleton(("a", "b"), np.array([-1]), np.zeros((2, 3)))


def test_parent_after_child_rejected():
    with pytest.raises(ValueError, match="does not come before"):
        Skeleton(("a", "b", "c"), np.array([-1, 2, 0]), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="does not come before"):
        Skeleton(("a", "b"), np.array([-1, 1]), np.zeros((2, 3)))


def test_first_joint_cannot_have_a_parent():
    for parent in (0, 1, -2):
        with pytest.raises(ValueError, match="the first joint 'a' must be the root"):
            Skeleton(("a", "b"), np.array([parent, 0]), np.zeros((2, 3)))


def test_real_clip_skeletons_are_consistent(read_clip, clip_paths):
    for p in clip_paths:
        sk = read_clip(p.stem).motion.skeleton
        assert sk.parents[0] == -1
        assert np.all(sk.parents[1:] < np.arange(1, sk.n_joints))
        assert len(set(sk.names)) == sk.n_joints, p.name
        assert np.all(np.isfinite(sk.offsets_m))
