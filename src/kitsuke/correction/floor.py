"""Feet kept above the floor after the correction.

Offline (a clip: BVH, the cloth, the renders), ``floor_lift_m``: the whole
corrected body is raised, frame by frame, so that its lower ankle is no
lower than the floor the raw ankles stood on (``ground.stood_floor_m``), the lift rising and falling no
faster than half the raw pelvis's fastest move. The corrector swings thighs and
shanks about their pivots with the pelvis where it is; a wide, low stance
brought inside K straightens its knees, and the feet went under the floor
(the Daz kick 19.9 cm, on 1,218 of its 1,317 frames). Raising the body moves
no joint across the floor, so E, K and the reach hold as before
(``benchmarks/bench_floor.py``); refolding each knee instead took the knees
out of K on 3-279 frames of the shared clips (docs/NOTEBOOK.md).

Then ``foot_turn.foot_turn_rotvec_rad``: a foot the corrector swung down with
its shank, its toe pointing into the floor, is turned toe up at the ankle.
``floor_fix`` gives both (``FloorFix``), which the BVH takes; the cloth and
the renders take the lift alone (dressed on the turned feet, the cloth read
further out: docs/NOTEBOOK.md).

Live try-on, ``keep_feet_above_floor``:

The paper corrects horizontal distances only. A user who crouches (or a
photo whose depth MediaPipe overestimates) has the pelvis low; swinging a
kicking leg down into K can then put its foot under the floor. Here the
knee bends instead, as in kneeling: the shank turns about the body's
horizontal lateral axis through the knee, foot backwards, by the smallest
angle that puts the ankle back at its height above the floor; bone lengths
are kept. (Swinging the foot forwards instead pushes the shank out through
the front of the skirt: on messi5 14 % of the leg showed, against 3 %.)
The foot turns with the shank, so a toe may end a few centimetres under
the floor (the avatar's tabi are drawn no lower than the floor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kitsuke.core.lower_body import ANKLE, BELOW_KNEE, KNEE, PELVIS, LowerBody, heading_frames
from kitsuke.correction.foot_turn import foot_turn_rotvec_rad, turn_feet
from kitsuke.correction.ground import stood_floor_m
from kitsuke.correction.paper import rotate_about

ANKLE_HEIGHT_M = 0.07  # the ankle joint above the sole of a standing foot
LIFT_RATE_SHARE = 0.5  # the lift changes per frame by at most this share of the raw pelvis's largest step


def lower_ankle_y_m(positions_m: np.ndarray) -> np.ndarray:
    """(F,) the height of the lower of the two ankles of (F, 11, 3) canonical positions, metres."""
    return np.asarray(positions_m)[:, [ANKLE["l"], ANKLE["r"]], 1].min(axis=1)


def ankle_floor_m(raw_positions_m: np.ndarray, frame_time_s: float) -> np.ndarray:
    """(F,) the floor the raw ankles stood on at each frame, metres (``ground.stood_floor_m`` of
    the lower raw ankle): the height a corrected ankle is kept at or above.

    Parameters
    ----------
    raw_positions_m
        (F, 11, 3) canonical lower body (``LOWER_JOINTS``), metres, Y up.
    frame_time_s
        Seconds per frame.
    """
    return stood_floor_m(lower_ankle_y_m(raw_positions_m), frame_time_s)


def raised(points_m: np.ndarray, lift_m: np.ndarray) -> np.ndarray:
    """(F, J, 3) a copy of ``points_m`` with frame f moved up by ``lift_m[f]`` metres (the floor lift)."""
    return np.asarray(points_m, dtype=float) + np.asarray(lift_m, dtype=float)[:, None, None] * np.array([0.0, 1.0, 0.0])


def floor_lift_m(
    raw_positions_m: np.ndarray, corrected_positions_m: np.ndarray, frame_time_s: float, *,
    rate_share: float | None = LIFT_RATE_SHARE,
) -> np.ndarray:
    """(F,) how far to raise each corrected frame (metres, up; 0 where the feet are not low): at
    least until its lower corrected ankle is at ``ankle_floor_m``, changing by no more per frame
    than ``rate_share`` times the raw pelvis's largest move in one frame.

    The least such lift (``rate_limited``): it starts to rise before a frame that needs it and
    comes down after, instead of jumping. Raised by the need alone, the jete's pelvis moved 5.3 cm
    in one frame, 1.79x the most the raw pelvis ever moves; the arabesque's 1.05x. With the
    share at 0.5: 0.96x and 1.05x, the feet then up to 3.8 cm above their floor while the lift
    rises (``benchmarks/bench_floor.py``). Offline only (it looks ahead); ``rate_share`` None:
    the need itself, frame by frame.

    Parameters
    ----------
    raw_positions_m, corrected_positions_m
        (F, 11, 3) canonical lower bodies (``LOWER_JOINTS``), metres, Y up.
    frame_time_s
        Seconds per frame.
    """
    floor = ankle_floor_m(raw_positions_m, frame_time_s)
    need_m = np.maximum(0.0, floor - lower_ankle_y_m(corrected_positions_m))
    if rate_share is None or not need_m.any():
        return need_m
    pelvis = np.asarray(raw_positions_m)[:, PELVIS]
    step_m = float(np.linalg.norm(np.diff(pelvis, axis=0), axis=1).max()) if len(pelvis) > 1 else 0.0
    return rate_limited(need_m, rate_share * step_m)


def rate_limited(need_m: np.ndarray, rate_m_per_frame: float) -> np.ndarray:
    """(F,) metres: the least ``L >= need_m`` (F,) whose change from one frame to the next is at
    most ``rate_m_per_frame``: ``L[t] = max_s need[s] - rate |t - s|`` (the need spread both ways
    along cones of that slope; two running maxima). Rate 0: the need's largest, throughout."""
    need = np.asarray(need_m, dtype=float)
    rate = rate_m_per_frame
    t = np.arange(len(need), dtype=float)
    ahead = np.maximum.accumulate(need + rate * t) - rate * t  # from frames before
    behind = (np.maximum.accumulate((need - rate * t)[::-1]) + rate * t[::-1])[::-1]  # from frames after
    return np.maximum(ahead, behind)


