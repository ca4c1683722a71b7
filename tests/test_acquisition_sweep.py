"""The sweep: poses from standing, judging, bisection, E read off the boundary; 0.9 E holds, 1.1 E breaks."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kitsuke.acquisition.acquire import Job, acquire_many
from kitsuke.acquisition.sweep import (
    Dressed,
    E_from_boundary,
    SweepSettings,
    displacement_rotation,
    dress_standing,
    judge,
    leg_rotation,
    posed,
    standing_keypoints,
    sweep_direction,
    sweep_directions_deg,
    theta_prime_rad,
)
from kitsuke.cloth.garment import load_garment
from kitsuke.cloth.simulation import SOLVER_FRAME_S, ClothSimulation, SolverSettings
from kitsuke.core.body_pose import KP, BodyPose
from tests.coarse import COARSE_SWEEP as COARSE


@pytest.fixture(scope="module")
def coarse_profile():
    return acquire_many([Job("komon", "M")], step_deg=30.0, settings=COARSE, workers=2)[0]


def test_theta_prime_keeps_the_legs_uncrossed():
    assert theta_prime_rad(0.0) == 0.0
    assert theta_prime_rad(math.pi / 2) == pytest.approx(math.pi / 2)
    assert theta_prime_rad(math.radians(135)) == pytest.approx(math.radians(-45))


def test_sweep_covers_forward_side_and_back():
    assert sweep_directions_deg(30.0) == [90.0, 120.0, 150.0, 180.0, 210.0, 240.0, 270.0]


@pytest.mark.parametrize("side", ["r", "l"])
@pytest.mark.parametrize("level", ["knee", "ankle"])
@pytest.mark.parametrize("theta_deg", [0.0, 60.0, 90.0, 150.0])
def test_pose_has_the_requested_separation_and_bone_lengths(level, theta_deg, side):
    stand = standing_keypoints(0.81)
    kp = posed(stand, level, leg_rotation(stand, level, math.radians(theta_deg), 0.25, side), 1.0, side)
    d = kp[KP[f"{level}_l"]] - kp[KP[f"{level}_r"]]
    tp = theta_prime_rad(math.radians(theta_deg))
    np.testing.assert_allclose([d[0], d[2]], [0.25 * math.cos(tp), 0.25 * math.sin(tp)], atol=1e-9)
    for a, b in ((f"hip_{side}", f"knee_{side}"), (f"knee_{side}", f"ankle_{side}")):
        assert np.linalg.norm(kp[KP[a]] - kp[KP[b]]) == pytest.approx(np.linalg.norm(stand[KP[a]] - stand[KP[b]]))
    other = "l" if side == "r" else "r"
    for joint in ("hip", "knee", "ankle", "toe"):  # the other leg stands
        np.testing.assert_array_equal(kp[KP[f"{joint}_{other}"]], stand[KP[f"{joint}_{other}"]])
    if level == "knee":  # the shank keeps hanging straight down
        np.testing.assert_allclose(kp[KP[f"ankle_{side}"]][[0, 2]], kp[KP[f"knee_{side}"]][[0, 2]], atol=1e-9)


@pytest.mark.parametrize("side, sign", [("r", 1.0), ("l", -1.0)])
@pytest.mark.parametrize("phi_deg", [90.0, 180.0, 250.0])
def test_displacement_moves_the_joint_that_far_mirrored_for_the_left(phi_deg, side, sign):
    stand = standing_keypoints(0.81)
    kp = posed(stand, "ankle", displacement_rotation(stand, "ankle", math.radians(phi_deg), 0.12, side), 1.0, side)
    moved = kp[KP[f"ankle_{side}"]] - stand[KP[f"ankle_{side}"]]
    phi = math.radians(phi_deg)
    np.testing.assert_allclose([moved[0], moved[2]], [sign * 0.12 * math.cos(phi), 0.12 * math.sin(phi)], atol=1e-9)
    if phi_deg == 180.0:  # straight out, away from the other leg
        other = "l" if side == "r" else "r"
        gap = abs(kp[KP[f"ankle_{side}"]][0] - kp[KP[f"ankle_{other}"]][0])
        assert gap == pytest.approx(abs(stand[KP["ankle_l"]][0] - stand[KP["ankle_r"]][0]) + 0.12)


def test_a_side_other_than_r_or_l_is_refused():
    with pytest.raises(ValueError, match="side"):
        displacement_rotation(standing_keypoints(0.81), "knee", 0.0, 0.1, "x")
    with pytest.raises(ValueError, match="side"):
        sweep_direction(load_garment("komon"), "knee", 90.0, side="left")


def test_out_of_reach_is_none():
    assert leg_rotation(standing_keypoints(0.81), "ankle", 0.0, 2.0) is None


def test_judging_from_one_dressing_equals_dressing_anew():
    garment, stand = load_garment("komon"), standing_keypoints(0.81)
    dressed = dress_standing(garment, stand, COARSE)
    for side, dist in (("l", 0.05), ("r", 0.12), ("l", 0.2)):  # one dressing, three poses in turn
        rot = displacement_rotation(stand, "knee", math.radians(120.0), dist, side)
        shared, x_shared = judge(garment, stand, "knee", rot, COARSE, keep=True, side=side, dressed=dressed)
        fresh, x_fresh = judge(garment, stand, "knee", rot, COARSE, keep=True, side=side)
        assert shared == fresh
        assert np.array_equal(x_shared, x_fresh)
    rot = displacement_rotation(stand, "knee", math.radians(120.0), 0.05)
    with pytest.raises(ValueError, match="dressing"):  # a komon dressing does not judge a yukata
        judge(load_garment("yukata"), stand, "knee", rot, COARSE, dressed=dressed)


def test_the_sweeps_cloth_never_re_dresses_a_leg_left_out():
    """A pose that breaks the kimono is what the sweep looks for: a skirt dressed again round a
    leg held out would judge it whole (``SolverSettings.redress_after_s``); the clips' cloth does."""
    dressed = dress_standing(load_garment("komon"), standing_keypoints(0.81), COARSE)
    assert dressed.sim.settings.redress_after_s == 0.0
    assert dressed.sim.settings == replace(SolverSettings(), redress_after_s=0.0)  # otherwise the clips' own


