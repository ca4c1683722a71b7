"""Paper §3.2: the corrector on the real clips, property tests, and swing_angle."""

import dataclasses
import itertools
import math
from typing import ClassVar

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, example, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from kitsuke.core.lower_body import (
    ANKLE,
    HEEL,
    HIP,
    KNEE,
    PELVIS,
    TOE,
    LowerBody,
    heading_frames,
    lower_body_from_motion,
)
from kitsuke.core.mapping import find_mapping
from kitsuke.correction.baselines import make_corrector
from kitsuke.correction.metrics import beyond_reach_m
from kitsuke.correction.paper import (
    START_TOL_M,
    OwnRegion,
    PaperCorrector,
    _swing_along,
    swing_angle,
)
from kitsuke.correction.profile import ConstraintProfile, LevelRegion
from kitsuke.correction.region import (
    Ellipse,
    ETable,
    body_theta,
    nearest_point,
    reach_excess_batch,
    separation_excess_batch,
)

TOL_M = 0.01
BONES = [(HIP[s], KNEE[s]) for s in "lr"] + [(KNEE[s], ANKLE[s]) for s in "lr"] + [
    (ANKLE[s], TOE[s]) for s in "lr"] + [(ANKLE[s], HEEL[s]) for s in "lr"]
LEGS = [KNEE["l"], ANKLE["l"], KNEE["r"], ANKLE["r"]]
LEVELS = (("knee", KNEE["l"], KNEE["r"], 0), ("ankle", ANKLE["l"], ANKLE["r"], 1))


# ---------------------------------------------------------------- shared checks

def _excess(positions, profile):
    """{level: (F,) separation excess of the corrected pose in its own K}."""
    lateral, _ = heading_frames(positions)
    return {lv: separation_excess_batch(positions, l, r, lateral, profile.level(lv)) for lv, l, r, _ in LEVELS}


def _check_bones(raw, out):
    for a, b in BONES:
        np.testing.assert_allclose(
            np.linalg.norm(out[:, a] - out[:, b], axis=1), np.linalg.norm(raw[:, a] - raw[:, b], axis=1),
            rtol=0, atol=1e-9, err_msg=f"bone {a}-{b}",
        )


def _check_untouched(raw, result):
    keep = ~result.changed
    assert np.array_equal(result.positions_m[keep], raw[keep])
    # pelvis and hips are never moved
    assert np.array_equal(result.positions_m[:, [PELVIS, HIP["l"], HIP["r"]]], raw[:, [PELVIS, HIP["l"], HIP["r"]]])


def _stream(corrector, raw):
    corrector.reset()
    return [corrector.step(p) for p in raw]


def _check_stream_equals_batch(corrector, lower, result):
    frames = _stream(corrector, lower.positions_m)
    np.testing.assert_allclose(np.stack([f.positions_m for f in frames]), result.positions_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.stack([f.rotvec_rad for f in frames]), result.rotvec_rad, rtol=0, atol=1e-12)
    assert [f.needed for f in frames] == result.needed.tolist()
    assert np.array_equal(np.stack([f.unreachable for f in frames]), result.unreachable)


def _max_step(positions):
    """Largest per-frame displacement of the knees and ankles, metres."""
    return float(np.linalg.norm(np.diff(positions[:, LEGS], axis=0), axis=2).max())


# ---------------------------------------------------------------- the real clips

@pytest.fixture(scope="module")
def corrected(read_clip, profile):
    cache = {}

    def get(stem):
        if stem not in cache:
            clip = read_clip(stem)
            lower = lower_body_from_motion(clip.motion, clip.mapping)
            corrector = PaperCorrector(profile)
            cache[stem] = (lower, corrector, corrector.correct(lower))
        return cache[stem]

    return get


def test_clip_no_violations(corrected, profile, clip_stem):
    _, _, result = corrected(clip_stem)
    assert result.method == "paper"
    for lv, ex in _excess(result.positions_m, profile).items():
        bad = np.flatnonzero(ex > TOL_M)
        assert bad.size == 0, f"{lv}: {bad.size} frames outside K, worst {ex.max():.4f} m at frame {bad[:5]}"


def test_clip_bones_kept(corrected, clip_stem):
    lower, _, result = corrected(clip_stem)
    _check_bones(lower.positions_m, result.positions_m)


def test_clip_untouched_frames_equal_raw(corrected, clip_stem):
    lower, _, result = corrected(clip_stem)
    _check_untouched(lower.positions_m, result)
    # a frame is changed only where the correction was needed
    assert not np.any(result.changed & ~result.needed)


def test_clip_stream_equals_batch(corrected, clip_stem):
    lower, corrector, result = corrected(clip_stem)
    _check_stream_equals_batch(corrector, lower, result)


@pytest.mark.parametrize("method", ["per-frame", "paper-literal", "paper-no-reach"])
def test_clip_stream_equals_batch_for_the_baselines_too(read_clip, profile, clip_stem, method):
    """per-frame's batch dropped a running correction's target and rows between its flagged
    frames, which the stream keeps: it differed from the stream on 48-358 frames of seven clips,
    by up to 19 cm (the jete). paper-literal's (no own region) is checked alongside."""
    clip = read_clip(clip_stem)
    lower = lower_body_from_motion(clip.motion, clip.mapping)
    corrector = make_corrector(method, profile)
    _check_stream_equals_batch(corrector, lower, corrector.correct(lower))


