"""What a corrector returns: stacking frames, changed frames and angles, and the rotations' meaning."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kitsuke.core.lower_body import BELOW_HIP, BELOW_KNEE, HIP, KNEE, PELVIS, lower_body_from_motion
from kitsuke.core.mapping import find_mapping
from kitsuke.correction.baselines import METHODS, make_corrector
from kitsuke.correction.result import ROTATED, CorrectionResult, FrameCorrection, stack
from kitsuke.experiment.paper_motions import paper_motion


def _frame(rotvec_rows: dict[int, list[float]], needed=False, unreachable=(False, False), fill=0.0):
    rv = np.zeros((4, 3))
    for row, v in rotvec_rows.items():
        rv[row] = v
    return FrameCorrection(np.full((11, 3), fill), rv, needed, np.array(unreachable))


@pytest.fixture(scope="module")
def front_lift():
    m = paper_motion("front_lift")
    return lower_body_from_motion(m, find_mapping(m.skeleton, "front_lift"))


def test_stack_lays_frames_out_in_order():
    frames = [_frame({}, fill=0.0), _frame({3: [0.0, 0.3, 0.4]}, True, (False, True), fill=1.0)]
    r = stack("mine", frames)
    assert r.method == "mine"
    assert r.positions_m.shape == (2, 11, 3) and r.rotvec_rad.shape == (2, 4, 3)
    assert r.needed.dtype == bool and r.needed.tolist() == [False, True]
    assert r.unreachable.shape == (2, 2) and r.unreachable.tolist() == [[False, False], [False, True]]
    assert r.positions_m[1].min() == 1.0 and r.positions_m[0].max() == 0.0
    frames[1].rotvec_rad[3] = 9.0  # the result holds its own copy
    np.testing.assert_array_equal(r.rotvec_rad[1, 3], [0.0, 0.3, 0.4])
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.method = "other"


def test_changed_is_any_rotation_and_angles_are_their_norms():
    frames = [
        _frame({}),
        _frame({ROTATED.index("knee_r"): [0.0, 0.3, 0.4]}),  # |(0, 0.3, 0.4)| = 0.5 rad
        _frame({ROTATED.index("hip_l"): [1e-12, 0.0, 0.0]}),  # tiny, still applied
        _frame({ROTATED.index("hip_r"): [-0.0, -0.0, -0.0]}),  # negative zero is no rotation
        _frame({ROTATED.index("knee_l"): [-0.2, 0.0, 0.0]}),  # a rotation the other way is one
    ]
    r = stack("m", frames)
    assert r.changed.tolist() == [False, True, True, False, True]
    assert r.angles_rad.shape == (5, 4)
    expect = np.zeros((5, 4))
    expect[1, 3], expect[2, 0], expect[4, 2] = 0.5, 1e-12, 0.2
    np.testing.assert_allclose(r.angles_rad, expect, rtol=1e-15, atol=0)


@pytest.mark.parametrize("method", ["paper", "clamp"])
def test_rotations_rebuild_the_corrected_positions(front_lift, method, profile):
    # The documented meaning: each thigh's rotation about its hip, then each shank's
    # about the moved knee, both world-frame axis x angle, order ROTATED.
    raw = front_lift.positions_m
    r = make_corrector(method, profile).correct(front_lift)
    assert r.changed.sum() > 10
    rebuilt = raw.copy()
    for s in "lr":
        rh = Rotation.from_rotvec(r.rotvec_rad[:, ROTATED.index(f"hip_{s}")])
        rk = Rotation.from_rotvec(r.rotvec_rad[:, ROTATED.index(f"knee_{s}")])
        hip = raw[:, HIP[s]]
        for slot in BELOW_HIP[s]:
            rebuilt[:, slot] = hip + rh.apply(raw[:, slot] - hip)
        knee = rebuilt[:, KNEE[s]].copy()
        for slot in BELOW_KNEE[s]:
            rebuilt[:, slot] = knee + rk.apply(rebuilt[:, slot] - knee)
    np.testing.assert_allclose(r.positions_m, rebuilt, rtol=0, atol=1e-9)
    for slot in (PELVIS, HIP["l"], HIP["r"]):  # the pivots themselves never move
        np.testing.assert_array_equal(r.positions_m[:, slot], raw[:, slot])
    moved = np.abs(r.positions_m - raw).max(axis=(1, 2)) > 0
    np.testing.assert_array_equal(moved, r.changed)


@pytest.mark.parametrize("method", METHODS)
def test_stacked_steps_are_the_clip_result(front_lift, method, profile):
    # Every corrector keeps the shared interface: a stream of steps, stacked, is its whole-clip result.
    c = make_corrector(method, profile)
    whole = c.correct(front_lift)
    c.reset()
    steps = stack(c.name, [c.step(p) for p in front_lift.positions_m])
    assert isinstance(whole, CorrectionResult) and steps.method == whole.method == method
    if method.startswith("paper") or method in ("per-frame", "none"):  # PaperCorrector: to the bit
        np.testing.assert_array_equal(steps.positions_m, whole.positions_m)
        np.testing.assert_array_equal(steps.rotvec_rad, whole.rotvec_rad)
    else:  # the clamp baseline's batch is vectorised: the same to rounding
        np.testing.assert_allclose(steps.positions_m, whole.positions_m, rtol=0, atol=1e-12)
        np.testing.assert_allclose(steps.rotvec_rad, whole.rotvec_rad, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(steps.needed, whole.needed)
    np.testing.assert_array_equal(steps.unreachable, whole.unreachable)


@pytest.mark.parametrize("method", ["paper", "per-frame", "clamp", "none"])
def test_a_corrector_step_refuses_a_pose_not_11_by_3_finite(method):
    """A (10, 3) pose was corrected as given, (1, 11, 3) raised IndexError, NaN a ValueError about
    integers after a RuntimeWarning."""
    from kitsuke.correction.profile import load_profile

    corrector = make_corrector(method, load_profile())
    for pose, said in ((np.zeros((10, 3)), "got shape (10, 3)"), (np.zeros((1, 11, 3)), "got shape (1, 11, 3)"),
                       (np.full((11, 3), np.nan), "NaN or infinity")):
        with pytest.raises(ValueError, match=re.escape(said)):
            corrector.step(pose)


