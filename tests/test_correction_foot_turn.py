"""A corrected toe under the raw toes' floor is turned up at the ankle: the least turn, planned over the clip."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.core.lower_body import ANKLE, HEEL, TOE
from kitsuke.correction.foot_turn import (
    _UNDER_COST,
    _UNDER_COST_PER_M,
    FOOT_TURN_RATE_RAD_PER_S,
    PLAN_MARGIN_S,
    TURN_STEP_RAD,
    _cheapest_path,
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
    no_left = PRESENT.copy()
    no_left[TOE["l"]] = False  # the left toe's slot holds a point under the floor, but the source has none
    both = cor.copy()
    both[10:20, TOE["l"]] = cor[10:20, TOE["r"]] + (raw[0, ANKLE["l"]] - raw[0, ANKLE["r"]])
    turn = foot_turn_rotvec_rad(raw, both, no_left, 1 / 30, rate_rad_per_s=None)
    assert not turn[:, 0].any() and turn[10:20, 1].any()


def _lowered(raw: np.ndarray, frames: np.ndarray, depth_m: float = 0.08) -> np.ndarray:
    """A copy of (F, 11, 3) ``raw`` with the right foot lowered by up to ``depth_m`` and back over
    ``frames`` (a half sine), its direction kept."""
    cor = raw.copy()
    foot = [ANKLE["r"], HEEL["r"], TOE["r"]]
    cor[frames[:, None], foot, 1] -= depth_m * np.sin(np.linspace(0.0, np.pi, len(frames) + 2)[1:-1])[:, None]
    return cor


@pytest.mark.parametrize("fps", [30, 120])
def test_the_planned_turn_eases_in_and_out_and_keeps_the_toe_up(fps):
    """The right foot lowered 8 cm and back in 6 frames, its direction kept: the toe needs a turn
    that grows faster than the rate, so the plan starts turning before it is needed."""
    raw = standing_clip(5 * fps)
    frames = np.arange(2 * fps, 2 * fps + 6)
    cor = _lowered(raw, frames)
    turn = foot_turn_rotvec_rad(raw, cor, PRESENT, 1 / fps)
    out = turn_feet(cor, turn)
    floor = raw[0, TOE["r"], 1]
    assert (out[:, TOE["r"], 1] >= floor - 1e-9).all()
    need = np.linalg.norm(foot_turn_rotvec_rad(raw, cor, PRESENT, 1 / fps, rate_rad_per_s=None)[:, 1], axis=1)
    angle = np.linalg.norm(turn[:, 1], axis=1)
    assert (angle >= need - 1e-9).all()
    first, last = np.flatnonzero(need)[[0, -1]]
    assert angle[first - 1] > 0.0 and angle[last + 1] > 0.0  # turned early and let go late
    margin = int(np.ceil(PLAN_MARGIN_S * fps))
    assert not turn[: first - margin - 1].any() and not turn[last + margin + 2:].any()
    on_floor = angle <= need + TURN_STEP_RAD  # where the path runs along the floor: exactly there
    np.testing.assert_allclose(out[on_floor & (need > 0), TOE["r"], 1], floor, atol=1e-9)
    assert _foot_steps_rad(out).max() <= 1.05 * FOOT_TURN_RATE_RAD_PER_S / fps  # the un-turned foot does not turn


def test_a_clip_shorter_than_the_plans_margin_is_planned_as_within_a_longer_one():
    """20 frames, the foot lowered on the last 4: the same turns as with 40 standing frames before."""
    short = standing_clip(20)
    cor = _lowered(short, np.arange(16, 20), 0.2)
    turn = foot_turn_rotvec_rad(short, cor, PRESENT, 1 / 30)
    assert turn[:10].any()  # eased in from well before
    longer = np.concatenate([standing_clip(40), short])
    cor_longer = np.concatenate([standing_clip(40), cor])
    np.testing.assert_allclose(foot_turn_rotvec_rad(longer, cor_longer, PRESENT, 1 / 30)[40:], turn, atol=1e-12)


def test_the_correctors_own_fast_swing_is_not_paid_for():
    """The foot pointed down and back in a third of a second, 18 deg a frame (540 deg/s) by the
    corrector: the plan turns exactly the least on every frame (the toe held on the floor), where
    paying for that swing's speed would have it turn early and let go late."""
    raw = standing_clip(90)
    frames = np.arange(40, 50)
    cor = pointed(raw, frames, 0.15 * np.sin(np.linspace(0.0, np.pi, 10)))
    need = foot_turn_rotvec_rad(raw, cor, PRESENT, 1 / 30, rate_rad_per_s=None)
    np.testing.assert_allclose(foot_turn_rotvec_rad(raw, cor, PRESENT, 1 / 30), need, atol=1e-9)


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