def test_a_leg_a_swing_lets_go_eases_out(corrected, profile):
    """The leg-above-hip clip's frame 313: the knee level's target goes from the right leg to
    the left. Let go at once (``ease_release=False``) the right leg is back at its raw pose in
    that frame, its knee 16.7 cm from where it was; eased out as a let-go leg is, 3.9 cm."""
    from kitsuke.correction.metrics import TRACKED, largest_steps_m

    lower, _, eased = corrected("cmu_05_05_leg_above_hip_cc")
    at_once = PaperCorrector(profile, ease_release=False).correct(lower)
    assert largest_steps_m(at_once.positions_m[:, TRACKED])[312] > 0.15
    assert largest_steps_m(eased.positions_m[:, TRACKED])[312] < 0.05
    assert not np.array_equal(at_once.positions_m[:313], eased.positions_m[:313])  # and earlier, from frame 241
    for result in (at_once, eased):
        assert max(float(ex.max()) for ex in _excess(result.positions_m, profile).values()) <= TOL_M


def test_a_corrected_clip_corrected_again_is_left_as_it_is(corrected, profile, clip_stem):
    """A second pass starts a correction only where the first left a joint past its reach,
    which it does where taking it in would outrun the raw motion (``_frame_steady``); a clip
    with no such frame comes back exactly. (Before the start's own slack, START_TOL_M, the
    second pass moved the Bandai kick again on 148 frames, by up to 8.3 cm.)"""
    lower, _, result = corrected(clip_stem)
    again = PaperCorrector(profile).correct(LowerBody(result.positions_m, lower.present, lower.frame_time_s))
    past = beyond_reach_m(result.positions_m, profile) > 1e-5
    starts = np.flatnonzero(again.needed & ~np.r_[False, again.needed[:-1]])
    assert past[starts].all(), (starts, np.flatnonzero(past))
    if not past.any():
        assert np.array_equal(again.positions_m, result.positions_m)


def test_a_nanometre_on_the_input_moves_the_output_by_no_more_than_a_micrometre(corrected, profile, clip_stem):
    """Input that differs by rounding (a clip written by another tool, 2e-8 m) corrects to the
    same motion. A joint that the last frame's swing left on its reach read 1.4e-17 m past it
    or 0.0, and the swing then took another direction: 1e-9 m of noise moved the Bandai
    kick's output 6.7 cm and the jete's 23 cm. Now 0.34 um at most, on the CMU walk."""
    lower, _, result = corrected(clip_stem)
    rng = np.random.default_rng(0)
    noisy = lower.positions_m + rng.normal(0.0, 1e-9, lower.positions_m.shape)
    again = PaperCorrector(profile).correct(LowerBody(noisy, lower.present, lower.frame_time_s))
    moved = np.linalg.norm(again.positions_m - result.positions_m, axis=2)
    assert moved.max() < 1e-6, (moved.max(), np.flatnonzero(moved.max(axis=1) >= 1e-6)[:5])


def test_clip_knees_not_left_above_hips(corrected, clip_stem):
    # the swing goes down: a corrected knee ends at or below its hip unless reported unreachable
    _, _, result = corrected(clip_stem)
    out = result.positions_m
    for s in "lr":
        above = (out[:, KNEE[s], 1] > out[:, HIP[s], 1] + 1e-9) & result.changed & ~result.unreachable[:, 0]
        n = int(above.sum())
        assert n == 0, (
            f"{s}: {n} corrected frames leave the knee above its hip (by up to "
            f"{(out[above, KNEE[s], 1] - out[above, HIP[s], 1]).max():.3f} m), frames {np.flatnonzero(above)[:5]}"
        )


def test_bow_is_left_alone(corrected):
    lower, _, result = corrected("bandai_bow_normal_001")
    assert not result.changed.any()
    assert not result.needed.any()
    assert np.array_equal(result.positions_m, lower.positions_m)


@pytest.mark.parametrize("stem", ["cmu_02_01_walk", "bandai_walk_feminine_001"])
def test_walks_are_corrected_where_they_stride_past_the_kimono(corrected, profile, stem, record_property):
    # Acquired komon M: E alone corrected 82 % of both walks' frames; with each
    # leg's reach (a foot about 7-20 cm from below its hip), 98-99 %: both walks
    # stride farther than the kimono lets a foot go on almost every frame. The
    # frames left alone are inside every region and untouched (checked above);
    # here: the correction is not applied where nothing is outside.
    lower, _, result = corrected(stem)
    share = float(result.changed.mean())
    record_property("changed_share", share)
    print(f"{stem}: {share:.1%} of frames changed")
    assert 0.5 < share < 1.0
    lateral, _ = heading_frames(lower.positions_m)
    inside = np.ones(len(lower.positions_m), dtype=bool)
    for lv, l, r, _ in LEVELS:
        inside &= separation_excess_batch(lower.positions_m, l, r, lateral, profile.level(lv)) <= START_TOL_M
        for s, j in (("l", l), ("r", r)):
            inside &= reach_excess_batch(lower.positions_m, j, HIP[s], lateral, profile.level(lv).reach, s) <= START_TOL_M
    first = ~np.r_[False, result.changed[:-1]]  # no correction running on from the frame before
    assert not result.changed[inside & first].any()
    # and a frame with a joint beyond its reach or the pair outside K is corrected
    assert result.needed[~inside].all()


