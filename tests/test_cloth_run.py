"""Dressing a clip: frame resampling to 30 fps, the corrected pose, a short real simulation, the summary."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kitsuke.cloth.run import ClothRun, corrected_pose, simulate_pose, solver_frames, solver_stride
from kitsuke.cloth.simulation import ClothSimulation, FrameDiagnostics, SolverSettings
from kitsuke.core.body_pose import KEYPOINTS, KP, BodyPose
from kitsuke.core.lower_body import ANKLE, HIP, KNEE, PELVIS, lower_body_from_motion
from kitsuke.core.mapping import find_mapping
from kitsuke.correction.baselines import make_corrector
from kitsuke.correction.provisional import provisional_profile
from kitsuke.errors import KitsukeInputError
from kitsuke.experiment.paper_motions import paper_motion
from tests.coarse import COARSE_MESH as COARSE
from tests.coarse import COARSE_N, COARSE_N_SIM

LOWER_SLOTS = {"pelvis": PELVIS, **{f"{j}_{s}": t[s] for j, t in (("hip", HIP), ("knee", KNEE), ("ankle", ANKLE))
                                    for s in "lr"}}


@pytest.fixture(scope="module")
def walk(read_clip):
    """The CMU walk (120 fps), uncorrected."""
    clip = read_clip("cmu_02_01_walk")
    return corrected_pose(clip.motion, clip.mapping, None)


@pytest.fixture(scope="module")
def walk_run(komon, walk):
    """Three solver frames of the walk on the coarse garment."""
    return simulate_pose(komon, walk, max_frames=3, **COARSE)


def still_pose(n_frames: int, fps: float) -> BodyPose:
    return BodyPose(np.zeros((n_frames, len(KEYPOINTS), 3)), np.ones(len(KEYPOINTS), bool), 1.0 / fps)


def diag(strain=0.01, sleeve=0.005, outside_m=0.0, stable=True, reset=False, redressed=False) -> FrameDiagnostics:
    return FrameDiagnostics(strain, sleeve, 0.03, outside_m, 1.0, stable, reset, redressed=redressed)


# ---------------------------------------------------------------- solver_stride, solver_frames

@pytest.mark.parametrize("fps, stride", [(120, 4), (60, 2), (30, 1), (240, 8), (24, 1), (90, 3), (10, 1),
                                         (75, 3), (45, 2), (50, 2), (36, 1)])
def test_stride_is_the_one_nearest_30_fps(fps, stride):
    """Every k-th source frame, the k whose rate fps / k is nearest 30 (75 fps: 3, not round(2.5) = 2), at least 1."""
    assert solver_stride(still_pose(5, fps)) == stride


def test_solver_frames_by_hand(walk):
    """10 frames at 120 fps: 0, 4, 8; ``max_frames`` keeps the first ones; the walk's 343 give 86."""
    pose = still_pose(10, 120)
    np.testing.assert_array_equal(solver_frames(pose), [0, 4, 8])
    np.testing.assert_array_equal(solver_frames(pose, max_frames=2), [0, 4])
    np.testing.assert_array_equal(solver_frames(pose, max_frames=50), [0, 4, 8])
    with pytest.raises(ValueError, match="max_frames must be 0 or more, got -4"):
        solver_frames(pose, max_frames=-4)  # not the last frames but 4, as a slice would read it
    frames = solver_frames(walk)
    assert len(frames) == 86 and frames[-1] == 340  # ceil(343 / 4); the last a multiple of 4 below 343
    np.testing.assert_array_equal(solver_frames(still_pose(7, 30)), np.arange(7))


# ---------------------------------------------------------------- corrected_pose

def test_raw_pose_keeps_the_motions_joints(read_clip):
    """Method None: the lower keypoints are the motion's lower body; the upper ones its own joints."""
    clip = read_clip("bandai_bow_normal_001")
    pose = corrected_pose(clip.motion, clip.mapping, None)
    lower = lower_body_from_motion(clip.motion, clip.mapping)
    assert pose.n_frames == clip.motion.n_frames == 138
    assert pose.frame_time_s == pytest.approx(1 / 30)
    for name, slot in LOWER_SLOTS.items():
        np.testing.assert_array_equal(pose.keypoints_m[:, KP[name]], lower.positions_m[:, slot], err_msg=name)
    # the shoulders come from the clip, not the placed standard figure: they sway with the bow
    assert pose.present[KP["shoulder_l"]] and np.ptp(pose.keypoints_m[:, KP["shoulder_l"], 2]) > 0.05


