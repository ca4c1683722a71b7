"""Figures of merit."""

import numpy as np
import pytest

from kitsuke.core.lower_body import lower_body_from_motion
from kitsuke.core.mapping import find_mapping
from kitsuke.correction.baselines import make_corrector
from kitsuke.correction.metrics import evaluate, format_table, outside_m
from kitsuke.correction.profile import load_profile
from kitsuke.experiment.paper_motions import paper_motion


def _lower(name):
    m = paper_motion(name)
    return lower_body_from_motion(m, find_mapping(m.skeleton, name))


def test_none_reports_raw_violations_and_perfect_linkage():
    lower, prof = _lower("side_spread"), load_profile()
    rep = evaluate(lower, make_corrector("none", prof).correct(lower), prof)
    assert rep.violation_frames == rep.raw_violation_frames > 0
    assert rep.velocity_correlation == 1.0
    assert rep.step_ratio == 1.0 and rep.corrected_share == 0.0
    assert rep.max_outside_m > 0.1


def test_paper_report():
    lower, prof = _lower("side_spread"), load_profile()
    rep = evaluate(lower, make_corrector("paper", prof).correct(lower), prof)
    assert rep.violation_frames == 0
    assert rep.untouched_deviation_m == 0.0
    assert 0 < rep.corrected_share < 1
    assert rep.max_angle_deg > rep.mean_angle_deg > 0
    assert rep.step_ratio <= 1.0 + 1e-9
    assert 0 < rep.velocity_correlation < 1


def test_outside_is_half_the_excess_separation():
    lower, prof = _lower("side_spread"), load_profile()
    out = outside_m(lower.positions_m, prof)
    assert out[0] < 0  # standing: inside
    assert np.isclose(out.max(), (0.5 * (np.linalg.norm((lower.positions_m[:, 3] - lower.positions_m[:, 8])[:, [0, 2]], axis=1)
                                         - prof.ankle.E(0.0))).max(), rtol=0, atol=1e-9)  # the spread is straight out


def test_table_has_a_row_per_report():
    lower, prof = _lower("front_lift"), load_profile()
    reps = [evaluate(lower, make_corrector(m, prof).correct(lower), prof) for m in ("paper", "none")]
    table = format_table(reps, title="t")
    assert table.splitlines()[0] == "t"
    assert len(table.splitlines()) == 5


@pytest.mark.parametrize("share, shown", [(0.0, "0%"), (0.001, "<1%"), (0.5, "50%"), (0.995, ">99%"),
                                          (1316 / 1317, ">99%"), (1.0, "100%")])
def test_corrected_share_is_never_rounded_to_none_or_all(share, shown):
    """The Daz kick, 1,316 of 1,317 frames corrected, read "100%" (one frame left as it was)."""
    from dataclasses import replace

    lower, prof = _lower("front_lift"), load_profile()
    rep = replace(evaluate(lower, make_corrector("paper", prof).correct(lower), prof), corrected_share=share)
    assert format_table([rep]).splitlines()[-1].split(" | ")[8] == shown


def test_beyond_reach_is_the_farthest_joint_and_none_without_reach(profile):
    from kitsuke.core.lower_body import ANKLE, HIP, KNEE, heading_frames
    from kitsuke.correction.metrics import beyond_reach_m
    from kitsuke.correction.provisional import provisional_profile
    from kitsuke.correction.region import reach_excess_batch
    from kitsuke.experiment.paper_motions import paper_motion

    motion = paper_motion("front_lift")
    lower = lower_body_from_motion(motion, find_mapping(motion.skeleton, "front_lift"))
    worst = beyond_reach_m(lower.positions_m, profile)
    lateral, _ = heading_frames(lower.positions_m)
    right_knee = reach_excess_batch(lower.positions_m, KNEE["r"], HIP["r"], lateral, profile.knee.reach, "r")
    assert worst.shape == (lower.positions_m.shape[0],) and np.all(worst >= right_knee)
    each = [reach_excess_batch(lower.positions_m, joint[s], HIP[s], lateral, reach, s)
            for joint, reach in ((KNEE, profile.knee.reach), (ANKLE, profile.ankle.reach)) for s in "lr"]
    np.testing.assert_allclose(worst, np.max(each, axis=0), rtol=0, atol=1e-12)  # each joint against its own reach
    assert worst.max() > 0.1  # the lifted knee, far out of its reach raw
    assert beyond_reach_m(lower.positions_m, provisional_profile()) is None