@pytest.mark.parametrize("stem", ["side_spread", "front_lift", "bandai_kick_normal_001", "cmu_135_04_front_kick_daz",
                                  "cmu_02_01_walk"])
def test_corrected_joints_end_within_their_reach(corrected, profile, stem, record_property):
    # Each knee and ankle ends within its own reach from its hip; where the
    # E/K swing must pass it to get the pair inside K, K wins. Measured: 0.0 on
    # the paper's motions and the Bandai kick, 0.1-0.2 cm on the Daz kick,
    # 2.0 cm on the CMU walk (jete 4.2, leg above hip 3.1: README, "Correction").
    limit = {"cmu_02_01_walk": 0.025, "cmu_135_04_front_kick_daz": 0.005}.get(stem, 1e-3)
    if stem in ("side_spread", "front_lift"):
        from kitsuke.experiment.paper_motions import paper_motion

        motion = paper_motion(stem)
        out = PaperCorrector(profile).correct(lower_body_from_motion(motion, find_mapping(motion.skeleton, stem))).positions_m
    else:
        out = corrected(stem)[2].positions_m
    worst = float(beyond_reach_m(out, profile).max())
    record_property("reach_excess_m", worst)
    assert worst <= limit, worst


WALKS = ("cmu_02_01_walk", "bandai_walk_feminine_001")
WALK_STEP_RATIO = 1.4  # the reach's own projection outruns a walk's swinging foot by up to 1.38 (README)


def test_clip_stays_continuous(corrected, clip_stem, record_property):
    # The issue: on the kicks and dances no jump larger than the raw motion's
    # own largest (ratio <= 1.05); measured 0.50-0.85 on them, 1.00 on the bow.
    # The walks, 1.10 (CMU) and 1.26 (Bandai), are held to WALK_STEP_RATIO.
    lower, _, result = corrected(clip_stem)
    ratio = _max_step(result.positions_m) / _max_step(lower.positions_m)
    record_property("max_step_ratio", ratio)
    assert ratio <= (WALK_STEP_RATIO if clip_stem in WALKS else 1.05), ratio


@pytest.mark.parametrize("stem", ["bandai_kick_normal_001", "cmu_135_04_front_kick_daz",
                                  "cmu_05_05_leg_above_hip_cc", "cmu_05_03_side_arabesque_cc",
                                  "cmu_05_06_dance_jete"])
def test_kicks_and_dances_mostly_corrected(corrected, stem):
    _, _, result = corrected(stem)
    assert result.changed.mean() > 0.5  # kimono-impossible motions


@pytest.mark.parametrize("name", ["komon-S", "komon-L", "furisode-M", "yukata-M", "provisional_komon_M"])
def test_other_profiles_keep_every_clip_continuous(read_clip, clip_info, name):
    # The continuity holds on every shipped profile, not only the default it
    # was tuned on: without the hand-over the worst clip reaches up to 1.52 (furisode M).
    from importlib import resources

    from kitsuke.correction.profile import load_profile

    prof = load_profile(resources.files("kitsuke.correction").joinpath("data", f"{name}.json"))
    worst = {}
    for stem in sorted(clip_info):
        clip = read_clip(stem)
        lower = lower_body_from_motion(clip.motion, clip.mapping)
        result = PaperCorrector(prof).correct(lower)
        assert not (max(e.max() for e in _excess(result.positions_m, prof).values()) > TOL_M), stem
        worst[stem] = _max_step(result.positions_m) / _max_step(lower.positions_m)
    assert max(v for k, v in worst.items() if k not in WALKS) <= 1.05, worst
    assert max(worst[k] for k in WALKS) <= WALK_STEP_RATIO, worst


def test_planted_foot_is_not_swung_after_a_kick(corrected):
    """Bandai kick: both knees at one height at frame 0, so the paper's rule picks the standing
    leg as target; when the right foot kicks up, the correction hands over to it and the planted
    left foot stays nearly put: 4.6 cm off its raw place on average and never raised above it on
    the 67 frames the right ankle is 10 cm or more above the left. Without the hand-over the
    planted foot is swung: 6.9 cm on average, raised up to 1.3 cm (bounds of 10 and 20 cm let
    that pass)."""
    lower, _, result = corrected("bandai_kick_normal_001")
    raw, out = lower.positions_m, result.positions_m
    planted = raw[:, ANKLE["r"], 1] > raw[:, ANKLE["l"], 1] + 0.10
    assert planted.sum() > 30
    moved = np.linalg.norm(out[planted, ANKLE["l"]] - raw[planted, ANKLE["l"]], axis=1)
    assert moved.mean() < 0.055, moved.mean()
    assert (out[planted, ANKLE["l"], 1] - raw[planted, ANKLE["l"], 1]).max() < 0.005


