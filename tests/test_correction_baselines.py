"""Baselines share the corrector interface and do what they claim."""

import math

import numpy as np
import pytest

from kitsuke.core.lower_body import HIP, KNEE, LowerBody, heading_frames, lower_body_from_motion
from kitsuke.core.mapping import find_mapping
from kitsuke.correction.baselines import METHODS, HipClampCorrector, NoCorrection, make_corrector
from kitsuke.correction.profile import load_profile
from kitsuke.experiment.paper_motions import PAPER_MOTIONS, paper_motion


def _lower(name):
    m = paper_motion(name)
    return lower_body_from_motion(m, find_mapping(m.skeleton, name))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("motion", PAPER_MOTIONS)
def test_stream_equals_batch(method, motion):
    lower = _lower(motion)
    c = make_corrector(method, load_profile())
    batch = c.correct(lower)
    c.reset()
    stream = np.stack([c.step(p).positions_m for p in lower.positions_m])
    assert np.abs(stream - batch.positions_m).max() < 1e-12
    assert batch.method == method


def test_clamp_takes_a_knee_at_its_hip_without_a_warning():
    """A knee at its hip divided 0 by 0 (a RuntimeWarning on every such frame); it is left as it is."""
    import warnings

    lower = _lower("front_lift")
    pose = lower.positions_m[:1].copy()
    pose[0, KNEE["l"]] = pose[0, HIP["l"]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = HipClampCorrector().step(pose[0])
    assert np.isfinite(out.positions_m).all()
    np.testing.assert_array_equal(out.positions_m[KNEE["l"]], pose[0, KNEE["l"]])


def test_none_is_identity():
    lower = _lower("side_spread")
    r = NoCorrection().correct(lower)
    assert np.array_equal(r.positions_m, lower.positions_m)
    assert not r.changed.any()


def _thigh_angles_deg(positions_m, side):
    """(F,) flexion (toward forward) and abduction (toward the leg's own side) of ``side``'s
    hip -> knee direction from straight down, degrees, in the body frame worked out here from
    the hips: lateral the floor direction right hip -> left hip, forward lateral x up."""
    lat = positions_m[:, HIP["l"]] - positions_m[:, HIP["r"]]
    lat[:, 1] = 0.0
    lat /= np.linalg.norm(lat, axis=1, keepdims=True)
    fwd = np.cross(lat, [0.0, 1.0, 0.0])
    out = lat if side == "l" else -lat
    u = positions_m[:, KNEE[side]] - positions_m[:, HIP[side]]
    down = -u[:, 1]
    return (np.degrees(np.arctan2(np.einsum("fi,fi->f", u, fwd), down)),
            np.degrees(np.arctan2(np.einsum("fi,fi->f", u, out), down)))


def test_clamp_keeps_thigh_within_limits():
    """Each of the clamp's four limits holds, on a motion that goes past it: flexion on the
    front lift, abduction on the side spread (either leg), extension on a hand-built backward
    swing. Only flexion was checked: dropping the abduction clamp or the extension limit passed."""
    lower = _lower("front_lift")
    clamp = HipClampCorrector(flexion_max_rad=math.radians(30))
    r = clamp.correct(lower)
    _, fwd = heading_frames(r.positions_m)
    u = r.positions_m[:, KNEE["r"]] - r.positions_m[:, HIP["r"]]
    flex = np.degrees(np.arctan2(np.einsum("fi,fi->f", u, fwd), -u[:, 1]))
    assert flex.max() <= 30.0 + 1e-6
    assert r.changed.any()
    # The raw lift went far beyond it.
    u0 = lower.positions_m[:, KNEE["r"]] - lower.positions_m[:, HIP["r"]]
    assert np.degrees(np.arctan2(np.einsum("fi,fi->f", u0, fwd), -u0[:, 1])).max() > 70

    spread = _lower("side_spread")
    default = HipClampCorrector()  # 30° flexion, 10° extension, 15° abduction, 10° adduction
    r = default.correct(spread)
    raw_abd = max(_thigh_angles_deg(spread.positions_m, s)[1].max() for s in "lr")
    assert raw_abd > 25.0  # the raw spread goes well past 15°
    for s in "lr":
        flex, abd = _thigh_angles_deg(r.positions_m, s)
        assert abd.max() <= 15.0 + 1e-6 and abd.min() >= -10.0 - 1e-6, s
        assert -10.0 - 1e-6 <= flex.min() and flex.max() <= 30.0 + 1e-6, s

    # A backward swing of the right thigh to 40° behind, hand-built: past the 10° extension limit.
    pos = _right_thigh_swing([0.0, 0.0, -1.0])
    assert _thigh_angles_deg(pos, "r")[0].min() == pytest.approx(-40.0)
    r = default.correct(LowerBody(pos, np.ones(11, dtype=bool), 1 / 30))
    flex, abd = _thigh_angles_deg(r.positions_m, "r")
    assert flex.min() == pytest.approx(-10.0, abs=1e-6) and np.abs(abd).max() < 1e-6
    assert np.array_equal(r.positions_m[:2], pos[:2])  # 0° and 5° behind, within the limit: left as they were


def test_clamp_holds_adduction():
    """The right thigh swung 40° across toward the left leg is held at the 10° adduction limit,
    with no flexion added; no shared or paper motion crosses a leg that far, so without this
    dropping the adduction limit passed every test."""
    pos = _right_thigh_swing([1.0, 0.0, 0.0])  # +X: toward the left hip, across the body
    assert _thigh_angles_deg(pos, "r")[1].min() == pytest.approx(-40.0)
    r = HipClampCorrector().correct(LowerBody(pos, np.ones(11, dtype=bool), 1 / 30))
    flex, abd = _thigh_angles_deg(r.positions_m, "r")
    assert abd.min() == pytest.approx(-10.0, abs=1e-6) and np.abs(flex).max() < 1e-6
    assert np.array_equal(r.positions_m[:3], pos[:3])  # 0°, 5° and 10° across: left as they were
    assert r.needed.sum() == 6
    thigh = np.linalg.norm(r.positions_m[:, KNEE["r"]] - r.positions_m[:, HIP["r"]], axis=1)
    assert np.abs(thigh - 0.42).max() < 1e-12


def _right_thigh_swing(toward) -> np.ndarray:
    """(9, 11, 3) poses, metres: hips 0.2 m apart at 0.9 m facing +Z (the left hip at +X), legs
    straight down (thigh and shank 0.42 m), the right thigh swung from straight down toward the
    horizontal unit vector ``toward`` by 0-40° in 5° steps, its shank and foot hanging below."""
    swing = np.radians(np.linspace(0.0, 40.0, 9))
    toward = np.asarray(toward, dtype=float)
    pos = np.zeros((swing.size, 11, 3))
    for side, x in (("l", 0.1), ("r", -0.1)):
        hip, n = HIP[side], 5 if side == "l" else 10
        pos[:, hip] = [x, 0.9, 0.0]
        phi = swing if side == "r" else np.zeros_like(swing)
        thigh = (np.sin(phi)[:, None] * toward + np.cos(phi)[:, None] * [0.0, -1.0, 0.0]) * 0.42
        pos[:, hip + 1] = pos[:, hip] + thigh  # knee
        pos[:, hip + 2:n + 1] = (pos[:, hip + 1] + [0.0, -0.42, 0.0])[:, None]  # ankle, heel, toe
    pos[:, 0] = [0.0, 0.9, 0.0]
    return pos


def test_paper_literal_re_chooses_the_target_every_frame(read_clip, profile):
    """paper-literal is the text read literally, the target leg chosen anew on every frame: on the
    walks it jumps to the other leg mid-correction and the leg let go snaps back, a step over 3x
    the raw motion's largest (CMU walk 3.6x, Bandai walk 3.7x). Kept sticky, as the default does,
    it read 1.8x and 1.0x: make_corrector dropping sticky_target=False passed every test."""
    from kitsuke.correction.metrics import evaluate

    for stem in ("cmu_02_01_walk", "bandai_walk_feminine_001"):
        clip = read_clip(stem)
        lower = lower_body_from_motion(clip.motion, clip.mapping)
        rep = evaluate(lower, make_corrector("paper-literal", profile).correct(lower), profile)
        assert rep.method == "paper-literal" and rep.step_ratio > 3.0, (stem, rep.step_ratio)


def test_unknown_method():
    profile = load_profile()
    with pytest.raises(ValueError, match="unknown method 'magic'"):
        make_corrector("magic", profile)


@pytest.mark.parametrize("limits", [{"flexion_max_rad": math.pi / 2}, {"adduction_max_rad": -0.1},
                                    {"abduction_max_rad": 2.0}])
def test_clamp_limits_must_lie_below_a_right_angle(limits):
    """A 90° limit puts tan(90°) in the clamped direction: refused, as is a negative one."""
    with pytest.raises(ValueError, match=r"\[0, 90°\)"):
        HipClampCorrector(**limits)


def test_clamp_turns_the_shank_with_the_thigh_and_records_the_swing_on_its_own_leg():
    """The right thigh 40° across is held at 10°: a 30° swing, recorded in the right leg's row
    (the left's stays zero), and the shank turned by the same rotation, its length kept."""
    from scipy.spatial.transform import Rotation

    from kitsuke.core.lower_body import ANKLE

    pos = _right_thigh_swing([1.0, 0.0, 0.0])
    r = HipClampCorrector().correct(LowerBody(pos, np.ones(11, dtype=bool), 1 / 30))
    assert not r.rotvec_rad[:, 0].any()
    assert np.linalg.norm(r.rotvec_rad[-1, 1]) == pytest.approx(math.radians(30.0), abs=1e-9)
    for f in range(3, 9):
        shank = r.positions_m[f, ANKLE["r"]] - r.positions_m[f, KNEE["r"]]
        turned = Rotation.from_rotvec(r.rotvec_rad[f, 1]).apply(pos[f, ANKLE["r"]] - pos[f, KNEE["r"]])
        np.testing.assert_allclose(shank, turned, atol=1e-12)
        assert np.linalg.norm(shank) == pytest.approx(0.42, abs=1e-12)


def test_clamp_counts_the_frames_of_either_leg():
    """The left thigh across on frames 0-2 and the right on frames 5-7: all six frames needed a
    clamp, the two between none (the right leg's frames do not replace the left's)."""
    right = _right_thigh_swing([1.0, 0.0, 0.0])
    standing, across = right[0], right[-1]
    mirrored = across.copy()  # the same pose with the legs' roles swapped: X negated, sides swapped
    mirrored[:, 0] *= -1.0
    mirrored[1:6], mirrored[6:11] = mirrored[6:11].copy(), mirrored[1:6].copy()
    pos = np.stack([mirrored] * 3 + [standing] * 2 + [across] * 3)
    r = HipClampCorrector().correct(LowerBody(pos, np.ones(11, dtype=bool), 1 / 30))
    assert r.needed.tolist() == [True] * 3 + [False] * 2 + [True] * 3


def test_none_checks_the_pose_and_gives_a_copy():
    pose = _lower("side_spread").positions_m[0]
    out = NoCorrection().step(pose)
    out.positions_m[0, 0] += 1.0
    assert pose[0, 0] != out.positions_m[0, 0]  # the input is left as it was
    with pytest.raises(ValueError):
        NoCorrection().step(np.zeros((1, 11, 3)))
