"""Figures of merit for a corrected motion against its raw input.

- violations: frames where a knee or ankle lies outside its own frame's K by
  more than a tolerance (default 1 cm);
- continuity: the largest per-frame displacement and acceleration of the
  knees and ankles, and their ratios to the raw motion's; and the largest
  ratio of a corrected step to the raw motion's largest within
  ``LOCAL_WINDOW_S`` either side (a jump where the raw motion is slow, which
  the whole clip's ratio hides behind a raw glitch elsewhere: the Daz kick's
  T-pose ramp at frame 0);
- linkage (連動性): correlation of corrected with raw joint velocities, each
  joint's about its own mean (1 when both are still; NaN, null in JSON and
  "n/a" in the table, when only one is or with under three frames), and the
  mean deviation on frames that needed no correction (should be 0);
- amount: share of frames corrected, mean and largest rotation angle.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.ndimage import maximum_filter1d

from kitsuke.core.lower_body import ANKLE, HIP, KNEE, LowerBody, heading_frames
from kitsuke.correction.profile import ConstraintProfile
from kitsuke.correction.region import reach_excess_batch, separation_excess_batch
from kitsuke.correction.result import CorrectionResult

TRACKED = (KNEE["l"], KNEE["r"], ANKLE["l"], ANKLE["r"])
VIOLATION_TOL_M = 0.01
LOCAL_WINDOW_S = 0.5  # the raw steps a corrected step is held against: within this either side
LOCAL_FLOOR_M_S = 0.1  # a raw joint slower than this counts as this fast (capture noise is not motion)


@dataclass(frozen=True)
class Report:
    """Figures of merit of one corrector on one motion (SI units); ``evaluate`` makes one.

    The tracked joints are the two knees and two ankles; ``raw_*`` is the same figure of
    the uncorrected motion.

    Attributes
    ----------
    method, frames
        The corrector's name; the motion's frame count F.
    violation_frames, raw_violation_frames
        Frames with a knee or ankle outside its own frame's K by more than ``tol_m`` (1 cm).
    max_outside_m, raw_max_outside_m
        The farthest a knee or ankle lies outside K on any frame, metres (0 when none is).
    above_pivot_frames
        Corrected frames with a knee above its hip or an ankle above its knee by more than ``tol_m``.
    max_step_m, raw_max_step_m, step_ratio
        The largest move of a tracked joint from one frame to the next, metres, and corrected
        over raw (1.0 when both are still, inf when only the raw is).
    local_step_ratio, local_step_frame
        The largest corrected step over the raw's largest within ``LOCAL_WINDOW_S`` either side
        (``local_step_ratio``), and the frame it ends on.
    max_accel_m_s2, raw_max_accel_m_s2, accel_ratio
        The largest second difference of a tracked joint over the frame time squared, m/s², and
        corrected over raw.
    velocity_correlation
        Pearson correlation of the tracked joints' per-frame moves, raw against corrected, each
        joint's about its own mean (linkage, 連動性; ``velocity_correlation``): 1.0 when both
        are still, NaN when only one is or with under three frames.
    untouched_deviation_m
        The mean distance of every joint from its raw place over the frames the corrector left
        unchanged, metres (0 by construction; a check).
    corrected_share
        The share of frames the corrector changed, 0-1.
    mean_angle_deg, max_angle_deg
        The mean and largest swing applied on the changed frames, degrees (rounding left out).
    unreachable_frames
        Frames where no swing put a joint inside and the closest angle was taken.
    """

    method: str
    frames: int
    violation_frames: int
    raw_violation_frames: int
    max_outside_m: float
    raw_max_outside_m: float
    above_pivot_frames: int
    max_step_m: float
    raw_max_step_m: float
    step_ratio: float
    local_step_ratio: float
    local_step_frame: int
    max_accel_m_s2: float
    raw_max_accel_m_s2: float
    accel_ratio: float
    velocity_correlation: float
    untouched_deviation_m: float
    corrected_share: float
    mean_angle_deg: float
    max_angle_deg: float
    unreachable_frames: int

    def to_dict(self) -> dict:
        """The report as JSON, floats to 6 decimals."""
        return {k: (round(v, 6) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def outside_m(positions_m: np.ndarray, profile: ConstraintProfile) -> np.ndarray:
    """(F,) how far the worst knee or ankle lies outside its own frame's K, metres."""
    lat, _ = heading_frames(positions_m)
    return np.maximum(
        separation_excess_batch(positions_m, KNEE["l"], KNEE["r"], lat, profile.knee),
        separation_excess_batch(positions_m, ANKLE["l"], ANKLE["r"], lat, profile.ankle),
    )