def test_handover_eases_the_let_go_leg_back(corrected):
    # Bandai kick, thigh level: while a hand-over runs, the let-go leg's carried
    # rotation only shrinks (or is kept whole) until it is gone, and no joint
    # steps beyond the raw clip's own largest step meanwhile. (On other clips
    # the let-go leg can be swung again when the new target alone cannot get
    # the pair inside, and the carry grows by that swing: see ``_handoff``.)
    # A hand-over must happen at all: the runs counted also come from a released leg eased back
    # (``ease_release``), which this clip has without one. A hand-over is the thigh level's target
    # going to the other leg, with a carry, on a frame where that leg's raw ankle is lifted clear.
    lower, corrector, _ = corrected("bandai_kick_normal_001")
    corrector.reset()
    raw = lower.positions_m
    prev, angles, runs, handovers, target = None, [], 0, 0, None
    for i, pose in enumerate(raw):
        out = corrector.step(pose).positions_m
        carry = corrector._carry[0]
        side, before, target = corrector._target[0], target, corrector._target[0]
        if carry and before is not None and side not in (None, before):
            handovers += pose[ANKLE[side], 1] > pose[ANKLE[before], 1] + corrector.lift_margin_m
        if carry:
            angles.append(max(float(np.linalg.norm(v)) for v in carry.values()))
            assert np.linalg.norm(out[LEGS] - prev[LEGS], axis=1).max() <= _max_step(raw), i
        elif angles:
            runs += 1
            assert all(b <= a + 1e-12 for a, b in itertools.pairwise(angles)), angles
            angles = []
        prev = out
    assert runs >= 1 and handovers >= 1, (runs, handovers)


# ---------------------------------------------------------------- property tests

class SmoothLegs:
    """Random smooth leg motions on the synthetic skeleton (conftest ``Synth``)."""

    # dof: (joint, axis, amplitude scale rad) -- hips 3 dof, knees flex, root yaw
    DOFS: ClassVar = [(1, 0, 1.4), (1, 1, 0.4), (1, 2, 0.9), (5, 0, 1.4), (5, 1, 0.4), (5, 2, 0.9),
            (2, 0, 1.3), (6, 0, 1.3), (0, 1, 0.8)]
    # Each dof sums 3 harmonics of amplitude up to scale/2 and angular frequency
    # up to 0.03 rad/frame: at most 1.5x its scale in all, and (hip flexion) at
    # most 0.063 rad, 2.7 cm at the knee, per frame.
    MAX_RATE = 0.025

    @classmethod
    def motion(cls, synth, coefs, n_frames, scale):
        """coefs (len(DOFS) + 2, 3, 3) in [0, 1]: amplitude, frequency, phase of 3 harmonics per dof."""
        t = np.arange(n_frames)[:, None]

        def smooth(c, amp):
            a = 0.5 * amp * (2 * c[:, 0] - 1)
            w = 0.005 + cls.MAX_RATE * c[:, 1]
            return np.sum(a * np.sin(w * t + 2 * math.pi * c[:, 2]), axis=1)

        sk = synth.skeleton()
        rv = np.zeros((n_frames, sk.n_joints, 3))
        for k, (j, axis, amp) in enumerate(cls.DOFS):
            v = smooth(coefs[k], amp * scale)
            rv[:, j, axis] = -np.abs(v) if j in (2, 6) else v  # knees bend one way only
        root = np.zeros((n_frames, 3))
        root[:, 1] = synth.ROOT_HEIGHT
        root[:, 0] = smooth(coefs[-2], 0.3)
        root[:, 2] = smooth(coefs[-1], 0.3)
        m = synth.motion(sk, rv, root)
        return lower_body_from_motion(m, find_mapping(sk, "synthetic"))


def _jagged_level(rng):
    """The brief's random level: every E node drawn independently in 0.15-0.6 m."""
    return LevelRegion(rng.uniform(0.15, 0.6, int(rng.integers(2, 37))), rng.uniform(0.05, 0.2, 2))


def _smooth_level(rng):
    """A smooth random level (mean plus two low harmonics), as a measured E would be."""
    n = int(rng.integers(2, 37))
    th = np.arange(n) * math.pi / n
    e = rng.uniform(0.25, 0.45) + sum(
        rng.uniform(0, 0.08) * np.cos(2 * k * th + rng.uniform(0, 2 * math.pi)) for k in (1, 2)
    )
    return LevelRegion(np.clip(e, 0.15, 0.6), rng.uniform(0.05, 0.2, 2))


def _reaching_level(rng):
    """A smooth random level with a random reach for each leg (0.05-0.25 m, its own grid)."""
    from kitsuke.correction.profile import Reach

    level = _smooth_level(rng)
    m = int(rng.integers(2, 38))
    reach = Reach(np.linspace(90.0, 270.0, m), {s: rng.uniform(0.05, 0.25, m) for s in "lr"})
    return LevelRegion(level.E_m, level.rest_semi_axes_m, reach)


def _case(synth, seed, levels=None):
    """A random smooth motion and (unless ``levels`` is None) a random profile, from one seed.

    The numbers come from numpy's generator seeded by Hypothesis: drawn by
    Hypothesis itself (arrays of coefficients, lists of E values) the 30 examples
    kept repeating near-identical small cases and missed failures that about one
    numpy-drawn case in ten shows.
    """
    rng = np.random.default_rng(seed)
    coefs = rng.uniform(size=(len(SmoothLegs.DOFS) + 2, 3, 3))
    lower = SmoothLegs.motion(synth, coefs, int(rng.integers(20, 81)), rng.uniform(0.2, 1.0))
    if levels is None:
        return lower, None
    return lower, ConstraintProfile("random", levels(rng), levels(rng), provisional=True)


