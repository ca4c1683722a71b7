"""The paper's experiment end to end: generated motions, corrected, inside K."""

import numpy as np
import pytest

from kitsuke.core.lower_body import ANKLE, HIP, KNEE, lower_body_from_motion
from kitsuke.core.mapping import find_mapping
from kitsuke.correction.metrics import evaluate
from kitsuke.correction.paper import PaperCorrector
from kitsuke.correction.profile import load_profile
from kitsuke.experiment.paper_motions import PAPER_MOTIONS, envelope, paper_clip, paper_motion
from kitsuke.sink.bvh import write_bvh
from kitsuke.source.bvh import read_bvh


def test_envelope_rises_holds_falls():
    t = np.linspace(0, 5.5, 1101)
    e = envelope(t, 2.0, 1.0, 0.25)
    assert e[0] == 0 and e[-1] == 0 and np.isclose(e.max(), 1.0)
    assert np.all(np.abs(np.diff(e)) < 0.01)


@pytest.mark.parametrize("name", PAPER_MOTIONS)
def test_paper_motion_end_to_end(name):
    motion = paper_motion(name)
    mapping = find_mapping(motion.skeleton, name)
    lower = lower_body_from_motion(motion, mapping)
    prof = load_profile()
    result = PaperCorrector(prof).correct(lower)
    rep = evaluate(lower, result, prof)
    assert rep.raw_violation_frames > 20  # the raw motion is kimono-impossible
    assert rep.violation_frames == 0
    assert rep.untouched_deviation_m == 0.0
    assert rep.step_ratio <= 1.0 + 1e-9
    # Standing frames at both ends are untouched; the raised right leg is held low.
    assert not result.changed[:5].any() and not result.changed[-5:].any()
    p = result.positions_m
    assert (p[:, KNEE["r"], 1] <= p[:, HIP["r"], 1]).all()
    assert (p[:, ANKLE["r"], 1] <= p[:, KNEE["r"], 1]).all()
    raw_lift = lower.positions_m[:, ANKLE["r"], 1].max() - lower.positions_m[0, ANKLE["r"], 1]
    cor_lift = p[:, ANKLE["r"], 1].max() - p[0, ANKLE["r"], 1]
    assert cor_lift < 0.5 * raw_lift


def test_unknown_motion():
    with pytest.raises(ValueError):
        paper_motion("cartwheel")


@pytest.mark.parametrize("name", PAPER_MOTIONS)
def test_paper_clip_is_what_reading_its_own_bvh_gives(name, tmp_path):
    clip = paper_clip(name, fps=24.0)
    write_bvh(tmp_path / "m.bvh", clip.document)
    back = read_bvh(tmp_path / "m.bvh")
    assert (back.units, back.scale_m) == (clip.units, clip.scale_m)  # the leg length finds the cm it was written in
    assert back.mapping.joints == clip.mapping.joints
    assert np.array_equal(back.additive_positions, clip.additive_positions)
    assert back.motion.n_frames == clip.motion.n_frames and np.isclose(back.motion.frame_time_s, 1 / 24)
    assert np.abs(back.motion.positions_m() - clip.motion.positions_m()).max() < 1e-6


def test_the_envelope_falls_as_it_rises():
    """Symmetric about the middle of the hold: e(t) = e(T - t)."""
    t = np.linspace(0.0, 6.0, 601)  # 0.5 s still, 2 rising, 1 held, 2 falling, 0.5 still
    e = envelope(t, 2.0, 1.0, 0.5)
    np.testing.assert_allclose(e, e[::-1], atol=1e-12)


@pytest.mark.parametrize("name, peak_deg", [("side_spread", 60.0), ("front_lift", 80.0)])
def test_the_paper_motions_at_their_peak(name, peak_deg):
    """6 s at 30 fps, both ends counted: 181 frames. At the peak the right thigh is the default
    angle from straight down, out to the right (-X) for the spread, forward (+Z) for the lift,
    whose knee bends (the shank turned down from the line of the thigh, not up past it)."""
    motion = paper_motion(name)
    assert motion.n_frames == 181
    lower = lower_body_from_motion(motion, find_mapping(motion.skeleton, name))
    mid = motion.n_frames // 2
    p0, p = lower.positions_m[0], lower.positions_m[mid]
    thigh = p[KNEE["r"]] - p[HIP["r"]]
    angle = np.degrees(np.arccos(-thigh[1] / np.linalg.norm(thigh)))
    assert angle == pytest.approx(peak_deg, abs=1e-6)
    if name == "side_spread":
        assert p[ANKLE["r"], 0] < p0[ANKLE["r"], 0] - 0.3
    else:
        assert p[KNEE["r"], 2] > p0[KNEE["r"], 2] + 0.3
        shank, along = p[ANKLE["r"]] - p[KNEE["r"]], thigh / np.linalg.norm(thigh)
        assert np.cross(along, shank)[0] > 0.1  # turned down from the thigh's line: flexed, not hyperextended