def test_a_step_unstable_during_the_move_breaks_the_pose():
    """Only the move's last step was judged for stability: a step mid-move that the guard reset
    re-dressed the cloth round the moved leg unrecorded. Here the thigh swings 120 degrees in
    three steps, the knee 13 m/s in the middle one and 6.5 m/s in the last, with the guard's
    teleport speed (``max_body_speed_m_s``) set between them."""
    garment, stand = load_garment("komon"), standing_keypoints(0.81)
    quick = SweepSettings(mesh=COARSE.mesh, move_s=0.1)
    pose = BodyPose(stand[None], np.ones(len(KP), dtype=bool), SOLVER_FRAME_S)
    sim = ClothSimulation.build(garment, pose, settings=SolverSettings(max_body_speed_m_s=10.0), **dict(quick.mesh))
    dressed = Dressed(sim, sim.snapshot())
    resets = sim.resets
    j, _ = judge(garment, stand, "knee", Rotation.from_rotvec([math.radians(120.0), 0.0, 0.0]), quick,
                 dressed=dressed)
    assert dressed.sim.resets > resets
    assert j.broke and j.criterion == "unstable", j


def test_E_from_a_circular_boundary():
    phi = np.radians(np.arange(-80, 81, 10))
    pts = 0.3 * np.stack([np.cos(phi), np.sin(phi)], 1)
    e = E_from_boundary(pts, 36, 0.1)
    np.testing.assert_allclose(e[:8], 0.3, rtol=0.01)  # θ 0-35°: the ray meets the arc
    assert e[18] == pytest.approx(0.3)  # straight ahead misses: the nearest end's length
    assert (E_from_boundary(0.01 * pts, 36, 0.1) == 0.1).all()  # never below the floor


@pytest.mark.parametrize("level, theta_deg", [("ankle", 0.0), ("knee", 0.0), ("ankle", 30.0), ("knee", 150.0)])
def test_below_E_holds_and_above_E_breaks(coarse_profile, level, theta_deg):
    """With the leg whose boundary set E at θ moving (E is the smaller of the two legs')."""
    garment = load_garment("komon")
    e = float(coarse_profile.profile.level(level).E(math.radians(theta_deg)))
    side = coarse_profile.profile.provenance["E_set_by"][level][round(theta_deg / 30.0)]
    stand = standing_keypoints(0.81)
    th = math.radians(theta_deg)
    below, _ = judge(garment, stand, level, leg_rotation(stand, level, th, 0.9 * e, side), COARSE,
                     label_m=0.9 * e, side=side)
    above, _ = judge(garment, stand, level, leg_rotation(stand, level, th, 1.1 * e, side), COARSE,
                     label_m=1.1 * e, side=side)
    other = "l" if side == "r" else "r"
    other_below, _ = judge(garment, stand, level, leg_rotation(stand, level, th, 0.9 * e, other), COARSE,
                           label_m=0.9 * e, side=other)
    assert not below.broke, below
    assert above.broke, above
    assert not other_below.broke, other_below  # E holds whichever leg moves