seeds = st.integers(0, 2**32 - 1)
# derandomize: the same examples every run, so CI does not flicker; no shrinking
# (a seed does not shrink), which also bounds the time a failure takes.
PROPS = settings(max_examples=30, deadline=None, derandomize=True,
                 phases=[Phase.explicit, Phase.generate], suppress_health_check=[HealthCheck.too_slow])


@PROPS
@given(seeds)
def test_property_bones_and_untouched_frames(synth, seed):
    lower, prof = _case(synth, seed, _jagged_level)
    result = PaperCorrector(prof).correct(lower)
    _check_bones(lower.positions_m, result.positions_m)
    _check_untouched(lower.positions_m, result)


EACH_PROFILE_KIND = pytest.mark.parametrize("level", [_jagged_level, _smooth_level], ids=["jagged", "smooth"])


@EACH_PROFILE_KIND
@PROPS
@given(seeds)
def test_property_stream_equals_batch(synth, level, seed):
    lower, prof = _case(synth, seed, level)
    corrector = PaperCorrector(prof)
    _check_stream_equals_batch(corrector, lower, corrector.correct(lower))


def _check_inside_when_reachable(lower, prof):
    result = PaperCorrector(prof).correct(lower)
    for lv, ex in _excess(result.positions_m, prof).items():
        li = 0 if lv == "knee" else 1
        bad = (ex > TOL_M) & ~result.unreachable[:, li]
        assert int(bad.sum()) == 0, (
            f"{lv}: frames {np.flatnonzero(bad)[:5]} outside own K by up to {ex[bad].max():.4f} m "
            f"with unreachable False (clip has any unreachable: {bool(result.unreachable.any())})"
        )


@EACH_PROFILE_KIND
@PROPS
@given(seeds)
def test_property_inside_K_when_reachable(synth, level, seed):
    _check_inside_when_reachable(*_case(synth, seed, level))


@PROPS
@given(seeds)
def test_property_with_each_legs_reach(synth, seed):
    # random profiles with a random reach: bones kept, untouched frames raw, stream equals
    # batch, inside K unless reported unreachable (the reach gives way to K)
    lower, prof = _case(synth, seed, _reaching_level)
    corrector = PaperCorrector(prof)
    assert corrector._reach is not None
    result = corrector.correct(lower)
    _check_bones(lower.positions_m, result.positions_m)
    _check_untouched(lower.positions_m, result)
    _check_stream_equals_batch(corrector, lower, result)
    _check_inside_when_reachable(lower, prof)


@PROPS
@given(seeds)
def test_property_packaged_profile(synth, profile, seed):
    lower, _ = _case(synth, seed)
    corrector = PaperCorrector(profile)
    result = corrector.correct(lower)
    _check_bones(lower.positions_m, result.positions_m)
    _check_untouched(lower.positions_m, result)
    _check_stream_equals_batch(corrector, lower, result)
    _check_inside_when_reachable(lower, profile)


def test_stream_equals_batch_regression(synth):
    """A case (jagged random profile) where stream and batch part by 1.4 mm.

    ``correct`` takes the lateral axis from ``heading_frames`` (numpy norm),
    ``step`` from ``paper._lateral`` (math.hypot): on 10 of these 76 frames they
    differ in the last bit (2e-16), and the frame-to-frame feedback through
    K_{τ-1} grows that to 1.4e-3 m by the end. Fed the same lateral, the two
    agree exactly. (Depends on numpy's PCG64 stream for seed 12.)
    """
    lower, prof = _case(synth, 12, _jagged_level)
    corrector = PaperCorrector(prof)
    _check_stream_equals_batch(corrector, lower, corrector.correct(lower))


# ---------------------------------------------------------------- swing_angle

def _swing(pivot, joint, phi, kx, kz):
    r = Rotation.from_rotvec(np.array([kx, 0.0, kz]) * phi).as_matrix()
    return np.asarray(pivot) + r @ (np.asarray(joint) - np.asarray(pivot))


def _in_ellipse(e, x, z):
    px, pz = x - e.cx, z - e.cz
    u, v = px * e.ux + pz * e.uz, -px * e.uz + pz * e.ux
    return (u / e.a) ** 2 + (v / e.b) ** 2


K = Ellipse(0.0, 0.0, 1.0, 0.0, 0.166, 0.142)  # about the packaged knee K, lateral major axis


def test_swing_hanging_knee_spread_sideways():
    hip = [0.3, 0.9, 0.0]
    knee = [0.3, 0.48, 0.0]  # thigh straight down, but the hip far out to the side
    phi, kx, kz, unreachable = swing_angle(hip, knee, K)
    assert not unreachable
    assert phi != 0.0
    assert math.hypot(kx, kz) == pytest.approx(1.0)
    new = _swing(hip, knee, phi, kx, kz)
    assert np.linalg.norm(new - hip) == pytest.approx(0.42, abs=1e-12)
    assert new[1] < hip[1]  # still below the hip
    # the smallest swing: onto the nearest boundary point, moving inward along x only
    np.testing.assert_allclose([new[0], new[2]], [0.166, 0.0], atol=1e-9)
    assert abs(phi) == pytest.approx(math.asin((0.3 - 0.166) / 0.42), abs=1e-9)