def test_corrected_pose_is_the_correctors_lower_body(profile):
    """Method "paper" on the front lift: the lower keypoints are the corrector's output, the upper
    body is untouched, the raised leg is brought back, and the profile argument is used."""
    motion = paper_motion("front_lift")
    mapping = find_mapping(motion.skeleton, "front_lift")
    raw = corrected_pose(motion, mapping, None)
    cor = corrected_pose(motion, mapping, "paper")  # the packaged profile by default
    expected = make_corrector("paper", profile).correct(lower_body_from_motion(motion, mapping))
    for name, slot in LOWER_SLOTS.items():
        np.testing.assert_array_equal(cor.keypoints_m[:, KP[name]], expected.positions_m[:, slot], err_msg=name)
    for name in ("chest", "neck", "shoulder_l", "shoulder_r", "elbow_l", "wrist_r"):
        np.testing.assert_array_equal(cor.keypoints_m[:, KP[name]], raw.keypoints_m[:, KP[name]], err_msg=name)
    np.testing.assert_array_equal(cor.present, raw.present)
    assert cor.n_frames == raw.n_frames and cor.frame_time_s == raw.frame_time_s
    # at the hold the raw right knee is lifted forward; the corrected one less so
    peak = raw.n_frames // 2
    assert cor.keypoints_m[peak, KP["knee_r"], 2] < raw.keypoints_m[peak, KP["knee_r"], 2] - 0.05
    looser = corrected_pose(motion, mapping, "paper", provisional_profile())
    assert not np.array_equal(looser.keypoints_m, cor.keypoints_m)


def test_corrected_pose_is_raised_where_the_corrected_feet_would_go_under_the_floor(read_clip, profile):
    """The Daz kick, corrected: every keypoint is the corrector's (or the raw upper body's) raised by
    ``floor_lift_m`` on that frame, and the lower corrected ankle is then never below the floor the
    raw ankles stood on (``ankle_floor_m``)."""
    from kitsuke.correction.floor import ankle_floor_m, floor_lift_m, lower_ankle_y_m

    clip = read_clip("cmu_135_04_front_kick_daz")
    raw = lower_body_from_motion(clip.motion, clip.mapping)
    expected = make_corrector("paper", profile).correct(raw).positions_m
    lift = floor_lift_m(raw.positions_m, expected, raw.frame_time_s)
    assert (lift > 0.01).sum() > 100  # a clip the lift acts on
    cor = corrected_pose(clip.motion, clip.mapping, "paper", profile)
    for name, slot in LOWER_SLOTS.items():
        np.testing.assert_allclose(cor.keypoints_m[:, KP[name], 1], expected[:, slot, 1] + lift, atol=1e-12, err_msg=name)
        np.testing.assert_array_equal(cor.keypoints_m[:, KP[name], [0, 2]], expected[:, slot][:, [0, 2]], err_msg=name)
    raised = expected.copy()
    raised[..., 1] += lift[:, None]
    assert (lower_ankle_y_m(raised) >= ankle_floor_m(raw.positions_m, raw.frame_time_s) - 1e-9).all()


def test_unknown_method_names_it():
    """A method that does not exist: ValueError naming it and the known ones."""
    motion = paper_motion("side_spread")
    with pytest.raises(ValueError, match=r"unknown method 'magic'.*paper"):
        corrected_pose(motion, find_mapping(motion.skeleton, "side_spread"), "magic")


# ---------------------------------------------------------------- simulate_pose

def test_run_shapes_and_frames(walk_run, walk):
    """Three frames at stride 4 of the 120 fps walk; one vertex array and diagnostic per frame."""
    run = walk_run
    np.testing.assert_array_equal(run.frames, [0, 4, 8])
    assert run.positions_m.shape == (3, COARSE_N, 3) and run.positions_m.dtype == np.float32
    assert run.sim.mesh.n_sim == COARSE_N_SIM and run.sim.mesh.skirt_shape == (8, 24)  # mesh_options passed on
    assert len(run.diagnostics) == 3 and run.sim.frames == 3
    assert run.step_ms.shape == (3,) and np.all(run.step_ms > 0)
    np.testing.assert_array_equal(run.positions_m[-1], run.sim.positions_m.astype(np.float32))
    assert np.isfinite(run.positions_m).all()
    # the cloth moves from frame to frame: these are the frames' own positions, not one copy
    assert not np.array_equal(run.positions_m[0], run.positions_m[2])


def test_run_is_a_simulation_stepped_at_30_fps(komon, walk, walk_run):
    """The same vertices, bit for bit, as building the simulation by hand and stepping frames 0, 4, 8 by 4/120 s."""
    sim = ClothSimulation.build(komon, walk, **COARSE)
    for i, f in enumerate((0, 4, 8)):
        d = sim.step_frame(walk, f, 4 * walk.frame_time_s)
        assert d == walk_run.diagnostics[i]
        np.testing.assert_array_equal(sim.positions_m.astype(np.float32), walk_run.positions_m[i])