def test_each_leg_records_the_left_minus_right_vector_it_reached(coarse_profile):
    """Right leg moved by v: d = stance - v; left leg moved by its mirrored v: d = stance + v."""
    stand = standing_keypoints(0.81)
    for level in ("knee", "ankle"):
        stance = stand[KP[f"{level}_l"], [0, 2]] - stand[KP[f"{level}_r"], [0, 2]]
        for side, sign in (("r", -1.0), ("l", 1.0)):
            dirs = coarse_profile.directions[level][side]
            assert [d.side for d in dirs] == [side] * 7
            for d in dirs:
                phi = math.radians(d.phi_deg)
                moved = d.distance_m * np.array([-sign * math.cos(phi), math.sin(phi)])  # (lateral, forward)
                np.testing.assert_allclose(d.boundary_m, stance + sign * moved, atol=1e-12)
            forward = dirs[0]  # φ = 90°: the moved joint went straight ahead
            assert forward.distance_m > 0.0 and sign * forward.boundary_m[1] > 0.0


def test_E_is_the_smaller_of_the_two_legs(coarse_profile):
    for level in ("knee", "ankle"):
        by_side = coarse_profile.E_by_side[level]
        e = coarse_profile.profile.level(level).E_m
        floor = coarse_profile.profile.provenance["E_floor_m"][level]
        for side in ("r", "l"):  # each leg's E is read off that leg's own boundary
            boundary = np.array([d.boundary_m for d in coarse_profile.directions[level][side]])
            np.testing.assert_allclose(by_side[side], E_from_boundary(boundary, len(e), floor), atol=1e-5)
        np.testing.assert_array_equal(e, np.minimum(by_side["r"], by_side["l"]))
        set_by = coarse_profile.profile.provenance["E_set_by"][level]
        for i, side in enumerate(set_by):
            assert by_side[side][i] == e[i]


def test_the_strain_factor_decides_a_judged_poses_strain():
    """The same pose judged against a strain limit of nearly nothing breaks by strain, against
    a huge one holds: ``SweepSettings.strain_factor`` is the share of the fabric's limit used."""
    garment, stand = load_garment("komon"), standing_keypoints(0.81)
    dressed = dress_standing(garment, stand, COARSE)
    rot = displacement_rotation(stand, "knee", math.radians(120.0), 0.05)
    tight, _ = judge(garment, stand, "knee", rot, replace(COARSE, strain_factor=1e-6), dressed=dressed)
    loose, _ = judge(garment, stand, "knee", rot, replace(COARSE, strain_factor=1e6), dressed=dressed)
    assert tight.criterion == "strain" and loose.criterion == "none", (tight, loose)


def test_a_joint_near_its_bones_full_reach_is_out_of_reach():
    """A displacement of 0.99 of the thigh's length across the floor would lay the thigh nearly
    flat: past 0.98 of it there is no pose (None); at 0.9 there is."""
    stand = standing_keypoints(0.81)
    thigh = float(np.linalg.norm(stand[KP["knee_r"]] - stand[KP["hip_r"]]))
    assert displacement_rotation(stand, "knee", math.radians(90.0), 0.99 * thigh) is None
    assert displacement_rotation(stand, "knee", math.radians(90.0), 0.9 * thigh) is not None


def test_E_is_the_farthest_crossing_of_a_boundary_that_folds_back():
    """A boundary the first ray crosses twice (at 0.4 m, then back in at 0.2 m): E is 0.4 m, the
    farthest, whatever order the polyline runs in."""
    tp = theta_prime_rad(0.0)
    u, n = np.array([math.cos(tp), math.sin(tp)]), np.array([-math.sin(tp), math.cos(tp)])
    folded = np.array([0.4 * u - 0.1 * n, 0.4 * u + 0.1 * n, 0.2 * u + 0.1 * n, 0.2 * u - 0.1 * n])
    assert E_from_boundary(folded, 36, 0.05)[0] == pytest.approx(0.4, abs=1e-12)
    assert E_from_boundary(folded[::-1], 36, 0.05)[0] == pytest.approx(0.4, abs=1e-12)


def test_a_pose_is_judged_on_the_last_judge_s_of_its_hold():
    """The legs are measured on round(judge_s x 30) frames, the last of the hold, and no others."""
    garment, stand = load_garment("komon"), standing_keypoints(0.81)
    dressed = dress_standing(garment, stand, COARSE)
    measured = []
    step = dressed.sim.step

    def counting(*a, measure_legs=True, **k):
        measured.append(measure_legs)
        return step(*a, measure_legs=measure_legs, **k)

    dressed.sim.step = counting
    judge(garment, stand, "knee", displacement_rotation(stand, "knee", math.radians(120.0), 0.05), COARSE,
          dressed=dressed)
    n_judge = max(1, round(COARSE.judge_s * 30))
    assert sum(measured) == n_judge and all(measured[-n_judge:]) and n_judge < len(measured)