def test_swing_abducted_knee_comes_inside():
    hip = [0.1, 0.9, 0.02]
    knee = [0.1 + 0.42 * math.sin(0.6), 0.9 - 0.42 * math.cos(0.6), 0.05]
    phi, kx, kz, unreachable = swing_angle(hip, knee, K)
    assert not unreachable
    new = _swing(hip, knee, phi, kx, kz)
    assert _in_ellipse(K, new[0], new[2]) == pytest.approx(1.0, abs=1e-6)  # on the boundary
    _, _, d_before = nearest_point(K, knee[0], knee[2])
    assert math.hypot(new[0] - knee[0], new[2] - knee[2]) == pytest.approx(d_before, abs=1e-9)
    assert new[1] < hip[1]
    assert new[0] < knee[0]  # pulled in, not pushed out


def test_swing_inside_returns_zero():
    assert swing_angle([0.1, 0.9, 0.0], [0.1, 0.48, 0.0], K) == (0.0, 0.0, 0.0, False)
    assert swing_angle([0.05, 0.9, 0.0], [0.1, 0.5, 0.08], K) == (0.0, 0.0, 0.0, False)


def test_swing_inside_own_region_returns_zero():
    table = ETable(LevelRegion(np.full(8, 0.33), np.array([0.166, 0.142])))
    own = OwnRegion([-0.1, 0.48, 0.0], table, 1.0, 0.0)
    assert swing_angle([0.1, 0.9, 0.0], [0.1, 0.48, 0.0], K, own) == (0.0, 0.0, 0.0, False)


def test_swing_knee_above_hip_inside_K_is_brought_down():
    hip = [0.1, 0.9, 0.0]
    knee = [0.1, 0.9 + math.sqrt(0.42**2 - 0.1**2), 0.1]  # raised high, floor point inside K
    assert _in_ellipse(K, knee[0], knee[2]) < 1.0
    phi, kx, kz, unreachable = swing_angle(hip, knee, K)
    assert phi != 0.0 and not unreachable
    new = _swing(hip, knee, phi, kx, kz)
    assert new[1] <= hip[1] + 1e-12
    assert _in_ellipse(K, new[0], new[2]) <= 1.0 + 1e-9


def test_swing_goes_toward_the_other_joint_when_the_nearest_way_cannot_reach_it():
    # K_{τ−1} a 0.36 m circle; the knee hangs 4 cm outside it, straight ahead. Toward the
    # circle's nearest point (straight back) it never comes within E = 0.2 m of the other
    # knee, out to the side; toward the other knee it ends inside both.
    region = Ellipse(0.0, 0.0, 1.0, 0.0, 0.36, 0.36)
    table = ETable(LevelRegion(np.full(8, 0.2), np.array([0.36, 0.36])))
    hip, knee, other = [0.0, 0.9, 0.4], [0.0, 0.5, 0.4], [0.25, 0.5, 0.25]
    own = OwnRegion(other, table, 1.0, 0.0)
    assert _swing_along(hip, knee, region, own, None, 0.0, -1.0, 0.04)[3]  # the nearest way: unreachable
    phi, kx, kz, unreachable = swing_angle(hip, knee, region, own)
    assert not unreachable
    new = _swing(hip, knee, phi, kx, kz)
    assert nearest_point(region, new[0], new[2])[2] <= 1e-9
    assert math.hypot(new[0] - other[0], new[2] - other[2]) <= 0.2 + 1e-6
    assert new[1] < hip[1]


def test_swing_other_way_must_end_inside_the_previous_region():
    # Toward the other knee the joint gets within E only past where that way leaves
    # K_{τ−1}: the swing must not be reported reachable while it ends outside K_{τ−1}.
    region = Ellipse(0.2, 0.1, 1.0, 0.0, 0.12, 0.12)
    table = ETable(LevelRegion(np.full(8, 0.3), np.array([0.12, 0.12])))
    hip, knee, other = [0.35, 0.9, 0.0], [0.0, 0.5, 0.0], [1.0, 0.5, 0.0]
    phi, kx, kz, unreachable = swing_angle(hip, knee, region, OwnRegion(other, table, 1.0, 0.0))
    new = _swing(hip, knee, phi, kx, kz)
    # no angle ends inside both (the other knee is 0.9 m off, E 0.3 m): said so, and the swing
    # taken is the one into K_{τ−1}, not the one toward the other knee that ends outside it
    assert unreachable
    assert nearest_point(region, new[0], new[2])[2] <= 1e-9
    assert math.hypot(new[0] - other[0], new[2] - other[2]) > 0.3


def test_swing_unreachable_is_reported():
    # a short thigh far outside: no angle reaches K, the closest is taken
    hip = [1.0, 0.9, 0.0]
    knee = [1.0, 0.6, 0.0]
    phi, kx, kz, unreachable = swing_angle(hip, knee, K)
    assert unreachable
    new = _swing(hip, knee, phi, kx, kz)
    assert new[0] < knee[0]  # swung toward K as far as it goes
    assert new[1] == pytest.approx(hip[1], abs=1e-9)


