"""The floor the raw feet stood on: brief dips ignored, a floor that is not level followed, a jump kept."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.correction.ground import FLOOR_HOLD_S, FLOOR_WINDOW_S, stood_floor_m

FPS = 120


def test_a_dip_briefer_than_the_hold_is_not_stood_on_even_at_the_clips_start():
    """The Daz kick's first frames (its T-pose ramp) as they are: 3.3, 2.3, 4.5, 8.3, 11.9 cm,
    then standing at 12 cm; and the same 4-frame dip in the middle of a clip."""
    h = np.concatenate([[0.033, 0.023, 0.045, 0.083, 0.119], np.full(600, 0.12)])
    floor = stood_floor_m(h, 1 / FPS)
    np.testing.assert_allclose(floor[:4], h[:4])  # never above the raw foot itself
    assert (floor[4:] >= 0.119 - 1e-12).all()  # the dip to 2.3 cm is not the floor
    mid = np.full(600, 0.12)
    mid[300:304] = 0.02
    floor = stood_floor_m(mid, 1 / FPS)
    np.testing.assert_allclose(np.delete(floor, range(300, 304)), 0.12)


def test_a_foot_held_low_sets_the_floor_within_the_window_either_side():
    h = np.full(1000, 0.12)
    held = int(2 * FLOOR_HOLD_S * FPS)  # twice the hold
    h[500:500 + held] = 0.09
    floor = stood_floor_m(h, 1 / FPS)
    window = int(np.ceil(FLOOR_WINDOW_S * FPS))
    np.testing.assert_allclose(floor[500 - window:500 + held + window], 0.09)
    np.testing.assert_allclose(floor[:500 - window - 1], 0.12)
    np.testing.assert_allclose(floor[500 + held + window + 1:], 0.12)


def test_a_floor_that_is_not_level_is_followed_and_a_jump_is_not():
    t = np.arange(6 * FPS) / FPS
    stance = 0.095 + 0.01 * t  # the CMU walk's raw ankles rise about 1 cm a second
    h = stance.copy()
    jump = (t > 3.0) & (t < 3.5)
    h[jump] += 0.3  # both feet half a second in the air
    floor = stood_floor_m(h, 1 / FPS)
    assert (floor <= h + 1e-12).all()
    assert floor[-1] > stance[0] + 0.04  # followed up the slope
    assert (stance - floor).max() <= 0.01 * (FLOOR_WINDOW_S + FLOOR_HOLD_S) + 1e-9  # at most a window's rise behind
    assert (floor[jump] <= stance[jump] + 1e-9).all()  # in the air: the floor stays where the feet stood


def test_a_dip_at_the_clips_start_is_filled_as_one_inside():
    """With the clip's ends padded low for the closing, a dip at the start was filled only to half
    the hold: 6 frames at 60 fps (0.1 s) were taken for the floor, where 6 inside are not."""
    h = np.full(300, 0.12)
    h[:6] = 0.02  # at the start
    h[150:156] = 0.02  # inside
    floor = stood_floor_m(h, 1 / 60)
    np.testing.assert_allclose(floor[6:150], 0.12)
    np.testing.assert_allclose(floor[156:], 0.12)
    np.testing.assert_allclose(floor[:6], 0.02)  # the raw foot itself, never more
    held = h.copy()
    held[150:158] = 0.02  # 8 frames at 60 fps: held longer than the hold (7), so stood on
    assert stood_floor_m(held, 1 / 60)[100] == 0.02


@pytest.mark.parametrize(("written_s", "fps"), [(0.008333, 120), (0.016667, 60), (0.0333333, 30)])
def test_the_floor_is_the_same_for_a_frame_time_written_to_six_digits(written_s, fps):
    """BVH writes 1/120 s as 0.008333: one second was 120.0048 of its frames, and the window one
    frame wider either side (ceil); at 60 fps (0.016667) the hold was 5 frames where 7 is meant
    (2 floor(2.99994) + 1)."""
    rng = np.random.default_rng(3)
    h = 0.1 + 0.02 * rng.random(8 * fps)
    np.testing.assert_array_equal(stood_floor_m(h, written_s), stood_floor_m(h, 1 / fps))


def test_at_30_fps_a_dip_of_three_frames_is_stood_on_and_one_of_two_is_not():
    """FLOOR_HOLD_S (0.1 s) at 30 fps is three frames: a four-frame dip was stood on, a
    two-frame one was not."""
    for frames, stood in ((4, True), (2, False)):
        h = np.full(90, 0.12)
        h[40:40 + frames] = 0.02
        floor = stood_floor_m(h, 1 / 30)
        assert (floor[40 + frames + 5] == pytest.approx(0.02)) == stood, frames


def test_at_29_97_fps_the_window_reaches_thirty_frames_either_side():
    """FLOOR_WINDOW_S (1 s) at 29.97 fps is 29.97 frames: rounded up, a held dip lowers the floor
    30 frames before and after it, not 31."""
    h = np.full(200, 0.12)
    h[100:110] = 0.09
    floor = stood_floor_m(h, 1 / 29.97)
    assert floor[70] == pytest.approx(0.09) and floor[69] == pytest.approx(0.12)
    assert floor[139] == pytest.approx(0.09) and floor[140] == pytest.approx(0.12)