def test_toe_floor_is_where_the_lower_raw_toe_stood():
    raw = np.zeros((4, 11, 3))
    raw[:, TOE["l"], 1] = [0.03, 0.05, 0.01, 0.04]
    raw[:, TOE["r"], 1] = [0.04, 0.02, 0.06, 0.05]
    present = PRESENT.copy()
    np.testing.assert_allclose(toe_floor_m(raw, present, 1.0), [0.02, 0.01, 0.01, 0.01])  # a frame either side
    present[TOE["l"]] = False
    np.testing.assert_allclose(toe_floor_m(raw, present, 1.0), [0.02, 0.02, 0.02, 0.05])
    present[TOE["r"]] = False
    assert np.all(toe_floor_m(raw, present, 1.0) == -np.inf)  # no toes: nothing to hold


class _AllPairs:
    """``_cheapest_path``'s prices written out in numpy, every pair of states (n + 1 of them) a frame."""

    def __init__(self, ankle_y, reach, top, floor, fixed, allow, rate_cost, dt, n):
        self.ankle_y, self.reach, self.top, self.floor, self.fixed = ankle_y, reach, top, floor, fixed
        self.allow, self.rate_cost, self.dt, self.n = allow, rate_cost, dt, n
        self.psi = np.arange(n) * 2 * np.pi / n - np.pi

    def frame(self, t):
        """(n + 1,) each state's own price on frame t."""
        psi, n = self.psi, self.n
        under = np.append(self.floor[t] - self.ankle_y[t] - self.reach[t] * np.cos(psi),
                          self.floor[t] - self.ankle_y[t] - self.reach[t] * np.cos(self.top[t]))
        turn = np.append(np.abs((psi + self.top[t] + np.pi) % (2 * np.pi) - np.pi), 0.0)
        c = self.dt * (turn + np.where(under > 1e-9, _UNDER_COST + _UNDER_COST_PER_M * under, 0.0))
        if self.fixed[t]:
            c[:n] = np.inf
        return c

    def step(self, t):
        """(n + 1, n + 1) the price of going from each state on frame t - 1 to each on frame t."""
        n = self.n
        before, now = np.append(self.psi, -self.top[t - 1]), np.append(self.psi, -self.top[t])
        d = np.abs((now[None, :] - before[:, None] + np.pi) % (2 * np.pi) - np.pi)
        k = np.abs(np.arange(n)[None] - np.arange(n)[:, None])
        d[:n, :n] = np.minimum(k, n - k) * 2 * np.pi / n  # exact on the grid
        return self.rate_cost * self.dt * np.maximum(0.0, d / self.dt - self.allow[t]) ** 2

    def cheapest(self):
        """The final costs (n + 1,) of the all-pairs Viterbi."""
        cost = self.frame(0)
        for t in range(1, len(self.top)):
            cost = (cost[:, None] + self.step(t)).min(axis=0) + self.frame(t)
        return cost

    def path_cost(self, path):
        return self.frame(0)[path[0]] + sum(self.step(t)[path[t - 1], path[t]] + self.frame(t)[path[t]]
                                            for t in range(1, len(path)))


def test_the_plans_viterbi_is_the_cheapest_path_over_every_pair_of_angles():
    """The running minimum and envelopes of parabolas give the all-pairs Viterbi's costs, and each
    end's back pointers trace a path of that cost; with held frames, toes no angle lifts, free
    steps of any size, a single frame."""
    rng = np.random.default_rng(5)
    for trial in range(60):
        n = int(rng.integers(24, 80))
        t_count = 1 if trial == 0 else int(rng.integers(2, 25))
        dt = float(rng.choice([1 / 30, 1 / 120]))
        top = rng.uniform(-np.pi, np.pi, t_count)
        reach, ankle_y = rng.uniform(0.05, 0.2, t_count), rng.uniform(0.02, 0.2, t_count)
        floor = ankle_y + rng.uniform(-0.25, 0.1, t_count)  # some frames no angle lifts the toe to
        fixed = rng.random(t_count) < 0.15
        allow = rng.uniform(0.0, 1.0, t_count) * np.pi / dt * float(rng.choice([0.05, 0.3, 1.5]))
        rate_cost = float(rng.choice([0.1, 1.0, 10.0]))
        args = (ankle_y, reach, top, floor, fixed, allow, rate_cost, dt, n)
        got, back = _cheapest_path(*args, _UNDER_COST, _UNDER_COST_PER_M)
        pairs = _AllPairs(*args)
        np.testing.assert_allclose(got, pairs.cheapest(), rtol=1e-9, atol=1e-12)
        for end in rng.choice(n + 1, 5):  # an end's back pointers trace a path of its cost
            path = [int(end)]
            for t in range(t_count - 1, 0, -1):
                path.append(int(back[t, path[-1]]))
            assert pairs.path_cost(path[::-1]) == pytest.approx(got[end], rel=1e-9, abs=1e-12)