def test_a_jump_where_the_raw_motion_is_slow_reads_locally_not_over_the_clip():
    """A corrected 6 cm step while the raw joints creep, with a raw glitch of 20 cm at frame 1
    (the Daz kick's T-pose ramp): the whole clip's step ratio reads 1.0, the local one 60."""
    from kitsuke.correction.metrics import LOCAL_FLOOR_M_S, local_step_ratio

    dt = 1 / 120
    f = 240
    raw = np.zeros((f, 4, 3))
    raw[:, :, 0] = np.arange(f)[:, None] * 0.001  # 1 mm a frame: 0.12 m/s
    raw[0, :, 1] = -0.2  # the glitch: 20 cm from frame 0 to 1
    cor = raw.copy()
    cor[150:, 2, 2] += 0.06  # from frame 150 on, one joint 6 cm aside
    ratio, at = local_step_ratio(raw, cor, dt)
    assert at == 150 and ratio == pytest.approx(np.hypot(0.06, 0.001) / 0.001, rel=1e-9)
    whole = np.linalg.norm(np.diff(cor, axis=0), axis=2).max() / np.linalg.norm(np.diff(raw, axis=0), axis=2).max()
    assert whole == pytest.approx(1.0)  # the ratio: the glitch is the largest step of both
    assert local_step_ratio(raw, raw, dt) == (1.0, 1)  # untouched: no step beyond the raw's own
    still = np.zeros((f, 4, 3))
    moved = still.copy()
    moved[100:, 0, 0] = 0.002  # 2 mm while the raw stands: against the floor speed, not against 0
    assert local_step_ratio(still, moved, dt)[0] == pytest.approx(0.002 / (LOCAL_FLOOR_M_S * dt))
    assert local_step_ratio(raw[:1], cor[:1], dt) == (1.0, 0)


@pytest.mark.parametrize("after, ratio", [(60, 1.0), (61, 50.0)])
def test_the_local_step_budget_reaches_half_a_second_either_side(after, ratio):
    """At 120 fps the budget is the raw's largest step within 60 frames either side: a corrected
    5 cm step 60 steps after a raw one of 5 cm reads 1, one step later 50 (the raw creeping 1 mm
    a frame there)."""
    from kitsuke.correction.metrics import local_step_ratio

    dt, f = 1 / 120, 400
    raw = np.zeros((f, 4, 3))
    raw[:, :, 0] = np.arange(f)[:, None] * 0.001
    raw[100:, :, 1] += 0.05  # the raw step: frame 99 to 100
    cor = raw.copy()
    cor[100 + after:, 0, 2] += 0.05  # the corrected one, ``after`` steps later
    step = np.hypot(0.05, 0.001)
    expect = step / (step if ratio == 1.0 else 0.001)
    assert local_step_ratio(raw, cor, dt)[0] == pytest.approx(expect, rel=1e-9)
    early = raw.copy()  # the window is symmetric: the same step as far before the raw one
    early[100 - after:, 0, 2] += 0.05
    assert local_step_ratio(raw, early, dt)[0] == pytest.approx(expect, rel=1e-9)


def test_a_clip_inside_k_reads_zero_outside_not_its_negative_margin(profile):
    """max_outside_m is 0 where every knee and ankle is inside K (outside_m is negative there)."""
    from kitsuke.core.lower_body import LowerBody

    pos = _standing(3)
    assert (outside_m(pos, profile) < 0).all()
    raw = LowerBody(pos, np.array([True] * 4 + [False] * 2 + [True] * 3 + [False] * 2), 0.1)
    rep = evaluate(raw, _hand_result(pos.copy()), profile)
    assert rep.max_outside_m == 0.0 and rep.raw_max_outside_m == 0.0 and rep.violation_frames == 0


def test_the_report_carries_the_local_step_ratio():
    lower, prof = _lower("front_lift"), load_profile()
    none = evaluate(lower, make_corrector("none", prof).correct(lower), prof)
    paper = evaluate(lower, make_corrector("paper", prof).correct(lower), prof)
    assert none.local_step_ratio <= 1.0 + 1e-12
    assert paper.local_step_ratio >= paper.step_ratio - 1e-12  # never under the whole clip's
    assert 1 <= paper.local_step_frame < lower.n_frames
    assert "local x" in format_table([none, paper])