def beyond_reach_m(positions_m: np.ndarray, profile: ConstraintProfile) -> np.ndarray | None:
    """(F,) how far the farthest knee or ankle lies beyond its leg's reach from its hip, metres
    (negative: all within); None for a profile without reach."""
    knee_reach, ankle_reach = profile.knee.reach, profile.ankle.reach
    if knee_reach is None or ankle_reach is None:
        return None
    lat, _ = heading_frames(positions_m)
    return np.max([
        reach_excess_batch(positions_m, joints[s], HIP[s], lat, reach, s)
        for reach, joints in ((knee_reach, KNEE), (ankle_reach, ANKLE)) for s in "lr"
    ], axis=0)


#: A step or acceleration below this is rounding, not motion (metres, metres per frame squared):
#: a still raw clip's 6e-17 m made a method's step ratio infinite.
ROUNDING_M = 1e-12
#: A swing below this is rounding (radians): the eight clips' swings are 1e-15 rad or under, or
#: 1e-4 rad and over, and the smallest counted in the mean moved it with the file's units
#: (the CMU walk's 12.2 degrees read in inches, 12.4 rewritten in metres; 12.7 without them).
ANGLE_ROUNDING_RAD = 1e-9


def _steps(p: np.ndarray, dt: float) -> tuple[float, float]:
    """The largest step (two frames make one; a 2-frame clip's was read as none) and the largest
    acceleration (three frames make one), each 0 where it is rounding (``ROUNDING_M``)."""
    step = float(largest_steps_m(p).max()) if p.shape[0] >= 2 else 0.0
    acc2 = float(np.linalg.norm(p[2:] - 2 * p[1:-1] + p[:-2], axis=2).max()) if p.shape[0] >= 3 else 0.0
    return (step if step > ROUNDING_M else 0.0), (acc2 / dt**2 if acc2 > ROUNDING_M else 0.0)


def velocity_correlation(raw_m: np.ndarray, corrected_m: np.ndarray) -> float:
    """How well the corrected joints' velocities follow the raw ones: the correlation of their
    per-frame steps, each joint's taken about its own mean step over the clip (the same whichever
    way the clip faces: one mean over every x, y and z together read the CMU walk 0.715 facing
    one way and 0.719-0.723 turned about Y). (F, J, 3) positions, metres.

    1.0 where both stand still (they agree), NaN where only one does, or with fewer than three
    frames (one step a joint is its own mean: a one-frame clip read 1.0, and a two-frame one
    would read 1.0 whatever it did).
    """
    if raw_m.shape[0] < 3:
        return math.nan
    v_raw, v_cor = (np.diff(p, axis=0) for p in (raw_m, corrected_m))
    v_raw, v_cor = ((v - v.mean(axis=0)).ravel() for v in (v_raw, v_cor))
    still_raw, still_cor = (float(np.sqrt(np.mean(v * v))) <= ROUNDING_M for v in (v_raw, v_cor))
    if still_raw or still_cor:  # one still and the other not: no correlation to speak of
        return 1.0 if still_raw and still_cor else math.nan
    return float(np.dot(v_raw, v_cor) / math.sqrt(np.dot(v_raw, v_raw) * np.dot(v_cor, v_cor)))


def largest_steps_m(positions_m: np.ndarray) -> np.ndarray:
    """(F - 1,) the largest move of any of the (F, J, 3) joints from each frame to the next, metres."""
    return np.linalg.norm(np.diff(positions_m, axis=0), axis=2).max(axis=1)


def local_budget_m(raw_steps_m: np.ndarray, frame_time_s: float) -> np.ndarray:
    """(F - 1,) what a corrected step is held against: the largest of ``raw_steps_m``
    (``largest_steps_m`` of the raw joints) within ``LOCAL_WINDOW_S`` either side, at least
    ``LOCAL_FLOOR_M_S`` times ``frame_time_s``, metres."""
    half = max(1, round(LOCAL_WINDOW_S / frame_time_s))
    around = maximum_filter1d(raw_steps_m, 2 * half + 1, mode="nearest") if len(raw_steps_m) else raw_steps_m
    return np.maximum(around, LOCAL_FLOOR_M_S * frame_time_s)


def local_step_ratio(raw_m: np.ndarray, corrected_m: np.ndarray, frame_time_s: float) -> tuple[float, int]:
    """The largest ratio of a corrected step to the raw motion's around it, and its frame.

    Parameters
    ----------
    raw_m, corrected_m
        (F, J, 3) the same joints, raw and corrected, metres.
    frame_time_s
        Seconds per frame.

    Returns
    -------
    ratio, frame
        Over the frames f >= 1: the largest step of any joint from f - 1 to f, corrected,
        over ``local_budget_m`` there; 1.0 and 0 for fewer than two frames. A frame the
        correction left as raw, with its neighbours, reads at most 1.
    """
    if len(raw_m) < 2:
        return 1.0, 0
    ratio = largest_steps_m(corrected_m) / local_budget_m(largest_steps_m(raw_m), frame_time_s)
    i = int(np.argmax(ratio))
    return float(ratio[i]), i + 1


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 else (1.0 if a == 0 else math.inf)