@dataclass(frozen=True)
class FloorFix:
    """What keeps a corrected clip's feet above the floor the raw feet stood on.

    Attributes
    ----------
    lift_m
        (F,) metres the whole body is raised (``floor_lift_m``).
    foot_rotvec_rad
        (F, 2, 3) world rotation vectors at the left and right ankle, radians, after the lift
        (``foot_turn_rotvec_rad``).
    """

    lift_m: np.ndarray
    foot_rotvec_rad: np.ndarray

    @property
    def lifted(self) -> np.ndarray:
        """(F,) bool: the frames raised."""
        return self.lift_m != 0.0

    @property
    def turned(self) -> np.ndarray:
        """(F, 2) bool: per frame, whether the left and the right foot is turned."""
        return np.any(self.foot_rotvec_rad != 0.0, axis=2)

    @property
    def largest_turn_deg(self) -> float:
        """The largest turn of either foot, degrees (0 with none)."""
        return float(np.degrees(np.linalg.norm(self.foot_rotvec_rad, axis=2)).max(initial=0.0))

    def apply(self, positions_m: np.ndarray) -> np.ndarray:
        """(F, 11, 3) a copy of the corrected ``positions_m`` raised and its feet turned, metres."""
        return turn_feet(raised(positions_m, self.lift_m), self.foot_rotvec_rad)

    def to_dict(self) -> dict:
        """The fix's figures for a report: frames raised, the largest lift (metres), frames with a
        foot turned toe up, the largest turn (degrees)."""
        return {"raised_frames": int(self.lifted.sum()), "largest_lift_m": round(float(self.lift_m.max(initial=0.0)), 4),
                "turned_frames": int(self.turned.any(axis=1).sum()), "largest_turn_deg": round(self.largest_turn_deg, 1)}


def floor_fix(raw: LowerBody, corrected_positions_m: np.ndarray) -> FloorFix:
    """The floor lift and the feet's turns of a corrected clip (offline: both look ahead).

    Parameters
    ----------
    raw
        The raw canonical lower body the correction was computed from.
    corrected_positions_m
        (F, 11, 3) its correction (``CorrectionResult.positions_m``), metres, Y up.
    """
    lift = floor_lift_m(raw.positions_m, corrected_positions_m, raw.frame_time_s)
    return FloorFix(lift, foot_turn_rotvec_rad(raw.positions_m, raised(corrected_positions_m, lift), raw.present,
                                               raw.frame_time_s))


def keep_feet_above_floor(positions_m: np.ndarray, floor_y_m: float = 0.0,
                          ankle_height_m: float = ANKLE_HEIGHT_M) -> tuple[np.ndarray, bool]:
    """Bend the knee of any leg whose ankle is below ``floor_y_m + ankle_height_m``.

    Parameters
    ----------
    positions_m
        (11, 3) canonical lower body (``LOWER_JOINTS``), metres, Y up.
    floor_y_m, ankle_height_m
        The floor's height and the ankle's height above it, metres.

    Returns
    -------
    (11, 3) positions (a copy), and whether any leg changed. A knee itself
    too low to lift its ankle gets the angle that lifts the ankle most.
    """
    lateral, _ = heading_frames(np.asarray(positions_m, dtype=float)[None])  # the corrector's rule
    kx, kz = float(lateral[0, 0]), float(lateral[0, 2])
    pts = np.asarray(positions_m, dtype=float).tolist()
    target = floor_y_m + ankle_height_m
    changed = False
    for s in "lr":
        knee, ankle = pts[KNEE[s]], pts[ANKLE[s]]
        if ankle[1] >= target:
            continue
        vx, vy, vz = ankle[0] - knee[0], ankle[1] - knee[1], ankle[2] - knee[2]
        # height after turning by phi: vy cos(phi) + (k x v)_y sin(phi), (k x v)_y = kz vx - kx vz
        a, b = vy, kz * vx - kx * vz
        r = math.hypot(a, b)
        if r < 1e-9:
            continue
        base = math.atan2(b, a)
        rhs = (target - knee[1]) / r
        if rhs > 1.0:
            phi = base  # as high as the shank reaches
        else:
            d = math.acos(max(-1.0, rhs))
            # the smallest turn that bends the knee (foot backwards, as in kneeling): phi > 0
            phi = min((base + d) % (2 * math.pi), (base - d) % (2 * math.pi))
        rotate_about(pts, BELOW_KNEE[s], knee, kx, kz, phi)
        changed = True
    return np.array(pts), changed