def test_without_positions_the_diagnostics_are_the_same(komon, walk, walk_run):
    """``keep_positions=False`` keeps no vertices, and steps the same cloth."""
    lean = simulate_pose(komon, walk, max_frames=3, keep_positions=False, **COARSE)
    assert lean.positions_m.shape == (0, COARSE_N, 3)
    assert lean.diagnostics == walk_run.diagnostics
    np.testing.assert_array_equal(lean.sim.positions_m, walk_run.sim.positions_m)


def test_body_and_settings_reach_the_simulation(komon, walk):
    """``body`` picks the collision body's preset, ``settings`` the solver's; a bad preset is named."""
    run = simulate_pose(komon, walk, body="L", settings=SolverSettings(substeps=3), max_frames=1, **COARSE)
    assert run.sim.body.measures.name == "L" and run.sim.settings.substeps == 3
    assert len(run.diagnostics) == 1
    with pytest.raises(KitsukeInputError, match="XL.*unknown body preset"):
        simulate_pose(komon, walk, body="XL", max_frames=1, **COARSE)


def test_tailor_cuts_a_too_small_garment_to_the_body(komon, read_clip):
    """The Character Creator arabesque's body is too tall for the komon: refused, unless tailored."""
    clip = read_clip("cmu_05_03_side_arabesque_cc")
    pose = corrected_pose(clip.motion, clip.mapping, None)
    with pytest.raises(KitsukeInputError, match="garment too small"):
        simulate_pose(komon, pose, max_frames=1, **COARSE)
    run = simulate_pose(komon, pose, max_frames=1, tailor=True, **COARSE)
    assert run.sim.garment.mitake_m > komon.mitake_m
    assert run.positions_m.shape == (1, COARSE_N, 3)


# ---------------------------------------------------------------- ClothRun.summary

def test_summary_by_hand():
    """Worst strain, worst leg outside, frames over 5 mm (strictly), resets, re-dressings, unstable
    frames, median time."""
    d = [diag(0.01, 0.002, 0.0), diag(0.04, 0.001, 0.006, stable=False, reset=True),
         diag(0.02, 0.009, 0.005, redressed=True), diag(0.03, 0.003, 0.0071, redressed=True)]
    run = ClothRun(np.arange(4), np.zeros((4, 1, 3), np.float32), d, np.array([1.0, 3.0, 2.0, 10.0]), sim=None)
    assert run.summary() == {
        "frames": 4,
        "max_strain": 0.04,
        "max_strain_frame": 1,
        "frames_over_strain_limit": 1,  # 0.04 of the four is over the limit, 0.03
        "sleeve_strain": 0.009,
        "strain_limit": 0.03,
        "max_leg_outside_m": 0.0071,
        "max_leg_outside_frame": 3,  # its own frame, not the worst strain's
        "frames_outside_5mm": 2,  # 0.006 and 0.0071; 0.005 itself is not over
        "resets": 1,
        "redresses": 2,
        "unstable_frames": 1,
        "ms_per_frame_median": 2.5,
    }


def test_summary_of_a_real_run_is_plain_json(walk_run, komon):
    """Plain Python numbers (json writes them); the standing start keeps the legs in and the cloth stable."""
    s = walk_run.summary()
    assert json.loads(json.dumps(s)) == s
    assert s["frames"] == 3 and s["strain_limit"] == komon.stretch_limit
    assert s["resets"] == 0 and s["unstable_frames"] == 0
    assert s["max_strain"] == max(d.max_strain for d in walk_run.diagnostics)
    assert s["ms_per_frame_median"] == pytest.approx(float(np.median(walk_run.step_ms)))


def test_summary_of_an_empty_run(komon, walk):
    """No frame stepped (``max_frames=0``): zeros and no strain limit, not a crash.

    Before the fix ``max()`` of the empty strains raised "max() arg is an empty sequence",
    though every other figure of the summary is written for the empty case.
    """
    run = simulate_pose(komon, walk, max_frames=0, **COARSE)
    assert run.frames.shape == (0,) and run.positions_m.shape == (0, COARSE_N, 3)
    s = run.summary()
    assert s["frames"] == 0 and s["strain_limit"] is None
    assert s["max_strain"] == 0.0 and s["sleeve_strain"] == 0.0 and s["max_leg_outside_m"] == 0.0
    assert s["frames_outside_5mm"] == 0 and s["resets"] == 0 and s["ms_per_frame_median"] == 0.0
    assert s["max_strain_frame"] is None and s["frames_over_strain_limit"] == 0