def _toe_at(raw, frames, angle_rad, drop_m=-0.05, side="r"):
    """``raw`` with ``side``'s toe turned out by ``angle_rad`` (from forward +Z toward lateral +X)
    on ``frames``, 0.9 of the foot's length across the floor and ``drop_m`` down."""
    length = np.linalg.norm(raw[0, TOE[side]] - raw[0, ANKLE[side]])
    out = raw.copy()
    out[frames, TOE[side]] = raw[frames, ANKLE[side]] + [np.sin(angle_rad) * length * 0.9, drop_m,
                                                         np.cos(angle_rad) * length * 0.9]
    return out


def test_foot_headings_average_round_the_circle_and_skip_a_foot_seen_end_on():
    """Turned out +170° on half the frames and -170° on the others, the foot points backwards
    (a circular mean; the two angles' arithmetic mean, 0°, is forwards). A toe straight under
    its ankle on other frames (its floor direction noise) does not move a 30° turn-out."""
    raw = standing_clip(40)
    back = _toe_at(_toe_at(raw, slice(0, 20), np.radians(170.0)), slice(20, 40), np.radians(-170.0))
    np.testing.assert_allclose(foot_headings(back, PRESENT)[:, 1], np.tile([0.0, 0.0, -1.0], (40, 1)), atol=1e-12)
    rng = np.random.default_rng(5)
    out = _toe_at(raw, slice(0, 20), np.radians(30.0))
    length = np.linalg.norm(raw[0, TOE["r"]] - raw[0, ANKLE["r"]])
    for f in range(20, 40):  # nearly straight down, a little to any side: under the flat-foot share
        a = rng.uniform(0.0, 2.0 * np.pi)
        out[f, TOE["r"]] = raw[f, ANKLE["r"]] + length * np.array([0.1 * np.sin(a), -0.99, 0.1 * np.cos(a)])
    np.testing.assert_allclose(foot_headings(out, PRESENT)[:, 1],
                               np.tile([np.sin(np.radians(30.0)), 0.0, np.cos(np.radians(30.0))], (40, 1)), atol=1e-12)


def test_a_foot_without_a_toe_in_the_source_heads_forward():
    """A source with no right toe: whatever its slot holds, the right foot heads forward; the
    left, with its toe, follows its own turn-out."""
    raw = _toe_at(_toe_at(standing_clip(10), slice(None), np.radians(-60.0)), slice(None), np.radians(40.0), side="l")
    present = PRESENT.copy()
    present[TOE["r"]] = False
    heading = foot_headings(raw, present)
    np.testing.assert_allclose(heading[:, 1], np.tile([0.0, 0.0, 1.0], (10, 1)), atol=1e-12)
    np.testing.assert_allclose(heading[:, 0], np.tile([np.sin(np.radians(40.0)), 0.0, np.cos(np.radians(40.0))],
                                                      (10, 1)), atol=1e-12)


def test_turn_feet_turns_heel_and_toe_about_the_ankle_on_the_frames_turned():
    from scipy.spatial.transform import Rotation

    pos = standing_clip(3)
    rv = np.zeros((3, 2, 3))
    rv[1, 0] = [0.3, 0.1, 0.0]
    out = turn_feet(pos, rv)
    r = Rotation.from_rotvec(rv[1, 0])
    for slot in (HEEL["l"], TOE["l"]):
        np.testing.assert_allclose(out[1, slot], pos[1, ANKLE["l"]] + r.apply(pos[1, slot] - pos[1, ANKLE["l"]]),
                                   atol=1e-12)
    np.testing.assert_array_equal(np.delete(out, 1, axis=0), np.delete(pos, 1, axis=0))
    np.testing.assert_array_equal(out[1, [ANKLE["l"], HEEL["r"], TOE["r"]]], pos[1, [ANKLE["l"], HEEL["r"], TOE["r"]]])