def test_swing_into_own_region_regression():
    """A shank swing from a random-profile run (E 0.25-0.45 m, smooth) that ended
    0.0126 m outside its own K with unreachable False (found by the property test).

    K_{τ-1} is entered at s = 0.429 along d and left at 0.684; the own region's
    exit was estimated at 0.853 from E at the entry direction, but E falls from
    0.44 to 0.26 along the way, so the true exit is near 0.64. The swing chose
    the far end of the arc (``prefer``), at 0.684: outside its own K.
    """
    e = [0.4175634214813211, 0.4399764976522855, 0.4542920635205694, 0.45334082774679635,
         0.43365845642516626, 0.3970267012747312, 0.350303654329988, 0.30356218352844105,
         0.26713712248749055, 0.24855871343413075, 0.2503913495299629, 0.2696882138275606,
         0.2992206121600856, 0.33003654201348, 0.3544552112696942, 0.3684671961396804,
         0.3727300393247562, 0.371848639002697, 0.37223414602672944, 0.3793335028446395,
         0.39524061993598836]
    table = ETable(LevelRegion(np.array(e), np.array([0.08111481444779775, 0.16403659460184342])))
    pivot = [0.41440430610260415, 0.8888088542232648, -0.4526498737804978]
    joint = [0.3825628004073502, 0.8040373525669174, -0.86277169839117]
    region = Ellipse(0.2338933374231189, -0.3232234210861611, -0.012609146996845115,
                     0.9999205015460039, 0.13227620886641897, 0.10059101366606447)
    other = [0.1995687338420578, 0.2308628825580688, -0.4907667040474385]
    latx, latz = 0.937898640642548, 0.3469094116348826
    prefer = [0.2321228606670777, 0.6216088616736326, -0.18282248783356264]
    phi, kx, kz, unreachable = swing_angle(pivot, joint, region, OwnRegion(other, table, latx, latz), prefer)
    new = _swing(pivot, joint, phi, kx, kz)
    dx, dz = new[0] - other[0], new[2] - other[2]
    excess = 0.5 * (math.hypot(dx, dz) - table(body_theta(dx, dz, latx, latz)))
    assert not unreachable and excess <= 1e-6, f"outside own K by {excess:.4f} m, unreachable {unreachable}"
    assert new[1] <= pivot[1] + 1e-12


# ---------------------------------------------------------------- the reach

def test_straight_limit_stops_a_shank_at_a_straight_knee():
    from kitsuke.correction.paper import _straight_limit, rotate_about

    lat = (0.0, 1.0)  # the knee faces +Z (its lateral is +X)
    hip, knee = [0.0, 0.9, 0.0], [0.0, 0.5, 0.0]
    bent = [0.0, knee[1] - 0.4 * math.cos(0.5), -0.4 * math.sin(0.5)]  # foot behind: bent 0.5 rad
    # about +X a negative angle swings the foot forward, toward straight: cut at straight
    phi = _straight_limit(hip, knee, bent, 1.0, 0.0, -0.8, lat)
    assert phi == pytest.approx(-0.5, abs=1e-12)
    moved = [list(bent)]
    rotate_about(moved, (0,), knee, 1.0, 0.0, phi)
    assert moved[0][2] == pytest.approx(0.0, abs=1e-12)  # straight below the knee, not past it
    # short of straight, bending further, or a swing across the sagittal plane: not cut
    assert _straight_limit(hip, knee, bent, 1.0, 0.0, -0.3, lat) == -0.3
    assert _straight_limit(hip, knee, bent, 1.0, 0.0, 0.8, lat) == 0.8
    assert _straight_limit(hip, knee, bent, 0.0, 1.0, -0.8, lat) == -0.8
    # a straight knee may bend, not bend backward
    straight = [0.0, 0.1, 0.0]
    assert _straight_limit(hip, knee, straight, 1.0, 0.0, 0.4, lat) == 0.4
    assert _straight_limit(hip, knee, straight, 1.0, 0.0, -0.4, lat) == pytest.approx(0.0, abs=1e-12)
    # one that reads bent backward (foot 0.1 rad ahead) is not swung through straight either
    back = [0.0, knee[1] - 0.4 * math.cos(0.1), 0.4 * math.sin(0.1)]
    assert _straight_limit(hip, knee, back, 1.0, 0.0, 0.05, lat) == 0.05
    assert _straight_limit(hip, knee, back, 1.0, 0.0, 0.6, lat) == pytest.approx(0.1, abs=1e-12)
    assert _straight_limit(hip, knee, back, 1.0, 0.0, -0.6, lat) == -0.6


