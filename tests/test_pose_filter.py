"""One Euro landmark smoother: jitter at rest, lag on a kick, visibility holds, NaN, time."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.pose.filter import DEFAULT, LandmarkSmoother, OneEuroParams

FPS = 30.0
NOISE_M = 0.008  # MediaPipe world-landmark jitter of a still leg, per axis
SEEDS = range(24)


def _jitter_reduction(params: OneEuroParams, seeds=SEEDS, n_frames: int = 300) -> float:
    """Raw / filtered std of a still joint with Gaussian noise (after a 1 s warm-up)."""
    ratios = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        true = np.array([0.1, 0.1, 0.05])
        raw = true + rng.normal(0.0, NOISE_M, (n_frames, 3))
        f = LandmarkSmoother(params)
        out = np.array([f(raw[i : i + 1], i / FPS)[0] for i in range(n_frames)])
        ratios.append((raw[30:] - true).std() / (out[30:] - true).std())
    return float(np.mean(ratios))


def _smoothstep(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def _kick(params: OneEuroParams, seeds=SEEDS, rise_m: float = 0.6, ramp_s: float = 0.25):
    """Lag (frames) at the 50 % crossing and overshoot (m) of an ankle kick with noise.

    The ankle rests 1 s, rises ``rise_m`` along a smoothstep in ``ramp_s`` (peak
    speed 1.5 rise / ramp = 3.6 m/s), then rests 0.5 s; the ramp starts at a
    random phase between frames. Returns (mean lag, worst lag, mean overshoot).
    """
    direction = np.array([0.0, 0.6, 0.8])  # forward and up
    lags, overs = [], []
    for seed in seeds:
        rng = np.random.default_rng(1000 + seed)
        t0 = 1.0 + rng.uniform(0.0, 1.0 / FPS)
        t = np.arange(int((1.0 + ramp_s + 0.5) * FPS)) / FPS
        s = rise_m * _smoothstep((t - t0) / ramp_s)
        raw = np.array([0.1, 0.1, 0.0]) + s[:, None] * direction
        raw = raw + rng.normal(0.0, NOISE_M, raw.shape)
        f = LandmarkSmoother(params)
        out = np.array([f(raw[i : i + 1], t[i])[0] for i in range(t.size)])
        proj = (out - [0.1, 0.1, 0.0]) @ direction
        crossed = np.flatnonzero(proj >= rise_m / 2)
        if crossed.size == 0:
            lags.append(np.inf)
            continue
        k = int(crossed[0])
        t_cross = t[k - 1] + (rise_m / 2 - proj[k - 1]) / (proj[k] - proj[k - 1]) / FPS
        lags.append((t_cross - (t0 + ramp_s / 2)) * FPS)
        overs.append(proj[t > t0 + ramp_s].max() - rise_m)
    return float(np.mean(lags)), float(np.max(lags)), float(np.mean(overs)) if overs else np.nan


def test_default_still_leg_jitter_drops_4x():
    assert _jitter_reduction(DEFAULT) >= 4.0


def test_default_kick_lags_at_most_1_5_frames():
    lag_mean, lag_worst, overshoot_m = _kick(DEFAULT)
    assert lag_mean <= 1.5
    assert lag_worst <= 2.0
    assert overshoot_m < 0.015


def test_a_plain_low_pass_meeting_the_jitter_goal_lags_a_kick():
    """beta = 0 (fixed 0.6 Hz cutoff) gets the 4x jitter drop but lags > 5 frames."""
    plain = OneEuroParams(0.6, 0.0)
    assert _jitter_reduction(plain, seeds=range(4)) >= 4.0
    assert _kick(plain, seeds=range(4))[0] > 4.0


def test_first_call_returns_input_and_nan_rows():
    p = np.array([[0.0, 1.0, 2.0], [np.nan, 0.0, 0.0]])
    out = LandmarkSmoother()(p, 0.0)
    np.testing.assert_array_equal(out[0], p[0])
    assert np.isnan(out[1]).all()


def test_low_visibility_joint_is_held_then_released_and_eases_back():
    f = LandmarkSmoother(hold_s=0.5)
    rest = np.array([[0.1, 0.1, 0.0], [0.3, 0.9, 0.0]])
    vis = np.ones(2)
    t = 0.0
    for _ in range(30):
        held_at = f(rest, t, vis)
        t += 1 / FPS
    # a bad estimate: joint 0 thrown 1 m away for 3 frames at visibility 0.1
    thrown = rest + [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    for _ in range(3):
        out = f(thrown, t, np.array([0.1, 1.0]))
        t += 1 / FPS
        assert np.linalg.norm(out[0] - held_at[0]) < 0.01
    # visible again at the true place: no jump, stays put
    out = f(rest, t, vis)
    t += 1 / FPS
    assert np.linalg.norm(out[0] - rest[0]) < 0.01

    # now the joint really moved 0.3 m but stays at low visibility: held for hold_s, then followed
    moved = rest + [[0.3, 0.0, 0.0], [0.0, 0.0, 0.0]]
    t_lost = t - 1 / FPS  # last visible
    outs, times = [], []
    for _ in range(45):
        outs.append(f(moved, t, np.array([0.2, 1.0]))[0])
        times.append(t)
        t += 1 / FPS
    outs, times = np.array(outs), np.array(times)
    during = times - t_lost <= 0.5
    assert np.abs(outs[during, 0] - rest[0, 0]).max() < 1e-12
    after = ~during
    assert outs[after][-1, 0] == pytest.approx(moved[0, 0], abs=0.01)
    # eases: the first released frame does not jump all the way
    step = outs[after][0, 0] - rest[0, 0]
    assert 0.0 < step < 0.25


def test_visible_again_eases_from_the_held_value():
    f = LandmarkSmoother(hold_s=1.0)
    a = np.zeros((1, 3))
    t = 0.0
    for _ in range(10):
        f(a, t)
        t += 1 / FPS
    for _ in range(5):
        out = f(a + 0.5, t, np.array([0.0]))  # unseen move
        t += 1 / FPS
    np.testing.assert_allclose(out, a, atol=1e-12)
    out = f(a + 0.5, t, np.array([1.0]))  # seen again far away
    assert 0.0 < out[0, 0] < 0.5  # continues from the held value, not a jump


def test_nan_joint_is_held_and_others_still_filtered():
    f = LandmarkSmoother()
    p = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    f(p, 0.0)
    q = p.copy()
    q[0] = np.nan
    q[1] += 0.1
    out = f(q, 1 / FPS)
    assert np.isfinite(out).all()
    np.testing.assert_array_equal(out[0], p[0])
    assert 1.0 < out[1, 0] < 1.1
    # a NaN joint never followed into NaN, even after hold_s
    for i in range(2, 40):
        out = f(q, i / FPS)
    np.testing.assert_array_equal(out[0], p[0])


def test_repeated_and_backwards_time_do_not_divide_by_zero():
    f = LandmarkSmoother()
    p = np.array([[0.0, 0.0, 0.0]])
    f(p, 1.0)
    a = f(p + 0.1, 1.1)
    with np.errstate(all="raise"):
        b = f(p + 5.0, 1.1)  # repeated
        c = f(p + 5.0, 0.5)  # backwards
    np.testing.assert_array_equal(b, a)
    np.testing.assert_array_equal(c, a)
    d = f(p + 0.1, 1.2)  # forward again: continues from a, not from the bad frames
    assert np.isfinite(d).all() and abs(d[0, 0] - 0.1) < abs(a[0, 0] - 0.1)


def test_reset_forgets():
    f = LandmarkSmoother()
    f(np.zeros((2, 3)), 0.0)
    f.reset()
    p = np.full((3, 3), 2.0)
    np.testing.assert_array_equal(f(p, 0.0), p)


def test_bad_shapes_and_params_raise():
    f = LandmarkSmoother()
    with pytest.raises(ValueError, match="points_m"):
        f(np.zeros((4, 2)), 0.0)
    with pytest.raises(ValueError, match="visibility"):
        f(np.zeros((4, 3)), 0.0, np.ones(3))
    f(np.zeros((4, 3)), 0.0)
    with pytest.raises(ValueError, match="points_m"):
        f(np.zeros((5, 3)), 0.1)
    with pytest.raises(ValueError):
        OneEuroParams(0.0, 1.0)


def test_a_still_joint_keeps_its_own_cutoff_while_another_swings():
    """One adaptive cutoff per joint: a still, noisy knee keeps its >= 4x jitter drop while the
    other joint swings 30 cm either way at 1 Hz (up to 1.9 m/s) the whole time. A cutoff shared
    by all joints (the fastest one's) opened the still knee's filter to the swing: 2x."""
    ratios = []
    t = np.arange(300) / FPS
    swing = np.stack([0.3 * np.sin(2 * np.pi * t), np.full_like(t, 0.5), np.zeros_like(t)], axis=1)
    true = np.array([0.1, 0.1, 0.05])
    for seed in range(6):
        still = true + np.random.default_rng(seed).normal(0.0, NOISE_M, (t.size, 3))
        f = LandmarkSmoother(DEFAULT)
        out = np.array([f(np.stack([swing[i], still[i]]), t[i])[1] for i in range(t.size)])
        ratios.append((still[30:] - true).std() / (out[30:] - true).std())
    assert np.mean(ratios) >= 4.0, ratios


def test_a_joint_held_in_mid_motion_is_released_at_rest():
    """A joint lost while moving is held with its derivative zeroed: its first step once seen again
    is the One Euro step of a joint at rest, worked out here (derivative low-passed from 0, cutoff
    from that), not one with the swing's old speed in it, which opened the cutoff: 4.4 cm instead
    of 1.6."""
    f = LandmarkSmoother(hold_s=0.5)
    other = np.array([0.3, 0.9, 0.0])
    t = 0.0
    for i in range(30):  # joint 0 swung along x at 1 m/s for 1 s
        out = f(np.stack([[i / FPS, 0.0, 0.0], other]), t)
        t += 1 / FPS
    held = out[0].copy()
    for _ in range(5):  # lost (visibility 0) for 5 frames, within hold_s, its estimate thrown away
        out = f(np.stack([[5.0, 0.0, 0.0], other]), t, np.array([0.0, 1.0]))
        t += 1 / FPS
        np.testing.assert_array_equal(out[0], held)
    seen = held + [0.1, 0.0, 0.0]  # seen again 10 cm on, the way it was going
    released = f(np.stack([seen, other]), t)[0]
    dt = 1 / FPS

    def alpha(cutoff_hz):
        return 1.0 / (1.0 + 1.0 / (2.0 * np.pi * cutoff_hz * dt))

    speed = alpha(DEFAULT.d_cutoff_hz) * 0.1 / dt  # the derivative, low-passed from rest
    step = alpha(DEFAULT.min_cutoff_hz + DEFAULT.beta_per_m * speed) * 0.1
    np.testing.assert_allclose(released, held + [step, 0.0, 0.0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("args", [(0.1, 1.0, 0.0), (0.1, -1.0), (0.0, 1.0)])
def test_one_euro_parameters_must_be_positive(args):
    with pytest.raises(ValueError, match="OneEuroParams needs"):
        OneEuroParams(*args)


def test_a_negative_hold_is_refused():
    with pytest.raises(ValueError, match="hold_s must be >= 0"):
        LandmarkSmoother(hold_s=-1.0)


def test_visibility_at_the_threshold_is_trusted():
    """visibility_min is the least trusted visibility: at 0.5 the joint is followed, just under it held."""
    for vis, followed in ((0.5, True), (0.4999, False)):
        f = LandmarkSmoother()
        f(np.zeros((1, 3)), 0.0, np.ones(1))
        out = f(np.full((1, 3), 0.1), 1 / 30, np.array([vis]))
        assert (out[0, 0] > 0.0) == followed, vis


def test_a_joint_never_seen_is_not_held_at_its_first_untrusted_value():
    """A joint untrusted from the first frame has nothing to be held at: the next frame follows
    its measurement (filtered), as after a hold has run out."""
    f = LandmarkSmoother()
    f(np.zeros((1, 3)), 0.0, np.zeros(1))
    out = f(np.full((1, 3), 0.1), 1 / 30, np.zeros(1))
    assert 0.0 < out[0, 0] < 0.1
