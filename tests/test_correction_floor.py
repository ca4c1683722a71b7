"""Feet kept above the floor: the knee bends, bones keep their lengths."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.core.lower_body import ANKLE, HEEL, KNEE, PELVIS, TOE, LowerBody
from kitsuke.correction.floor import (
    ankle_floor_m,
    floor_fix,
    floor_lift_m,
    keep_feet_above_floor,
    rate_limited,
)
from tests.feet import pointed, standing_clip, standing_pose


def test_a_standing_pose_is_untouched():
    p = standing_pose(0.92)
    out, changed = keep_feet_above_floor(p)
    assert not changed
    np.testing.assert_array_equal(out, p)


def test_a_foot_under_the_floor_is_lifted_by_bending_the_knee():
    p = standing_pose(0.80)  # ankles at -0.04: 11 cm too low
    out, changed = keep_feet_above_floor(p, ankle_height_m=0.07)
    assert changed
    for s in "lr":
        assert out[ANKLE[s], 1] == pytest.approx(0.07, abs=1e-9)
        for j in (ANKLE[s], HEEL[s], TOE[s]):  # the shank and foot turn rigidly about the knee
            assert np.linalg.norm(out[j] - out[KNEE[s]]) == pytest.approx(np.linalg.norm(p[j] - p[KNEE[s]]), abs=1e-12)
        np.testing.assert_array_equal(out[KNEE[s]], p[KNEE[s]])
        # turned about the lateral axis: no sideways move
        assert out[ANKLE[s], 0] == pytest.approx(p[ANKLE[s], 0], abs=1e-12)


def test_a_knee_too_low_lifts_the_ankle_as_far_as_it_goes():
    p = standing_pose(0.30)  # knee at -0.12
    out, changed = keep_feet_above_floor(p)
    assert changed
    assert out[ANKLE["l"], 1] > p[ANKLE["l"], 1] + 0.5


def test_the_knee_bends_backwards_as_in_kneeling():
    p = standing_pose(0.80)
    out, _ = keep_feet_above_floor(p)
    # forward is +Z here (lateral +X, up +Y): the lifted feet go behind the knees
    for s in "lr":
        assert out[ANKLE[s], 2] < p[ANKLE[s], 2] - 0.1


def test_floor_lift_raises_a_frame_to_the_floor_the_raw_ankles_stood_on():
    raw = np.zeros((4, 11, 3))
    raw[:, ANKLE["l"], 1] = [0.10, 0.12, 0.08, 0.09]
    raw[:, ANKLE["r"], 1] = [0.11, 0.13, 0.30, 0.09]
    # a frame a second: no dip is brief, the floor is the lowest stood within a frame either side
    np.testing.assert_allclose(ankle_floor_m(raw, 1.0), [0.10, 0.08, 0.08, 0.08])
    cor = raw.copy()
    cor[:, ANKLE["r"], 1] = [0.04, 0.13, 0.30, 0.09]  # frame 0: 6 cm under its floor; the rest not
    cor[2, ANKLE["l"], 1] = -0.02
    np.testing.assert_allclose(floor_lift_m(raw, cor, 1.0, rate_share=None), [0.06, 0.0, 0.10, 0.0])  # the need
    assert not floor_lift_m(raw, raw, 1.0).any()  # the raw motion is never raised
    # the raw pelvis moves 2 cm a frame at most: the lift changes by at most 1 cm a frame
    raw[:, PELVIS, 0] = [0.0, 0.02, 0.03, 0.03]
    np.testing.assert_allclose(floor_lift_m(raw, cor, 1.0), [0.08, 0.09, 0.10, 0.09])


def test_rate_limited_is_the_least_lift_of_bounded_slope():
    rng = np.random.default_rng(3)
    need = np.where(rng.random(200) < 0.1, rng.random(200) * 0.2, 0.0)
    lift = rate_limited(need, 0.01)
    assert (lift >= need - 1e-12).all() and np.abs(np.diff(lift)).max() <= 0.01 + 1e-12
    brute = np.array([max(need[s] - 0.01 * abs(t - s) for s in range(200)) for t in range(200)])
    np.testing.assert_allclose(lift, brute, atol=1e-12)  # the least such: the need's cones
    np.testing.assert_array_equal(rate_limited(need, 0.0), np.full(200, need.max()))


def test_floor_fix_lifts_then_turns():
    raw = standing_clip() + np.arange(40)[:, None, None] * [0.0, 0.0, 0.01]  # walking 1 cm a frame: lifts by 0.5 at most
    cor = pointed(raw, np.arange(10, 20), np.full(10, 0.15))
    cor[30:35] -= [0.0, 0.05, 0.0]  # the whole body 5 cm too low
    fix = floor_fix(LowerBody(raw, np.ones(11, dtype=bool), 1 / 30), cor)
    assert fix.lifted[30:35].all() and not fix.lifted[:20].any()
    assert fix.turned[10:20, 1].all() and not fix.turned[:, 0].any()
    assert 0.0 < fix.largest_turn_deg < 90.0
    out = fix.apply(cor)
    np.testing.assert_allclose(out[30:35, PELVIS, 1], raw[30:35, PELVIS, 1], atol=1e-9)
    assert (out[:, TOE["r"], 1] >= raw[0, TOE["r"], 1] - 1e-9).all()


def test_a_knee_far_under_the_floor_turns_its_shank_straight_up():
    """The knee 40 cm under the floor, more than a shank below where the ankle should be: the
    ankle goes as high as the shank reaches, straight above the knee (no acos of more than 1)."""
    p = standing_pose(0.02)
    out, changed = keep_feet_above_floor(p)
    assert changed
    for s in "lr":
        shank = np.linalg.norm(p[ANKLE[s]] - p[KNEE[s]])
        assert out[ANKLE[s], 1] == pytest.approx(p[KNEE[s], 1] + shank, abs=1e-9)


def test_a_one_frame_clip_is_lifted_by_its_need():
    """One frame has no step to bound the lift's rate by: the lift is the need itself."""
    raw = np.repeat(standing_pose(0.92)[None], 1, axis=0)
    cor = raw.copy()
    cor[:, ANKLE["l"], 1] -= 0.05
    np.testing.assert_allclose(floor_lift_m(raw, cor, 1 / 30), [0.05], atol=1e-12)


def test_a_fix_reports_its_frames_and_largest_lift_and_turn():
    """Worked out by hand: two frames raised (5 cm and 4 mm), one frame with a foot turned 0.2 rad and
    another with both, the larger 0.5 rad (28.6°)."""
    from kitsuke.correction.floor import FloorFix

    turns = np.zeros((5, 2, 3))
    turns[1, 0] = [0.2, 0.0, 0.0]
    turns[3, 0] = [0.0, 0.3, 0.0]
    turns[3, 1] = [0.3, 0.0, 0.4]
    fix = FloorFix(np.array([0.0, 0.05, 0.0, 0.0, 0.004]), turns)
    assert fix.lifted.tolist() == [False, True, False, False, True]
    assert fix.largest_turn_deg == pytest.approx(np.degrees(0.5))
    assert fix.to_dict() == {"raised_frames": 2, "largest_lift_m": 0.05, "turned_frames": 2,
                             "largest_turn_deg": round(float(np.degrees(0.5)), 1)}
