"""The floor the raw feet stood on, frame by frame: what a corrected foot is kept above.

The lowest the raw feet have ever been was taken for it at first; a clip's first frames
(the Daz kick's T-pose ramp: its lower ankle at 3.3, 2.3, 4.5 cm for 30 ms, then never under
8.8 cm) set it for the whole clip, and its corrected ankles stood a median 6.5 cm under that
8.8 cm (on 1,141 of 1,309 frames; found by a new-user walkthrough). A
capture floor that is not level moves too: the CMU walk's raw ankles rise from 9.5 to
12.5 cm over its three seconds. So the floor is the lowest the raw feet *stood*: held for
``FLOOR_HOLD_S`` at least (a morphological closing fills shorter dips), within
``FLOOR_WINDOW_S`` either side (longer than a jump's flight). Never above the raw foot on the
same frame, so the raw motion is never under its own floor. Offline: it looks ahead.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from kitsuke.core.timing import frames_in

FLOOR_HOLD_S = 0.1  # a foot lower than this briefly (a glitch, a T-pose ramp) did not stand there
FLOOR_WINDOW_S = 1.0  # the floor at a frame: the lowest stood within this either side


def stood_floor_m(heights_m: np.ndarray, frame_time_s: float) -> np.ndarray:
    """(F,) the floor under the raw feet at each frame, metres: the lowest of ``heights_m`` held
    for ``FLOOR_HOLD_S``, within ``FLOOR_WINDOW_S`` either side, and no higher than
    ``heights_m`` on that frame.

    Parameters
    ----------
    heights_m
        (F,) the lower raw foot's height per frame (ankle or toe), metres, Y up.
    frame_time_s
        Seconds per frame.
    """
    h = np.asarray(heights_m, dtype=float)
    if h.size == 0:
        return h.copy()
    hold = 2 * math.floor(frames_in(FLOOR_HOLD_S / 2.0, frame_time_s)) + 1  # frames, odd so the filters are centred
    window = 2 * math.ceil(frames_in(FLOOR_WINDOW_S, frame_time_s)) + 1
    # past the clip's ends the closing sees no floor: a dip at an end is filled as one inside
    raised_ = maximum_filter1d(h, hold, mode="constant", cval=np.inf)
    closed = minimum_filter1d(raised_, hold, mode="constant", cval=np.inf)
    return np.minimum(minimum_filter1d(closed, window, mode="constant", cval=np.inf), h)