def test_a_two_frame_clip_has_a_step_and_a_still_one_no_false_figures():
    """Two frames make a step (it read 0 and step x 1.00 on a 2-frame cut, local x 21); a raw
    motion that never moves gives no velocity correlation with one that does (it read 1.000),
    and a rounding-sized step (6e-17 m) no infinite step ratio."""
    import math

    from kitsuke.core.lower_body import LowerBody

    lower, prof = _lower("side_spread"), load_profile()
    peak = int(np.argmax(outside_m(lower.positions_m, prof)))
    rising = peak // 2
    two = LowerBody(lower.positions_m[rising:rising + 2], lower.present, lower.frame_time_s)
    rep = evaluate(two, make_corrector("none", prof).correct(two), prof)
    assert rep.raw_max_step_m > 0 and rep.max_step_m == rep.raw_max_step_m and rep.step_ratio == 1.0
    assert rep.max_accel_m_s2 == 0.0  # three frames make an acceleration
    still = LowerBody(np.repeat(lower.positions_m[peak:peak + 1], 10, axis=0), lower.present, lower.frame_time_s)
    moved = evaluate(still, make_corrector("paper-literal", prof).correct(still), prof)
    assert moved.max_step_m > 0.01 and math.isnan(moved.velocity_correlation) and moved.step_ratio == math.inf
    kept = evaluate(still, make_corrector("none", prof).correct(still), prof)
    assert kept.velocity_correlation == 1.0 and kept.step_ratio == 1.0 and kept.max_step_m == 0.0
    wobble = 1e-13 * (-1.0) ** np.arange(10)[:, None, None]  # rounding-sized, not motion
    noise = LowerBody(still.positions_m + wobble, still.present, still.frame_time_s)
    assert evaluate(still, make_corrector("none", prof).correct(noise), prof).step_ratio == 1.0


def test_the_mean_swing_is_the_same_whatever_units_the_file_is_written_in(tmp_path):
    """Swings of rounding size (1e-19 rad) were counted in the mean, more of them in one unit
    than another: the CMU walk read 12.2 degrees as shipped (its own units) and 12.4 rewritten
    in metres, the corrected poses the same to 7 micrometres."""
    import re

    from kitsuke.source.bvh import read_bvh
    from tests.paths import MOCAP

    src = MOCAP / "cmu_02_01_walk.bvh"
    text = src.read_text().replace("\r\n", "\n")
    head, motion = text.split("MOTION\n", 1)
    scale = 0.0564444  # CMU's unit in metres (1/0.45 in)
    head = re.sub(r"OFFSET (\S+) (\S+) (\S+)",
                  lambda m: "OFFSET " + " ".join(f"{float(v) * scale:.6f}" for v in m.groups()), head)
    lines = motion.rstrip("\n").split("\n")
    rows = [[float(v) for v in line.split()] for line in lines[2:]]
    body = [" ".join(f"{v * scale if k < 3 else v:.6f}" for k, v in enumerate(row)) for row in rows]
    metres = tmp_path / "walk_m.bvh"
    metres.write_text(head + "MOTION\n" + "\n".join(lines[:2] + body) + "\n")
    profile = load_profile()
    means = []
    for path in (src, metres):
        clip = read_bvh(path)
        lower = lower_body_from_motion(clip.motion, clip.mapping)
        means.append(evaluate(lower, make_corrector("paper", profile).correct(lower), profile).mean_angle_deg)
    assert means[0] > 5.0 and means[0] == pytest.approx(means[1], abs=0.01), means


def _standing(frames: int, knee_sep_m: float = 0.16, ankle_sep_m: float = 0.16) -> np.ndarray:
    """(F, 11, 3) a hand-built stance facing +Z (lateral +X): hips 0.9 m up and 0.2 m apart, knees
    0.5 m up, ankles 0.1 m up, each pair ``*_sep_m`` apart straight across (θ = 0); heels and toes
    on the ankles."""
    from kitsuke.core.lower_body import ANKLE, HEEL, HIP, KNEE, PELVIS, TOE

    pose = np.zeros((11, 3))
    pose[PELVIS] = [0.0, 0.9, 0.0]
    for s, sign in (("l", 1.0), ("r", -1.0)):
        pose[HIP[s]] = [sign * 0.1, 0.9, 0.0]
        pose[KNEE[s]] = [sign * knee_sep_m / 2, 0.5, 0.0]
        pose[ANKLE[s]] = pose[HEEL[s]] = pose[TOE[s]] = [sign * ankle_sep_m / 2, 0.1, 0.0]
    return np.repeat(pose[None], frames, axis=0)


