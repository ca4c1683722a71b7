"""Durations in frames, for a frame time written to a few digits.

A BVH file writes 1/120 s as ``Frame Time: 0.008333``, so one second is 120.0048 of its
frames and ``math.ceil`` makes it 121. A ratio this close to a whole number is that number.
"""

from __future__ import annotations

from fractions import Fraction

FRAMES_REL_TOL = 1e-4  # six significant digits of a frame time are off by 4e-5 at worst (0.008333)


def frames_in(duration_s: float, frame_time_s: float) -> float:
    """How many frames of ``frame_time_s`` seconds make ``duration_s`` seconds.

    Parameters
    ----------
    duration_s, frame_time_s
        Seconds; ``frame_time_s`` > 0.

    Returns
    -------
    float
        ``duration_s / frame_time_s``, or the whole number nearest it where that is within
        ``FRAMES_REL_TOL`` of it (relative), so that ``math.floor`` and ``math.ceil`` of it
        count the frames the capture meant.
    """
    n = duration_s / frame_time_s
    whole = round(n)
    return float(whole) if abs(n - whole) <= FRAMES_REL_TOL * abs(n) else n


def rate_meant(fps: float, tol_fps: float | None = None) -> Fraction:
    """The frame rate a rate read from a few digits means, frames a second: a whole number, or an
    NTSC k x 1000/1001, where ``fps`` is within ``tol_fps`` of one (default ``FRAMES_REL_TOL`` of
    it, six digits: 1/0.008333 s is 120, 1/0.0333333 s is 30, 29.97003 is 30000/1001; ffmpeg's two
    decimals want 0.005: 23.98 is 24000/1001); else ``fps`` as it is, to a denominator of 1001.
    """
    tol = FRAMES_REL_TOL * fps if tol_fps is None else tol_fps
    for meant in (Fraction(round(fps)), Fraction(round(fps * 1.001) * 1000, 1001)):
        if meant > 0 and abs(fps - float(meant)) <= tol:
            return meant
    return Fraction(fps).limit_denominator(1001)

