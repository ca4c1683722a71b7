"""Feet kept above the floor: the knee bends, bones keep their lengths."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.core.lower_body import ANKLE, HEEL, HIP, KNEE, PELVIS, TOE, LowerBody
from kitsuke.correction.floor import (
    ankle_floor_m,
    floor_fix,
    floor_lift_m,
    foot_headings,
    foot_turn_rotvec_rad,
    keep_feet_above_floor,
    rate_limited,
    toe_floor_m,
    turn_feet,
)


def _pose(pelvis_y: float, ankle_drop: float = 0.42) -> np.ndarray:
    p = np.zeros((11, 3))
    for s, x in (("l", 0.1), ("r", -0.1)):
        p[HIP[s]] = [x, pelvis_y, 0.0]
        p[KNEE[s]] = [x, pelvis_y - 0.42, 0.02]
        p[ANKLE[s]] = [x, pelvis_y - 0.42 - ankle_drop, 0.0]
        p[HEEL[s]] = p[ANKLE[s]] + [0.0, -0.05, -0.05]
        p[TOE[s]] = p[ANKLE[s]] + [0.0, -0.05, 0.15]
    p[PELVIS] = [0.0, pelvis_y, 0.0]
    return p


def test_a_standing_pose_is_untouched():
    p = _pose(0.92)
    out, changed = keep_feet_above_floor(p)
    assert not changed
    np.testing.assert_array_equal(out, p)


def test_a_foot_under_the_floor_is_lifted_by_bending_the_knee():
    p = _pose(0.80)  # ankles at -0.04: 11 cm too low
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
    p = _pose(0.30)  # knee at -0.12
    out, changed = keep_feet_above_floor(p)
    assert changed
    assert out[ANKLE["l"], 1] > p[ANKLE["l"], 1] + 0.5


def test_the_knee_bends_backwards_as_in_kneeling():
    p = _pose(0.80)
    out, _ = keep_feet_above_floor(p)
    # forward is +Z here (lateral +X, up +Y): the lifted feet go behind the knees
    for s in "lr":
        assert out[ANKLE[s], 2] < p[ANKLE[s], 2] - 0.1


def test_floor_lift_raises_a_frame_to_the_lowest_the_raw_ankles_have_been_so_far():
    raw = np.zeros((4, 11, 3))
    raw[:, ANKLE["l"], 1] = [0.10, 0.12, 0.08, 0.09]
    raw[:, ANKLE["r"], 1] = [0.11, 0.10, 0.30, 0.09]
    np.testing.assert_allclose(ankle_floor_m(raw), [0.10, 0.10, 0.08, 0.08])  # causal: frame 0 knows only itself
    cor = raw.copy()
    cor[:, ANKLE["r"], 1] = [0.04, 0.10, 0.30, 0.09]  # frame 0: 6 cm under its floor; the rest not
    cor[2, ANKLE["l"], 1] = -0.02
    np.testing.assert_allclose(floor_lift_m(raw, cor, rate_share=None), [0.06, 0.0, 0.10, 0.0])  # the need
    assert not floor_lift_m(raw, raw).any()  # the raw motion is never raised
    # the raw pelvis moves 2 cm a frame at most: the lift changes by at most 1 cm a frame
    raw[:, PELVIS, 0] = [0.0, 0.02, 0.03, 0.03]
    np.testing.assert_allclose(floor_lift_m(raw, cor), [0.08, 0.09, 0.10, 0.09])


def test_rate_limited_is_the_least_lift_of_bounded_slope():
    rng = np.random.default_rng(3)
    need = np.where(rng.random(200) < 0.1, rng.random(200) * 0.2, 0.0)
    lift = rate_limited(need, 0.01)
    assert (lift >= need - 1e-12).all() and np.abs(np.diff(lift)).max() <= 0.01 + 1e-12
    brute = np.array([max(need[s] - 0.01 * abs(t - s) for s in range(200)) for t in range(200)])
    np.testing.assert_allclose(lift, brute, atol=1e-12)  # the least such: the need's cones
    np.testing.assert_array_equal(rate_limited(need, 0.0), np.full(200, need.max()))


def _clip(n: int = 40) -> np.ndarray:
    return np.repeat(_pose(0.92)[None], n, axis=0)  # toes 3 cm above the floor, pointing +Z (forward)


def _pointed(raw: np.ndarray, frames: np.ndarray, drop_m: np.ndarray) -> np.ndarray:
    """The right foot pointed down by ``drop_m`` on ``frames``, its length kept."""
    cor = raw.copy()
    length = np.linalg.norm(raw[0, TOE["r"]] - raw[0, ANKLE["r"]])
    for f, d in zip(frames, drop_m):
        cor[f, TOE["r"]] = raw[f, ANKLE["r"]] + [0.0, -d, np.sqrt(length**2 - d**2)]
    return cor


def test_a_toe_pointed_into_the_floor_is_turned_up_to_where_the_raw_toes_stood():
    raw = _clip()
    cor = _pointed(raw, np.arange(10, 20), np.full(10, 0.15))  # toe 7 cm under, 10 under the raw toes
    present = np.ones(11, dtype=bool)
    turn = foot_turn_rotvec_rad(raw, cor, present, 1 / 30, rate_rad_per_s=None)
    out = turn_feet(cor, turn)
    np.testing.assert_allclose(out[10:20, TOE["r"], 1], raw[0, TOE["r"], 1], atol=1e-9)  # the least turn: just there
    assert out[10, TOE["r"], 2] > cor[10, TOE["r"], 2]  # toe forward and up, not back under the heel
    assert not turn[:10].any() and not turn[20:].any() and not turn[:, 0].any()  # nothing else turned
    np.testing.assert_allclose(np.linalg.norm(out[:, TOE["r"]] - out[:, ANKLE["r"]], axis=1),
                               np.linalg.norm(cor[:, TOE["r"]] - cor[:, ANKLE["r"]], axis=1), atol=1e-12)
    np.testing.assert_array_equal(np.delete(out, [HEEL["r"], TOE["r"]], axis=1), np.delete(cor, [HEEL["r"], TOE["r"]], axis=1))
    assert not foot_turn_rotvec_rad(raw, raw, present, 1 / 30).any()  # the raw feet are never turned
    no_toes = present.copy()
    no_toes[[TOE["l"], TOE["r"]]] = False
    assert not foot_turn_rotvec_rad(raw, cor, no_toes, 1 / 30).any()  # nothing to turn by


def test_the_toe_turn_changes_by_at_most_its_rate_and_still_keeps_the_toe_up():
    raw = _clip(60)
    frames = np.arange(25, 35)
    cor = _pointed(raw, frames, 0.15 * np.sin(np.linspace(0.0, np.pi, 10)))  # pointed down and back in a third of a second
    rate = np.radians(200.0)
    turn = foot_turn_rotvec_rad(raw, cor, np.ones(11, dtype=bool), 1 / 30, rate_rad_per_s=rate)
    angle = np.linalg.norm(turn[:, 1], axis=1)
    assert np.abs(np.diff(angle)).max() <= rate / 30 + 1e-9
    need = np.linalg.norm(foot_turn_rotvec_rad(raw, cor, np.ones(11, dtype=bool), 1 / 30, rate_rad_per_s=None)[:, 1], axis=1)
    assert (angle >= need - 1e-9).all() and (angle > need + 1e-3).any()  # spread: turned early and let go late
    out = turn_feet(cor, turn)
    assert (out[:, TOE["r"], 1] >= raw[0, TOE["r"], 1] - 1e-9).all()


def test_foot_headings_follow_each_foots_turn_out():
    raw = _clip()
    turn_out = np.radians(30.0)  # the right foot points out, towards -X (the body's right)
    length = np.linalg.norm(raw[0, TOE["r"]] - raw[0, ANKLE["r"]])
    raw[:, TOE["r"]] = raw[:, ANKLE["r"]] + [-np.sin(turn_out) * length * 0.9, -0.05, np.cos(turn_out) * length * 0.9]
    heading = foot_headings(raw, np.ones(11, dtype=bool))
    np.testing.assert_allclose(heading[:, 0], np.tile([0.0, 0.0, 1.0], (len(raw), 1)), atol=1e-12)  # left: straight
    np.testing.assert_allclose(heading[:, 1], np.tile([-np.sin(turn_out), 0.0, np.cos(turn_out)], (len(raw), 1)),
                               atol=1e-12)


def test_floor_fix_lifts_then_turns():
    raw = _clip() + np.arange(40)[:, None, None] * [0.0, 0.0, 0.01]  # walking 1 cm a frame: lifts by 0.5 at most
    cor = _pointed(raw, np.arange(10, 20), np.full(10, 0.15))
    cor[30:35] -= [0.0, 0.05, 0.0]  # the whole body 5 cm too low
    fix = floor_fix(LowerBody(raw, np.ones(11, dtype=bool), 1 / 30), cor)
    assert fix.lifted[30:35].all() and not fix.lifted[:20].any()
    assert fix.turned[10:20, 1].all() and not fix.turned[:, 0].any()
    assert 0.0 < fix.largest_turn_deg < 90.0
    out = fix.apply(cor)
    np.testing.assert_allclose(out[30:35, PELVIS, 1], raw[30:35, PELVIS, 1], atol=1e-9)
    assert (out[:, TOE["r"], 1] >= raw[0, TOE["r"], 1] - 1e-9).all()


def test_toe_floor_is_the_lowest_either_raw_toe_has_been_so_far():
    raw = np.zeros((4, 11, 3))
    raw[:, TOE["l"], 1] = [0.03, 0.05, 0.01, 0.04]
    raw[:, TOE["r"], 1] = [0.04, 0.02, 0.06, 0.05]
    present = np.ones(11, dtype=bool)
    np.testing.assert_allclose(toe_floor_m(raw, present), [0.03, 0.02, 0.01, 0.01])
    present[TOE["l"]] = False
    np.testing.assert_allclose(toe_floor_m(raw, present), [0.04, 0.02, 0.02, 0.02])
    present[TOE["r"]] = False
    assert np.all(toe_floor_m(raw, present) == -np.inf)  # no toes: nothing to hold