def _hand_result(positions_m, rotvec_rad=None, unreachable=None, method="hand"):
    from kitsuke.correction.result import CorrectionResult

    f = len(positions_m)
    return CorrectionResult(
        method, positions_m,
        np.zeros((f, 4, 3)) if rotvec_rad is None else rotvec_rad,
        np.zeros(f, dtype=bool),
        np.zeros((f, 2), dtype=bool) if unreachable is None else unreachable,
    )


def test_outside_counts_the_knees_as_well_as_the_ankles(profile):
    """Knees spread 12 cm past K's width straight across, with the ankles inside, lie 6 cm out
    (half the excess separation, each knee on K's major axis): a measure that dropped the knee
    term read the frame as inside. The ankles' own excess counts on the frame where only they
    are out, and raw_max_outside_m carries the raw clip's worst, not 0."""
    from kitsuke.core.lower_body import LowerBody

    e_knee, e_ankle = float(profile.knee.E(0.0)), float(profile.ankle.E(0.0))
    knees_out = _standing(1, knee_sep_m=e_knee + 0.12, ankle_sep_m=0.16)
    ankles_out = _standing(1, knee_sep_m=0.16, ankle_sep_m=e_ankle + 0.08)
    inside = _standing(1)
    pos = np.concatenate([inside, knees_out, ankles_out])
    out = outside_m(pos, profile)
    assert out[1] == pytest.approx(0.06, abs=1e-12) and out[2] == pytest.approx(0.04, abs=1e-12)
    assert out[0] == pytest.approx(0.5 * (0.16 - min(e_knee, e_ankle)), abs=1e-12) and out[0] < 0
    raw = LowerBody(pos, np.array([True] * 4 + [False] * 2 + [True] * 3 + [False] * 2), 0.1)
    rep = evaluate(raw, _hand_result(np.concatenate([inside, inside, ankles_out])), profile)
    assert rep.raw_violation_frames == 2 and rep.raw_max_outside_m == pytest.approx(0.06, abs=1e-12)
    assert rep.violation_frames == 1 and rep.max_outside_m == pytest.approx(0.04, abs=1e-12)


def test_the_report_figures_on_a_hand_built_clip(profile):
    """Every figure of a hand-built 5-frame clip, against values worked out here, so that none can
    be a constant: the left leg swings forward raw by 1, 2, 3, 4 cm a frame (1 m/s² at 0.1 s a
    frame), corrected by 1, 3, 1, 0 cm (2 m/s²: accel_ratio 2, step_ratio 0.75); the corrected
    frames 2-4 swing 10°, 30° and 20° (mean 20°, max 30°, not the mean's); frame 0, untouched,
    has its pelvis 11 mm off (the untouched deviation is its mean over the 2 untouched frames'
    11 slots); two frames have a leg beyond reach; the velocity correlation is numpy's Pearson
    coefficient of the two clips' knee and ankle velocities, each about its own mean, not its
    square: the corrected swing slowing while the raw speeds up, against it."""
    from kitsuke.core.lower_body import ANKLE, KNEE, PELVIS, LowerBody

    dt = 0.1
    raw_pos = _standing(5)
    cor_pos = raw_pos.copy()
    for j in (KNEE["l"], ANKLE["l"]):
        raw_pos[:, j, 2] = [0.0, 0.01, 0.03, 0.06, 0.10]
        cor_pos[:, j, 2] = [0.0, 0.01, 0.04, 0.05, 0.05]
    cor_pos[0, PELVIS, 0] += 0.011
    rotvec = np.zeros((5, 4, 3))
    rotvec[2, 0, 0] = np.radians(10.0)
    rotvec[3, 1, 1] = np.radians(30.0)
    rotvec[4, 2, 2] = -np.radians(20.0)
    unreachable = np.zeros((5, 2), dtype=bool)
    unreachable[1, 0] = unreachable[3, 0] = unreachable[3, 1] = True
    raw = LowerBody(raw_pos, np.array([True] * 4 + [False] * 2 + [True] * 3 + [False] * 2), dt)
    rep = evaluate(raw, _hand_result(cor_pos, rotvec, unreachable), profile)

    assert rep.frames == 5 and rep.violation_frames == rep.raw_violation_frames == 0
    assert rep.raw_max_step_m == pytest.approx(0.04, abs=1e-12) and rep.max_step_m == pytest.approx(0.03, abs=1e-12)
    assert rep.step_ratio == pytest.approx(0.75, rel=1e-9)
    assert rep.raw_max_accel_m_s2 == pytest.approx(1.0, rel=1e-9) and rep.max_accel_m_s2 == pytest.approx(2.0, rel=1e-9)
    assert rep.accel_ratio == pytest.approx(2.0, rel=1e-9)
    tracked = [KNEE["l"], KNEE["r"], ANKLE["l"], ANKLE["r"]]
    v_raw, v_cor = (np.diff(p[:, tracked], axis=0) for p in (raw_pos, cor_pos))
    r = np.corrcoef((v_raw - v_raw.mean(axis=0)).ravel(), (v_cor - v_cor.mean(axis=0)).ravel())[0, 1]
    assert -0.9 < r < -0.2  # neither 1 nor its own square; -2.5 / sqrt(5 x 4.75) per joint
    assert rep.velocity_correlation == pytest.approx(r, rel=1e-12)
    assert rep.untouched_deviation_m == pytest.approx(0.011 / 22, rel=1e-12)
    assert rep.corrected_share == pytest.approx(0.6)
    assert rep.mean_angle_deg == pytest.approx(20.0, rel=1e-12) and rep.max_angle_deg == pytest.approx(30.0, rel=1e-12)
    assert rep.unreachable_frames == 2
    assert rep.above_pivot_frames == 0


