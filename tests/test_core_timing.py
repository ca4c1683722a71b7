"""Durations in frames: a frame time written to six digits counts the frames the capture meant."""

from __future__ import annotations

import math

import pytest

from kitsuke.core.timing import frames_in


@pytest.mark.parametrize(("written_s", "fps"), [(0.008333, 120), (0.00833333, 120), (0.016667, 60),
                                                  (0.0333333, 30), (1 / 120, 120)])
def test_a_second_is_the_captures_frames_however_the_frame_time_was_written(written_s, fps):
    assert math.ceil(frames_in(1.0, written_s)) == fps
    assert math.floor(frames_in(1.0, written_s)) == fps
    assert math.floor(frames_in(0.05, written_s)) == math.floor(0.05 * fps + 1e-9)


def test_a_duration_not_a_whole_number_of_frames_is_left_as_it_is():
    assert frames_in(0.05, 1 / 30) == pytest.approx(1.5)
    assert frames_in(1.0, 0.0083) == pytest.approx(120.4819, rel=1e-6)  # 0.0083 s is 120.48 fps
    assert math.ceil(frames_in(1.0, 0.0083)) == 121


def test_a_rate_read_from_six_digits_means_a_whole_or_an_ntsc_rate():
    """1/0.008333 s is 120, a 120 fps clip's every 4th frame 30, 29.97 the NTSC 30000/1001; a
    rate near none of them is kept (to a denominator of 1001)."""
    from fractions import Fraction

    from kitsuke.core.timing import rate_meant

    assert rate_meant(1 / 0.008333) == 120 and rate_meant(1 / (4 * 0.008333)) == 30
    assert rate_meant(29.97) == Fraction(30000, 1001) and rate_meant(23.976) == Fraction(24000, 1001)
    assert rate_meant(12.5) == Fraction(25, 2) and rate_meant(13.24) == Fraction(331, 25)


def test_a_rate_of_two_decimals_is_the_ntsc_rate_it_stands_for_and_another_stays_as_read():
    """ffmpeg's 23.98 is 24000/1001 within its 0.005; 12.345, near no whole or NTSC rate, is
    itself (2469/200), not rounded to a denominator of 100."""
    from fractions import Fraction

    from kitsuke.core.timing import rate_meant

    assert rate_meant(23.98, 0.005) == Fraction(24000, 1001)
    assert rate_meant(23.98) == Fraction(23.98).limit_denominator(1001)  # six digits' tolerance: not NTSC
    assert rate_meant(12.345) == Fraction(2469, 200)
