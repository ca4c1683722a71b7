"""A corrected toe under the raw toes' floor is turned up at the ankle: the least turn, planned over the clip."""

from __future__ import annotations

import numpy as np

from kitsuke.core.lower_body import ANKLE, HEEL, TOE
from kitsuke.correction.foot_turn import (
    FOOT_TURN_RATE_RAD_PER_S,
    PLAN_MARGIN_S,
    TURN_STEP_RAD,
    foot_headings,
    foot_turn_rotvec_rad,
    toe_floor_m,
    turn_feet,
)
from tests.feet import pointed, standing_clip

PRESENT = np.ones(11, dtype=bool)


def _foot_steps_rad(positions_m: np.ndarray) -> np.ndarray:
    """(F - 1,) the right foot's (ankle to toe) turn from each frame to the next, radians."""
    v = positions_m[:, TOE["r"]] - positions_m[:, ANKLE["r"]]
    u = v / np.linalg.norm(v, axis=1, keepdims=True)
    return np.arccos(np.clip(np.einsum("ij,ij->i", u[1:], u[:-1]), -1.0, 1.0))


def test_a_toe_pointed_into_the_floor_is_turned_up_to_where_the_raw_toes_stood():
    raw = standing_clip()
    cor = pointed(raw, np.arange(10, 20), np.full(10, 0.15))  # toe 7 cm under, 10 under the raw toes
    turn = foot_turn_rotvec_rad(raw, cor, PRESENT, 1 / 30, rate_rad_per_s=None)
    out = turn_feet(cor, turn)
    np.testing.assert_allclose(out[10:20, TOE["r"], 1], raw[0, TOE["r"], 1], atol=1e-9)  # the least turn: just there
    assert out[10, TOE["r"], 2] > cor[10, TOE["r"], 2]  # toe forward and up, not back under the heel
    assert not turn[:10].any() and not turn[20:].any() and not turn[:, 0].any()  # nothing else turned
    np.testing.assert_allclose(np.linalg.norm(out[:, TOE["r"]] - out[:, ANKLE["r"]], axis=1),
                               np.linalg.norm(cor[:, TOE["r"]] - cor[:, ANKLE["r"]], axis=1), atol=1e-12)
    np.testing.assert_array_equal(np.delete(out, [HEEL["r"], TOE["r"]], axis=1), np.delete(cor, [HEEL["r"], TOE["r"]], axis=1))
    assert not foot_turn_rotvec_rad(raw, raw, PRESENT, 1 / 30).any()  # the raw feet are never turned
    no_toes = PRESENT.copy()
    no_toes[[TOE["l"], TOE["r"]]] = False
    assert not foot_turn_rotvec_rad(raw, cor, no_toes, 1 / 30).any()  # nothing to turn by


def test_the_planned_turn_eases_in_and_out_and_keeps_the_toe_up():
    """The right foot lowered 8 cm and back in a quarter of a second, its direction kept: the toe
    needs a turn that grows faster than the rate, so the plan starts turning before it is needed."""
    raw = standing_clip(150)
    frames = np.arange(60, 66)
    cor = raw.copy()
    foot = [ANKLE["r"], HEEL["r"], TOE["r"]]
    cor[frames[:, None], foot, 1] -= 0.08 * np.sin(np.linspace(0.0, np.pi, 8)[1:-1])[:, None]
    turn = foot_turn_rotvec_rad(raw, cor, PRESENT, 1 / 30)
    out = turn_feet(cor, turn)
    floor = raw[0, TOE["r"], 1]
    assert (out[:, TOE["r"], 1] >= floor - 1e-9).all()
    need = np.linalg.norm(foot_turn_rotvec_rad(raw, cor, PRESENT, 1 / 30, rate_rad_per_s=None)[:, 1], axis=1)
    angle = np.linalg.norm(turn[:, 1], axis=1)
    assert (angle >= need - 1e-9).all()
    first, last = np.flatnonzero(need)[[0, -1]]
    assert angle[first - 1] > 0.0 and angle[last + 1] > 0.0  # turned early and let go late
    margin = int(np.ceil(PLAN_MARGIN_S * 30))
    assert not turn[: first - margin - 1].any() and not turn[last + margin + 2:].any()
    assert np.isclose(out[frames, TOE["r"], 1], floor, atol=1e-9).any()  # the least, exactly, where it runs along the floor
    assert _foot_steps_rad(out).max() <= FOOT_TURN_RATE_RAD_PER_S / 30 + 1e-9  # the un-turned foot does not turn