def test_a_knee_above_its_hip_or_an_ankle_above_its_knee_is_counted(profile):
    """above_pivot_frames counts the frames where a knee is over 1 cm above its hip or an ankle
    over 1 cm above its knee, on either side (a kick past the horizontal); a knee within the
    centimetre is not counted. It read 0 whatever the poses would pass unseen."""
    from kitsuke.core.lower_body import ANKLE, KNEE, LowerBody

    pos = _standing(5)
    cor = pos.copy()
    cor[0, KNEE["l"], 1] = 0.905  # 5 mm above the hip: within the tolerance
    cor[2, ANKLE["r"], 1] = 0.505  # 5 mm above its knee: within it too
    cor[1, ANKLE["l"], 1] = 0.55  # the left ankle 5 cm above its knee
    cor[3:, KNEE["r"], 1] = 0.92  # the right knee 2 cm above its hip
    raw = LowerBody(pos, np.array([True] * 4 + [False] * 2 + [True] * 3 + [False] * 2), 0.1)
    assert evaluate(raw, _hand_result(cor), profile).above_pivot_frames == 3
    assert evaluate(raw, _hand_result(pos), profile).above_pivot_frames == 0


def test_velocity_correlation_is_the_same_whichever_way_the_clip_faces(read_clip):
    """One mean over every x, y and z together read the CMU walk's paper correction 0.715 facing
    as captured and 0.719-0.723 turned 90-270° about Y; each joint about its own mean step, a
    turn (and a move) of the whole clip leaves it as it is."""
    from scipy.spatial.transform import Rotation

    from kitsuke.correction.metrics import velocity_correlation

    clip = read_clip("cmu_02_01_walk")
    lower = lower_body_from_motion(clip.motion, clip.mapping)
    prof = load_profile()
    raw, cor = lower.positions_m, make_corrector("paper", prof).correct(lower).positions_m
    base = velocity_correlation(raw, cor)
    assert 0.0 < base < 1.0
    for deg in (90.0, 180.0, 270.0, 33.0):
        turn = Rotation.from_euler("y", deg, degrees=True).as_matrix()
        turned_raw, turned_cor = (p @ turn.T + [5.0, 0.0, -70.0] for p in (raw, cor))
        assert velocity_correlation(turned_raw, turned_cor) == pytest.approx(base, abs=1e-12), deg


def test_velocity_correlation_of_one_frame_is_undefined_of_two_still_ones_full():
    import math

    from kitsuke.correction.metrics import velocity_correlation

    pose = np.random.default_rng(0).normal(size=(1, 11, 3))
    assert math.isnan(velocity_correlation(pose, pose))  # a one-frame clip read 1.0: nothing moves
    two = np.random.default_rng(1).normal(size=(2, 11, 3))  # one step a joint: its own mean, any motion 1.0
    assert math.isnan(velocity_correlation(two, two[::-1]))
    from kitsuke.correction.metrics import COLUMNS

    (shown,) = [fmt for key, _, fmt in COLUMNS if key == "velocity_correlation"]
    assert shown(math.nan) == "n/a" and shown(0.4815) == "0.481"  # the table printed "nan"
    still = np.repeat(pose, 5, axis=0)
    assert velocity_correlation(still, still) == 1.0
    moving = still + np.linspace(0.0, 1.0, 5)[:, None, None] ** 2
    assert math.isnan(velocity_correlation(still, moving))
