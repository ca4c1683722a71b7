"""Figures of merit."""

import numpy as np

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


def test_beyond_reach_is_the_farthest_joint_and_none_without_reach(profile):
    from kitsuke.core.lower_body import HIP, KNEE, heading_frames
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
    assert worst.max() > 0.1  # the lifted knee, far out of its reach raw
    assert beyond_reach_m(lower.positions_m, provisional_profile()) is None