def test_a_foot_pointing_straight_down_keeps_one_way_of_turning():
    """A foot swung to point straight down, leaning a little forward and then a little back: turned
    frame by frame the shorter way, it flips over (toe forward-up, then back-up); planned, it
    turns one way throughout and no faster than the plan's rate."""
    raw = standing_clip(120)
    frames = np.arange(40, 80)
    length = np.linalg.norm(raw[0, TOE["r"]] - raw[0, ANKLE["r"]])
    lean = np.radians(np.linspace(6.0, -6.0, len(frames)))
    cor = pointed(raw, frames, length * np.cos(lean), length * np.sin(lean))
    greedy = turn_feet(cor, foot_turn_rotvec_rad(raw, cor, PRESENT, 1 / 30, rate_rad_per_s=None))
    planned = turn_feet(cor, foot_turn_rotvec_rad(raw, cor, PRESENT, 1 / 30))
    floor = raw[0, TOE["r"], 1]
    assert (greedy[:, TOE["r"], 1] >= floor - 1e-9).all() and (planned[:, TOE["r"], 1] >= floor - 1e-9).all()
    assert _foot_steps_rad(greedy).max() > np.radians(90.0)  # the flip
    ahead = planned[frames, TOE["r"], 2] - planned[frames, ANKLE["r"], 2]
    assert (ahead > 0).all() or (ahead < 0).all()
    own = _foot_steps_rad(cor)
    assert (_foot_steps_rad(planned) <= np.maximum(own, FOOT_TURN_RATE_RAD_PER_S / 30) + TURN_STEP_RAD + 1e-9).all()


def test_foot_headings_follow_each_foots_turn_out():
    raw = standing_clip()
    turn_out = np.radians(30.0)  # the right foot points out, towards -X (the body's right)
    length = np.linalg.norm(raw[0, TOE["r"]] - raw[0, ANKLE["r"]])
    raw[:, TOE["r"]] = raw[:, ANKLE["r"]] + [-np.sin(turn_out) * length * 0.9, -0.05, np.cos(turn_out) * length * 0.9]
    heading = foot_headings(raw, PRESENT)
    np.testing.assert_allclose(heading[:, 0], np.tile([0.0, 0.0, 1.0], (len(raw), 1)), atol=1e-12)  # left: straight
    np.testing.assert_allclose(heading[:, 1], np.tile([-np.sin(turn_out), 0.0, np.cos(turn_out)], (len(raw), 1)),
                               atol=1e-12)


def test_toe_floor_is_the_lowest_either_raw_toe_has_been_so_far():
    raw = np.zeros((4, 11, 3))
    raw[:, TOE["l"], 1] = [0.03, 0.05, 0.01, 0.04]
    raw[:, TOE["r"], 1] = [0.04, 0.02, 0.06, 0.05]
    present = PRESENT.copy()
    np.testing.assert_allclose(toe_floor_m(raw, present), [0.03, 0.02, 0.01, 0.01])
    present[TOE["l"]] = False
    np.testing.assert_allclose(toe_floor_m(raw, present), [0.04, 0.02, 0.02, 0.02])
    present[TOE["r"]] = False
    assert np.all(toe_floor_m(raw, present) == -np.inf)  # no toes: nothing to hold