def test_canonical_rows_equal_the_rotations_applied_in_order():
    # thigh, then shank, then thigh again (the ankle's reach swinging a
    # straight leg at the hip): the rows a BVH export applies (a thigh's
    # rotation at the hip, then the shank's at the moved knee) give the same pose.
    from kitsuke.correction.paper import _canonical_rows, _rotate_rotvec, rotate_about

    rng = np.random.default_rng(3)
    hip, knee, ankle = np.array([0.1, 0.9, 0.0]), np.array([0.12, 0.5, 0.05]), np.array([0.1, 0.1, -0.02])
    pts = [list(hip), list(knee), list(ankle)]
    ops = []
    for row, pivot in ((1, 0), (3, 1), (1, 0)):
        axis = rng.normal(size=3)
        axis[1] = 0.0
        axis /= np.linalg.norm(axis)
        phi = float(rng.uniform(-0.6, 0.6))
        rotate_about(pts, (1, 2) if pivot == 0 else (2,), pts[pivot], axis[0], axis[2], phi)
        ops.append((row, [axis[0] * phi, 0.0, axis[2] * phi]))
    rows = _canonical_rows(ops)
    again = [list(hip), list(knee), list(ankle)]
    _rotate_rotvec(again, (1, 2), again[0], rows[1])
    _rotate_rotvec(again, (2,), again[1], rows[3])
    np.testing.assert_allclose(np.array(again), np.array(pts), atol=1e-12)
    assert rows[0] == [0.0, 0.0, 0.0] and rows[2] == [0.0, 0.0, 0.0]


def test_reach_off_and_a_profile_without_reach_agree(corrected, profile):
    # reach=False is the corrector before the reach, as is any profile without one
    lower, _, _ = corrected("cmu_135_04_front_kick_daz")
    bare = ConstraintProfile(profile.name, LevelRegion(profile.knee.E_m, profile.knee.rest_semi_axes_m),
                             LevelRegion(profile.ankle.E_m, profile.ankle.rest_semi_axes_m), False)
    a = PaperCorrector(profile, reach=False).correct(lower)
    b = PaperCorrector(bare).correct(lower)
    np.testing.assert_array_equal(a.positions_m, b.positions_m)
    np.testing.assert_array_equal(a.rotvec_rad, b.rotvec_rad)


def test_stream_equals_batch_when_a_large_raw_step_falls_in_frames_left_alone(read_clip, profile):
    # The reach swings' budget is the largest raw step so far. The batch path skips frames
    # that need nothing; it must count their raw steps all the same. Built: the bow (needs
    # nothing) with a 1 m cut in the take at frame 20, blended into the Bandai walk. Counted
    # only over stepped frames, stream and batch differed by up to 0.23 m on 162 frames.
    def low(stem):
        clip = read_clip(stem)
        return lower_body_from_motion(clip.motion, clip.mapping)

    bow, walk = low("bandai_bow_normal_001"), low("bandai_walk_feminine_001")
    b, w = bow.positions_m.copy(), walk.positions_m.copy()
    b[20:] += [1.0, 0.0, 0.0]
    shift = b[-1, 0] - w[0, 0]
    shift[1] = 0.0
    w += shift
    blend = np.linspace(0.0, 1.0, 40)[1:-1, None, None]
    positions = np.concatenate([b, (1.0 - blend) * b[-1] + blend * w[0], w])
    lower = dataclasses.replace(walk, positions_m=positions)
    corrector = PaperCorrector(profile)
    result = corrector.correct(lower)
    assert not result.needed[:len(b)].any() and result.needed.mean() > 0.5
    _check_stream_equals_batch(corrector, lower, result)



_angle = st.floats(-math.pi, math.pi, allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.floats(0.0, 0.6, allow_nan=False), _angle, _angle, _angle, st.floats(0.0, 0.3, allow_nan=False),
       st.booleans())
@example(0.5, math.pi, 0.0, 0.0, 0.0, True)  # from 0.5 m out, straight through the centre
@example(0.45, 2.0, -1.3, 0.4, 0.05, False)
def test_own_region_entry_is_inside_and_first_where_e_is_the_same(r, at, move, heading, s_lo, even):
    """``_own_region_s``: a reached s is at or past s_lo, inside to INSIDE_TOL_M, before its exit;
    for an E the same in every direction it is the circle's first entry (docstring)."""
    from kitsuke.correction.paper import INSIDE_TOL_M, _own_region_s

    wx, wz = r * math.cos(at), r * math.sin(at)  # the target from the other joint
    e_m = np.full(36, 0.3) if even else 0.3 + 0.08 * np.sin(np.linspace(0.0, 2.0 * math.pi, 36, endpoint=False))
    table = ETable(LevelRegion(e_m, np.array([0.15, 0.15])))
    dx, dz, latx, latz = math.cos(move), math.sin(move), math.cos(heading), math.sin(heading)
    s, s_exit, reached = _own_region_s(wx, wz, dx, dz, s_lo, table, latx, latz)
    assert s >= s_lo
    if reached:
        px, pz = wx + s * dx, wz + s * dz
        assert math.hypot(px, pz) <= table(body_theta(px, pz, latx, latz)) + INSIDE_TOL_M
        assert s_exit >= s
    if even:  # |w + s d| = 0.3: the first root at or after s_lo, when the line meets the circle
        b = wx * dx + wz * dz
        disc = b * b - (wx * wx + wz * wz - 0.09)
        first = -b - math.sqrt(disc) if disc >= 0.0 else math.nan
        last = -b + math.sqrt(disc) if disc >= 0.0 else math.nan
        assert reached == (disc >= 0.0 and last >= s_lo)
        if reached:
            assert s == pytest.approx(max(first, s_lo), abs=1e-9)
            assert s_exit == pytest.approx(last, abs=1e-9)