def evaluate(
    raw: LowerBody, result: CorrectionResult, profile: ConstraintProfile, tol_m: float = VIOLATION_TOL_M
) -> Report:
    """Figures of merit of ``result`` (corrected from ``raw``) against ``profile``."""
    p_raw = raw.positions_m[:, TRACKED]
    p_cor = result.positions_m[:, TRACKED]
    out_c = outside_m(result.positions_m, profile)
    out_r = outside_m(raw.positions_m, profile)
    above = np.zeros(raw.n_frames, dtype=bool)
    for s in "lr":
        above |= result.positions_m[:, KNEE[s], 1] > result.positions_m[:, HIP[s], 1] + tol_m
        above |= result.positions_m[:, ANKLE[s], 1] > result.positions_m[:, KNEE[s], 1] + tol_m
    step_c, acc_c = _steps(p_cor, raw.frame_time_s)
    step_r, acc_r = _steps(p_raw, raw.frame_time_s)
    local, local_at = local_step_ratio(p_raw, p_cor, raw.frame_time_s)
    corr = velocity_correlation(p_raw, p_cor)
    changed = result.changed
    untouched = ~changed
    dev = (
        float(np.linalg.norm(result.positions_m[untouched] - raw.positions_m[untouched], axis=2).mean())
        if untouched.any()
        else 0.0
    )
    ang = result.angles_rad[changed]
    ang = ang[ang > ANGLE_ROUNDING_RAD]
    return Report(
        method=result.method,
        frames=raw.n_frames,
        violation_frames=int((out_c > tol_m).sum()),
        raw_violation_frames=int((out_r > tol_m).sum()),
        max_outside_m=float(max(out_c.max(initial=0.0), 0.0)),
        raw_max_outside_m=float(max(out_r.max(initial=0.0), 0.0)),
        above_pivot_frames=int(above.sum()),
        max_step_m=step_c,
        raw_max_step_m=step_r,
        step_ratio=_ratio(step_c, step_r),
        local_step_ratio=local,
        local_step_frame=local_at,
        max_accel_m_s2=acc_c,
        raw_max_accel_m_s2=acc_r,
        accel_ratio=_ratio(acc_c, acc_r),
        velocity_correlation=corr,
        untouched_deviation_m=dev,
        corrected_share=float(changed.mean()) if raw.n_frames else 0.0,
        mean_angle_deg=float(np.degrees(ang.mean())) if ang.size else 0.0,
        max_angle_deg=float(np.degrees(ang.max())) if ang.size else 0.0,
        unreachable_frames=int(result.unreachable.any(axis=1).sum()),
    )


def _share(value: float) -> str:
    """A share as a whole percentage, never rounded to 0 % or 100 % that it is not: the Daz kick's
    1,316 of 1,317 frames corrected read "100%"."""
    if 0.0 < value < 0.005:
        return "<1%"
    if 0.995 <= value < 1.0:
        return ">99%"
    return f"{value:.0%}"


COLUMNS = (  # (Report field, heading, its cell's formatter)
    ("method", "method", "{}".format),
    ("violation_frames", "viol", "{:d}".format),
    ("max_outside_m", "out m", "{:.3f}".format),
    ("step_ratio", "step x", "{:.2f}".format),
    ("accel_ratio", "acc x", "{:.2f}".format),
    ("local_step_ratio", "local x", "{:.2f}".format),
    ("velocity_correlation", "v corr", lambda v: "n/a" if math.isnan(v) else f"{v:.3f}"),
    ("untouched_deviation_m", "dev m", "{:.1e}".format),
    ("corrected_share", "corr %", _share),
    ("mean_angle_deg", "mean°", "{:.1f}".format),
    ("max_angle_deg", "max°", "{:.1f}".format),
    ("unreachable_frames", "unreach", "{:d}".format),
)


def format_table(reports: list[Report], title: str = "") -> str:
    """A short fixed-width table, one row per report (also valid Markdown)."""
    head = "| " + " | ".join(h for _, h, _ in COLUMNS) + " |"
    rule = "|" + "|".join("---" for _ in COLUMNS) + "|"
    rows = [
        "| " + " | ".join(fmt(getattr(r, key)) for key, _, fmt in COLUMNS) + " |" for r in reports
    ]
    return "\n".join(([title] if title else []) + [head, rule] + rows)
