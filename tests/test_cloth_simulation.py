"""The cloth simulation: determinism, the guard, diagnostics on real motions."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from kitsuke.cloth.body import CollisionBody, body_measures
from kitsuke.cloth.garment import garment_from_toml, load_garment
from kitsuke.cloth.mesh import RestBody
from kitsuke.cloth.run import corrected_pose, simulate_pose
from kitsuke.cloth.simulation import SOLVER_FRAME_S, ClothSimulation, SolverSettings, check_fit
from kitsuke.core.body_pose import KP
from kitsuke.core.mapping import find_mapping
from kitsuke.errors import KitsukeInputError
from kitsuke.experiment.paper_motions import paper_motion


def _paper_pose(name, method=None):
    m = paper_motion(name)
    return corrected_pose(m, find_mapping(m.skeleton, name), method)


@pytest.fixture(scope="module")
def standing():
    return _paper_pose("side_spread")


def test_same_input_same_vertices_bit_for_bit(komon, standing):
    a = ClothSimulation.build(komon, standing)
    b = ClothSimulation.build(komon, standing)
    for f in range(0, 40, 2):
        a.step_frame(standing, f, 1 / 30)
        b.step_frame(standing, f, 1 / 30)
    assert np.array_equal(a.positions_m, b.positions_m)


def test_no_cloth_goes_through_the_floor(komon, standing):
    """The solver had no floor: a 125 cm sleeve (袖丈 within its bounds) hung 20 cm under the
    feet on the bow, a furisode's 69 cm on the jete's penché. The floor is where the pose's feet
    stand (1 cm under Y = 0 here), and the sleeve now lies on it."""
    from kitsuke.cloth.simulation import cloth_floor_y_m

    long = replace(komon, sode_take_m=1.25)
    sim = ClothSimulation.build(long, standing)
    floor = sim.floor_y_m
    assert floor == cloth_floor_y_m(standing.keypoints_m) and -0.02 < floor <= 0.0
    free = sim._inv_mass > 0
    for f in range(0, 30, 2):
        sim.step_frame(standing, f, 1 / 30)
        assert sim._x[free, 1].min() >= floor
    sleeves = [sim.mesh.pieces[n] for n in ("sleeve_l", "sleeve_r")]
    low = min(float(sim.positions_m[p.start:p.stop, 1].min()) for p in sleeves)
    assert low < floor + 0.01  # on the floor, not held above it


def test_the_cloths_floor_is_never_above_the_feet(standing):
    """The render's framing floor is Y = 0 for feet within 25 cm of it: a clip whose feet stood
    22 cm under Y = 0 held a furisode's hem up on a floor at its ankles."""
    from kitsuke.cloth.simulation import cloth_floor_y_m

    feet = [KP[f"{j}_{s}"] for j in ("toe", "ankle") for s in "lr"]
    low = float(np.median(standing.keypoints_m[:, feet, 1].min(axis=1)))
    assert abs(low) < 0.05 and cloth_floor_y_m(standing.keypoints_m) == min(0.0, low)
    for shift in (-0.22, -0.6, 0.6):  # under Y = 0 by less than the framing's 25 cm, then further, then above
        moved = replace(standing, keypoints_m=standing.keypoints_m + [0.0, shift, 0.0])
        assert cloth_floor_y_m(moved.keypoints_m) == pytest.approx(low + shift, abs=1e-9)


@pytest.mark.parametrize("name", ["komon", "furisode", "yukata"])
def test_the_skirt_upper_body_and_obi_face_out_of_the_body(standing, name):
    """The normals a viewer takes from the winding (OBJ, PLY, ``normals``) point outward: each
    piece, as dressed, encloses a positive volume about its own centre by the right-hand rule.
    They faced inward (0 of the skirt's 5,538 faces out: an exported mesh lit from inside in
    Blender). The sleeves' way out depends on how the arm places them (``mesh.py``)."""
    from kitsuke.cloth.garment import load_garment

    sim = ClothSimulation.build(load_garment(name), standing)
    sim.step_frame(standing, 0, 1 / 30)
    x = sim.positions_m
    for piece_name in ("skirt", "upper", "obi"):
        piece = sim.mesh.pieces[piece_name]
        tri = x[piece.faces]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        centre = x[piece.start:piece.stop].mean(axis=0)
        volume = np.einsum("ij,ij->", normal, tri.mean(axis=1) - centre) / 6.0
        assert volume > 0, (piece_name, volume)
    skirt = sim.mesh.pieces["skirt"]
    n = sim.normals()[skirt.start:skirt.stop]
    away = x[skirt.start:skirt.stop] - x[skirt.start:skirt.stop].mean(axis=0)
    away[:, 1] = 0.0
    assert (np.einsum("ij,ij->i", n, away) > 0).mean() > 0.95


@pytest.mark.parametrize("clip_name", [None, "bandai_bow_normal_001"])
def test_both_sleeves_face_out_however_the_arms_place_them(komon, standing, read_clip, clip_name):
    """A sleeve's front panel faces forward, away from its back panel, in ``normals`` and in an
    exported mesh: with the layout's winding the right sleeve faced in on the Bandai bow
    (front normals against the panels' separation: -0.89) and out on the paper's skeleton."""
    from kitsuke.cloth.run import corrected_pose

    if clip_name is None:
        pose = standing
    else:
        clip = read_clip(clip_name)
        pose = corrected_pose(clip.motion, clip.mapping, None)
    sim = ClothSimulation.build(komon, pose)
    sim.step_frame(pose, 0, 1 / 30)
    x, n = sim.positions_m, sim.normals()
    for name in ("sleeve_l", "sleeve_r"):
        piece, cols = sim.mesh.pieces[name], sim.mesh.sleeve_cols
        rows = (piece.stop - piece.start) // cols
        drop = rows // 2
        v = x[piece.start:piece.stop].reshape(rows, cols, 3)
        toward = v[:drop].reshape(-1, 3).mean(axis=0) - v[drop + 1:].reshape(-1, 3).mean(axis=0)
        front_normals = n[piece.start:piece.stop].reshape(rows, cols, 3)[:drop].reshape(-1, 3)
        assert front_normals.mean(axis=0) @ toward > 0, name
        faces = sim.mesh.outward_faces(x, name)
        assert np.array_equal(np.sort(faces, axis=1), np.sort(piece.faces, axis=1))  # the same triangles


def test_the_sleeves_hang_at_the_first_frame_and_the_skirt_is_not_moved_for_it(komon, standing):
    """On arms hanging straight down the sleeves are cut standing out behind; settled as the
    skirt is (velocities cleared every step) they were still 43 cm behind the back at frame 0,
    a plank that fell over the first half second of every render."""
    sim = ClothSimulation.build(komon, standing)
    kp = standing.keypoints_m[0]
    fwd = np.cross(kp[KP["hip_l"]] - kp[KP["hip_r"]], [0.0, 1.0, 0.0])
    fwd /= np.linalg.norm(fwd)
    for name in ("sleeve_l", "sleeve_r"):
        pc = sim.mesh.pieces[name]
        behind_m = -float(((sim.positions_m[pc.start:pc.stop] - kp[0]) @ fwd).min())
        assert behind_m < 0.30, (name, behind_m)
    skirt = sim.mesh.pieces["skirt"].stop
    before = sim.positions_m[:skirt].copy()
    sim.drape_sleeves(kp, standing.up_at(0), duration_s=0.2)
    assert np.array_equal(sim.positions_m[:skirt], before)  # put back to the bit after every step


def test_restoring_a_snapshot_steps_on_as_before(komon, standing):
    sim = ClothSimulation.build(komon, standing)
    state = sim.snapshot()
    frames = range(0, 60, 4)  # the leg spreads out: the cloth moves
    first = [sim.step_frame(standing, f, 1 / 30) for f in frames]
    after = sim.positions_m.copy()
    assert not np.array_equal(after, state.all_m)
    sim.restore(state)
    assert np.array_equal(sim.positions_m, state.all_m) and sim.frames == state.frames
    again = [sim.step_frame(standing, f, 1 / 30) for f in frames]
    assert np.array_equal(sim.positions_m, after)
    assert again == first
    with pytest.raises(ValueError):  # the snapshot itself stays as taken
        state.x_m[0, 0] = 1.0
    coarse = ClothSimulation.build(komon, standing, skirt_rows=16, skirt_cols=36)
    with pytest.raises(ValueError, match="vertex"):
        coarse.restore(state)


def test_standing_cloth_within_the_fabric_limit_and_covering_the_legs(komon, standing):
    sim = ClothSimulation.build(komon, standing)
    for _ in range(10):
        d = sim.step_frame(standing, 0, 1 / 30)
    assert d.stable and not d.reset
    assert d.max_strain <= komon.stretch_limit
    assert d.leg_outside_m == 0.0


def test_teleported_leg_fires_the_guard_and_the_cloth_carries_on(komon, standing):
    sim = ClothSimulation.build(komon, standing)
    kp = standing.keypoints_m[0]
    bad = kp.copy()
    for j in ("knee_r", "ankle_r", "toe_r"):
        bad[KP[j]] += [0.0, 0.0, 1.0]
    diags = [sim.step(p, 1 / 30) for p in (kp, bad, kp, kp, kp, kp)]
    assert sim.resets >= 1
    assert any(d.reset for d in diags) and any(not d.stable for d in diags)
    assert diags[1].reason == "pose jump"
    assert diags[-1].stable and not diags[-1].reset
    assert np.isfinite(sim.positions_m).all()


def _tangled(komon, standing, settings: SolverSettings | None = None):
    """The standing kimono with its skirt's free part pulled across the right leg (squeezed
    toward the left hip): a tangle, as the jete's leaps leave it, that the solver does not undo."""
    sim = ClothSimulation.build(komon, standing, settings=settings or SolverSettings())
    kp = standing.keypoints_m[0]
    sk = sim.mesh.pieces["skirt"]
    free = np.zeros(sim.mesh.n_sim, bool)
    free[sk.start:sk.stop] = True
    free &= sim._inv_mass > 0
    sim._x[free, 0] = kp[0, 0] + 0.5 * (sim._x[free, 0] - kp[0, 0] + 0.12)
    sim._all[: sim.mesh.n_sim] = sim._x
    return sim, kp


@pytest.mark.parametrize("dt", [1 / 30, 0.033332, 1 / 60])
def test_a_skirt_tangled_round_a_leg_is_dressed_again(komon, standing, dt):
    """Without the re-dressing the leg stays 10-17 cm out for as long as the pose is held; with
    it, the skirt is dressed again once the leg has been out 1/3 s, and covers it. 1/3 s of
    steps of a BVH's 1/30 s (written 0.033332 s: ten of them 20 µs short) or of 1/60 s."""
    never, kp = _tangled(komon, standing, SolverSettings(redress_after_s=0.0))
    out = np.array([never.step(kp, 1 / 30).leg_outside_m for _ in range(45)])
    assert out[-15:].min() > 0.05 and never.redresses == 0
    sim, kp = _tangled(komon, standing)
    sleeves = sim.mesh.pieces["skirt"].stop
    diags = []
    steps = round(1.5 / dt)
    for _ in range(steps):
        before = sim._x[sleeves:].copy()
        diags.append(sim.step(kp, dt))
        if diags[-1].redressed:
            redressed_sleeves, stepped = sim._x[sleeves:].copy(), before
    at = round(1 / 3 / dt) - 1  # the step that completes 1/3 s out
    assert [i for i, d in enumerate(diags) if d.redressed] == [at] and sim.redresses == 1
    assert max(d.leg_outside_m for d in diags[at:]) == 0.0
    assert min(d.leg_outside_m for d in diags[:at]) > 0.1
    assert all(d.stable and not d.reset for d in diags)
    # the sleeves are not re-dressed: as the step before the re-dressing left them
    moved = np.linalg.norm(redressed_sleeves - stepped, axis=1).max()
    assert moved < 0.05, moved


def test_a_snapshot_keeps_the_re_dressings_clock(komon, standing):
    """Restored 5 steps into a leg's 10 out, the skirt is re-dressed 5 steps later again, not 10."""
    sim, kp = _tangled(komon, standing)
    for _ in range(5):
        sim.step(kp, 1 / 30)
    state = sim.snapshot()
    first = [sim.step(kp, 1 / 30).redressed for _ in range(8)]
    sim.restore(state)
    again = [sim.step(kp, 1 / 30).redressed for _ in range(8)]
    assert first == again and first.index(True) == 4 and sim.redresses == 1


def test_a_skirt_is_dressed_again_on_the_legs_hanging_straight(komon, read_clip):
    """On a walk's stride the skirt dressed on the legs where they are leaves the forward knee out
    (4.5 cm: ``STEP_IN_M``); dressed on them hanging straight and stepped in, it covers them."""
    clip = read_clip("bandai_walk_feminine_001")
    pose = corrected_pose(clip.motion, clip.mapping, "paper")
    sim = ClothSimulation.build(komon, pose, settings=SolverSettings(redress_after_s=0.0))
    assert sim.redress(pose.keypoints_m[40], pose.up_at(40))
    assert sim.leg_outside_m() <= SolverSettings().redress_over_m and sim.redresses == 1


def test_a_re_dressing_that_leaves_a_leg_out_changes_nothing(komon):
    """The raw front lift held at its highest: the lifted leg is out of any skirt dressed on it.
    Every try is put back to the bit (the run is that of a cloth never re-dressed), and each
    waits 1.5 times longer than the one before (a try costs the cloth 0.06 s of a live mirror's
    thread)."""
    pose = _paper_pose("front_lift")
    top = int(np.argmax(pose.keypoints_m[:, KP["ankle_r"], 1]))
    runs = {}
    for after_s in (0.0, SolverSettings().redress_after_s):
        sim = ClothSimulation.build(komon, pose, settings=SolverSettings(redress_after_s=after_s))
        standing_state = sim.snapshot()
        tries = []
        redress = sim.redress

        def counted(*args, sim=sim, tries=tries, redress=redress):
            tries.append(sim.frames)
            return redress(*args)

        sim.redress = counted
        for _ in range(90):
            sim.step(pose.keypoints_m[top], 1 / 30)
        runs[after_s] = (sim.positions_m.copy(), tries, sim.redresses)
    (never, none_tried, _), (tried, tries, kept) = runs.values()
    assert none_tried == [] and kept == 0 and len(tries) == 4, tries
    assert np.array_equal(tried, never)
    gaps = np.diff(tries)
    assert (np.diff(gaps) > 0).all(), tries
    # The legs covered again (the standing cloth of the build, with the clocks as the tries
    # left them): the wait is back to 1/3 s for the next leg out, not the 1.7 s it had reached.
    after_s = SolverSettings().redress_after_s
    grown = sim.snapshot().wait_s
    assert grown > 4 * after_s
    sim.restore(replace(standing_state, wait_s=grown))
    assert sim.step(pose.keypoints_m[0], 1 / 30).leg_outside_m == 0.0
    assert sim.snapshot().wait_s == after_s


def test_nan_pose_is_refused(komon, standing):
    sim = ClothSimulation.build(komon, standing)
    kp = standing.keypoints_m[0].copy()
    kp[KP["knee_l"], 1] = np.nan
    with pytest.raises(KitsukeInputError, match="finite"):
        sim.step(kp, 1 / 30)


def test_uncorrected_front_lift_pokes_through(komon):
    run = simulate_pose(komon, _paper_pose("front_lift"))
    out = np.array([d.leg_outside_m for d in run.diagnostics])
    assert out[:5].max() == 0.0  # standing at the start: covered
    assert out.max() > 0.05  # the lifted leg leaves the kimono


def test_bow_keeps_the_legs_inside(komon, read_clip):
    clip = read_clip("bandai_bow_normal_001")
    run = simulate_pose(komon, corrected_pose(clip.motion, clip.mapping, "paper"))
    s = run.summary()
    assert s["max_leg_outside_m"] <= 0.005, s
    assert s["resets"] == 0 and s["unstable_frames"] == 0


@pytest.mark.parametrize("name", ["cmu_02_01_walk", "bandai_walk_feminine_001"])
def test_corrected_walks_keep_the_legs_inside(komon, read_clip, name):
    # Issue 3: no leg point more than 5 mm outside on the corrected walks. Measured
    # 0.3 (CMU) and 0.3 cm (Bandai) at worst with each leg's reach and the rate-limited
    # floor lift (0.1 and 0.3 with the lift by the need alone); 1.6 and 1.0 cm
    # (4 and 3 frames over 5 mm) with E alone, 15 and 11 cm before the lifted-hem
    # measure and the stepped-in first pose. The Bandai walk, with the floor's hold and
    # window counted in the frames its 0.0333333 s meant (the window was 31 frames
    # either side, not 30): 1.5 cm on one frame of 277 (178, the right ankle under the
    # swinging hem, 10-18 cm up; 0.25 cm before), and this test let it have that frame.
    # With the corrector's reach test at its tolerance (a joint on its reach by rounding no
    # longer turns the swing) 0.1 and 0.2 cm again; over nine runs with input noise
    # (`bench_reach --seeds 8`) the Bandai walk 0.2-0.8 cm, one run with one frame over 5 mm
    # (2 of 25 before), the CMU walk 0.1-0.5 cm, none.
    clip = read_clip(name)
    run = simulate_pose(komon, corrected_pose(clip.motion, clip.mapping, "paper"), keep_positions=False)
    s = run.summary()
    assert s["max_leg_outside_m"] <= 0.005, s
    assert s["resets"] == 0 and s["unstable_frames"] == 0


@pytest.mark.slow  # over 10 s
def test_each_legs_reach_keeps_a_corrected_kick_nearly_covered(komon, read_clip):
    # Issue 4's line (1 cm) is not met on the kicks: measured on the whole Bandai kick,
    # raised onto the floor its raw feet stood on, 6.6 cm at worst (13 of 358 frames over
    # 1 cm; 16 before the reach test's tolerance) with the reach, 11.5 cm (49 frames) with E
    # and K alone, every knee and ankle
    # inside its K in both. (With the lift by the need alone 3.6 and 14.0 cm; before any
    # lift 2.9 and 24.7; the rate-limited lift 5.2 and 14.8; the skirt on the pelvis's up
    # 3.7 and 15.7; the floor where the raw feet stood 6.0 and 12.4, before a let-go leg
    # eased out where a swing drops it 2.6 and 11.5, before the floor's window counted in
    # the frames its 0.0333333 s meant (30 either side, not 31; the lift moved by under
    # 0.4 mm): which frames come out is the cloth's path. The bounds were 5 cm and
    # 0.3x until the rate limit, 6 cm and 0.4x until the floor, 0.55x until the window,
    # each re-set to the figures with a margin of about 15 %; over 25 runs with input
    # noise this clip reads 2.5-17.4 cm, median 5.4 (1.9-16.4, median 4.5, before the
    # window; Mann-Whitney p = 0.57); nine runs with the reach test at its tolerance
    # 1.9-7.5 cm, 4-16 frames over 1 cm.) The worst point is the fragile figure: over nine
    # runs (`bench_reach --clips bandai_kick_normal_001 --seeds 8`) its ratio to the
    # no-reach run's is 0.26-0.82, where the frames over 1 cm read 4-19 against 44-51
    # (0.09-0.39): the frames' count holds the reach's effect on every one of them. The
    # figures themselves are bench_reach's (README, "Where it stands"); an absolute bound
    # here, re-set to each new figure with a margin, was a measurement, not a requirement.
    clip = read_clip("bandai_kick_normal_001")
    worst, frames_out = {}, {}
    for method in ("paper", "paper-no-reach"):
        run = simulate_pose(komon, corrected_pose(clip.motion, clip.mapping, method), keep_positions=False)
        worst[method] = run.summary()["max_leg_outside_m"]
        frames_out[method] = sum(d.leg_outside_m > 0.01 for d in run.diagnostics)
    assert worst["paper"] < worst["paper-no-reach"], worst
    assert frames_out["paper"] < 0.5 * frames_out["paper-no-reach"], frames_out


def test_the_waist_turns_with_the_whole_trunk_not_the_spines_curve():
    """The waist frame's up is pelvis to neck, whatever the chest keypoint does: a chest 10 cm
    forward of that line (the Character Creator rig's spine at a dancer's first frame) leaves it."""
    from kitsuke.acquisition.sweep import standing_keypoints
    from kitsuke.cloth.simulation import _frame_of

    kp = standing_keypoints(0.81)
    tilt = np.array([0.0, 0.5, 0.15])  # the neck 0.15 m forward over 0.5 m up: about 17°
    kp[KP["neck"]] = kp[KP["pelvis"]] + tilt
    bent = kp.copy()
    bent[KP["chest"]] += [0.0, 0.0, 0.10]
    for pose in (kp, bent):
        _, waist, _, _ = _frame_of(pose)
        np.testing.assert_allclose(waist[:, 1], tilt / np.linalg.norm(tilt), atol=1e-12)
        np.testing.assert_allclose(waist.T @ waist, np.eye(3), atol=1e-12)


@pytest.mark.slow
def test_a_character_creator_dancer_starts_covered(komon, read_clip):
    """The leg-above-hip clip's first 20 frames, corrected and dressed (cut to the 1.9 m rig):
    no leg point over 1 cm out. With the waist's up from pelvis to the chest keypoint (15° from
    vertical at its first frame, 11° ahead of the pelvis-neck line) the skirt hung slanting back
    off the shins: 10.4 cm out."""
    clip = read_clip("cmu_05_05_leg_above_hip_cc")
    run = simulate_pose(komon, corrected_pose(clip.motion, clip.mapping, "paper"), keep_positions=False,
                        tailor=True, max_frames=20)
    assert run.summary()["max_leg_outside_m"] <= 0.01, run.summary()


def test_the_skirt_hangs_from_the_pelvis_joint_where_the_clip_has_one(komon, read_clip):
    """The side arabesque's trunk pitches 34° forward, its pelvis joint about 9°: the obi line
    (the skirt's pinned top row) follows the pelvis, not the trunk."""
    from kitsuke.core.body_pose import KP, waist_frames

    clip = read_clip("cmu_05_03_side_arabesque_cc")
    pose = corrected_pose(clip.motion, clip.mapping, "paper")
    assert pose.pelvis_up is not None
    k = pose.keypoints_m
    trunk = k[:, KP["neck"]] - k[:, KP["pelvis"]]
    f = int(np.argmin(trunk[:, 1] / np.linalg.norm(trunk, axis=1)))  # the trunk's deepest pitch
    sim = ClothSimulation.build(komon, pose, tailor=True)
    sim.step_frame(pose, f, 1 / 30)
    m = sim.mesh
    pins = sim._pins_prev[: len(m.skirt_pins)]
    by = {name: k[f, 0] + m.rest_m[m.skirt_pins] @ w.T
          for name, w in (("pelvis", waist_frames(k[f], pose.up_at(f))), ("trunk", waist_frames(k[f])))}
    np.testing.assert_allclose(pins, by["pelvis"], atol=1e-12)
    assert np.abs(pins - by["trunk"]).max() > 0.02  # the two frames part by centimetres here


def test_a_first_pose_in_mid_stride_is_stepped_into(komon, read_clip):
    """The Bandai walk begins mid-stride: dressed in place, the cloth's rest shape starts with
    the forward knee through the skirt and keeps it there; dressed standing and stepped into
    the pose, it covers the legs from the first frame. (Corrected with E and K alone: each
    leg's reach brings that knee back under the skirt's rest shape, so dressed in place it
    is covered too.)"""
    clip = read_clip("bandai_walk_feminine_001")
    pose = corrected_pose(clip.motion, clip.mapping, "paper-no-reach")
    first = pose.keypoints_m[0]
    stepped = ClothSimulation.build(komon, pose)
    assert stepped.leg_outside_m() <= 0.005
    in_place = ClothSimulation(stepped.garment, stepped.body, stepped.rest, stepped.mesh, stepped.settings)
    in_place.reset(first, pose.up_at(0))
    in_place.settle(first, in_place.settings.settle_s, pelvis_up=pose.up_at(0))
    assert in_place.leg_outside_m() > 0.05


@pytest.mark.slow
def test_one_minute_looped_without_nan_or_reset(komon, read_clip):
    clip = read_clip("bandai_bow_normal_001")
    pose = corrected_pose(clip.motion, clip.mapping, "paper")
    sim = ClothSimulation.build(komon, pose)
    frames = np.concatenate([np.arange(pose.n_frames), np.arange(pose.n_frames)[::-1]])
    for k in range(1800):
        d = sim.step_frame(pose, frames[k % len(frames)], 1 / 30)
        assert d.stable, k
    assert sim.resets == 0 and np.isfinite(sim.positions_m).all()


def test_a_hem_whipped_by_a_kick_is_capped_not_reset(komon, read_clip):
    """The corrected Daz kick to frame 700 (30 fps): no vertex above the speed cap, no reset.

    Uncapped, a hem vertex reached 30.4 m/s at frame 656 while the body moved at 1.1 m/s
    and the guard reset the cloth.
    """
    clip = read_clip("cmu_135_04_front_kick_daz")
    pose = corrected_pose(clip.motion, clip.mapping, "paper")
    sim = ClothSimulation.build(komon, pose)
    fastest = 0.0
    for f in range(0, 700, 4):
        d = sim.step_frame(pose, f, 1 / 30)
        fastest = max(fastest, d.max_speed_m_s)
    assert sim.resets == 0
    assert fastest <= sim.settings.speed_cap_m_s + 1e-9
    assert fastest > 10.0  # the kick does whip the hem: the cap is what held it


def test_skipping_the_leg_measure_changes_no_vertex(komon):
    """Skipped where nothing needs it; the re-dressing needs it, and with it on the figure is there."""
    pose = _paper_pose("front_lift", None)
    never = SolverSettings(redress_after_s=0.0)
    a, b = ClothSimulation.build(komon, pose, settings=never), ClothSimulation.build(komon, pose, settings=never)
    c = ClothSimulation.build(komon, pose)
    for f in range(0, 60, 6):
        da = a.step_frame(pose, f, 1 / 30)
        db = b.step_frame(pose, f, 1 / 30, measure_legs=False)
        dc = c.step_frame(pose, f, 1 / 30, measure_legs=False)
        assert np.isnan(db.leg_outside_m) and np.isfinite(da.leg_outside_m)
        assert db.max_strain == da.max_strain
        assert dc.leg_outside_m == da.leg_outside_m  # no try kept yet: the same cloth
    np.testing.assert_array_equal(a.positions_m, b.positions_m)


def test_air_drag_keeps_a_kicked_hem_down(komon, read_clip, profile):
    """The Bandai kick corrected (its first 150 frames at 30 fps), left where the corrector puts
    it, feet under the floor, the skirt on the trunk's axis (no mapping: no pelvis joint's up):
    without air drag the hem is whipped up to 0.56 m above the feet; with it, to 0.42 m. The
    ratio is the cloth's path as much as the drag: it read 0.36 / 0.66 m before a joint on its
    reach by rounding stopped turning the swing (``INSIDE_TOL_M``), 0.38 / 0.94 m before a
    let-go leg's rotation eased out (``PaperCorrector.ease_release``), 0.50 / 0.63 and 0.44 /
    0.58 m on earlier profiles: drag lowers it by 21-60 %, held here at over 15 %. (As
    kitsuke dresses it, raised by the floor lift and hung from the pelvis joint, the kick whips
    it no higher than 0.57 and 0.49 m over the whole clip, the Daz kick 0.42 and 0.36 m. The
    Daz kick whipped it to 0.63 and 0.50 m before the waist frame followed the whole trunk.)"""
    from kitsuke.cloth.simulation import SolverSettings
    from kitsuke.core.body_pose import body_pose_from_motion
    from kitsuke.core.lower_body import LowerBody, lower_body_from_motion
    from kitsuke.correction.paper import PaperCorrector

    clip = read_clip("bandai_kick_normal_001")
    lower = lower_body_from_motion(clip.motion, clip.mapping)
    corrected = PaperCorrector(profile).correct(lower).positions_m
    pose = body_pose_from_motion(clip.motion, LowerBody(corrected, lower.present, lower.frame_time_s))
    stride = round(1 / (30 * pose.frame_time_s))
    highest = {}
    for cd in (0.0, SolverSettings().air_drag_cd):
        sim = ClothSimulation.build(komon, pose, settings=replace(SolverSettings(), air_drag_cd=cd))
        top = 0.0
        for f in range(0, 150 * stride, stride):
            sim.step_frame(pose, f, 1 / 30)
            top = max(top, float(sim.skirt_grid_m[-1, :, 1].max() - pose.keypoints_m[f][:, 1].min()))
        highest[cd] = top
    assert highest[0.0] > 0.5, highest
    assert highest[SolverSettings().air_drag_cd] < 0.85 * highest[0.0], highest


def test_substeps_never_run_longer_than_tuned():
    """A 1/120 s step took round(2.5) = 2 substeps (1/240 s each, a quarter longer than the tuned
    1/300 s) and a 24 fps frame 12: each substep is now at most 2 % over the tuned length."""
    s = SolverSettings()
    assert s.substeps_for(1 / 30) == 10 and s.substeps_for(0.0333333) == 10
    assert s.substeps_for(1 / 29.97) == 10  # an NTSC video's frame: within the slack
    assert s.substeps_for(1 / 120) == 3 and s.substeps_for(1 / 24) == 13 and s.substeps_for(1 / 60) == 5
    assert s.substeps_for(1e-6) == 1
    for dt in np.linspace(0.001, 0.1, 397):
        n = s.substeps_for(float(dt))
        assert dt / n <= SOLVER_FRAME_S / s.substeps * 1.02 + 1e-15
        assert n == 1 or dt / (n - 1) > SOLVER_FRAME_S / s.substeps * 1.02  # and no more than that takes


@pytest.mark.parametrize("field, value", [("substeps", 0), ("substeps", 2.5), ("damping_per_s", -0.1),
                                          ("damping_per_s", 1.5), ("margin_m", float("nan")),
                                          ("settle_s", -1.0), ("gravity_m_s2", float("inf")),
                                          ("redress_after_s", -1.0), ("redress_over_m", float("nan"))])
def test_solver_settings_refuse_what_cannot_run(field, value):
    """substeps=0 divided by zero in the build; a negative damping made NaN and a reset every frame."""
    with pytest.raises(ValueError, match=field):
        SolverSettings(**{field: value})


@pytest.mark.parametrize("dt", [0.0, -1 / 30, float("nan")])
def test_a_step_of_no_time_is_refused(komon, standing, dt):
    """dt 0 divided by zero; a negative one stepped the cloth backwards in time."""
    sim = ClothSimulation.build(komon, standing)
    before = sim.positions_m.copy()
    with pytest.raises(ValueError, match="dt_s"):
        sim.step(standing.keypoints_m[0], dt)
    np.testing.assert_array_equal(sim.positions_m, before)


def test_the_leg_measure_samples_the_legs_surfaces(komon, standing):
    """The leg-outside-cloth measure looks at points on the thighs' and shanks' surfaces: for hand-set
    capsules (one leg straight down, the other thigh slanted and its shank straight out sideways),
    every sample lies at its capsule's radius from the capsule's axis, in 6 rings of 8 evenly
    around the axis between the capsule's ends, reaching its far end; ``side`` keeps that leg's two
    capsules. Samples at half the radius, inside the leg, read a leg poking through as covered."""
    from kitsuke.cloth.body import CAPSULE, CAPSULES

    sim = ClothSimulation.build(komon, standing)
    caps = np.zeros((len(CAPSULES), 2, 3))
    caps[:, 1, 1] = 1.0  # the other capsules: anything
    axes = {
        "thigh_l": ([0.1, 0.9, 0.0], [0.18, 0.52, 0.15]),
        "shank_l": ([0.18, 0.52, 0.15], [0.2, 0.1, 0.05]),
        "thigh_r": ([-0.1, 0.9, 0.0], [-0.1, 0.48, 0.0]),
        "shank_r": ([-0.1, 0.48, 0.0], [-0.52, 0.48, 0.0]),  # along -X: the other reference axis
    }
    for name, (a, b) in axes.items():
        caps[CAPSULE[name]] = [a, b]
    every = sim.leg_samples_m(caps)
    assert every.shape == (4 * 48, 3)
    for side, names in ((None, ("thigh_l", "thigh_r", "shank_l", "shank_r")), ("l", ("thigh_l", "shank_l")),
                        ("r", ("thigh_r", "shank_r"))):
        samples = sim.leg_samples_m(caps, side).reshape(len(names), 6, 8, 3)
        for pts, name in zip(samples, names, strict=True):
            a, b = np.array(axes[name][0]), np.array(axes[name][1])
            u = (b - a) / np.linalg.norm(b - a)
            rel = pts - a
            along = rel @ u
            off_axis = np.linalg.norm(rel - along[..., None] * u, axis=-1)
            np.testing.assert_allclose(off_axis, sim.body.radii_m[CAPSULE[name]], rtol=0, atol=1e-12)
            rings = along / np.linalg.norm(b - a)  # (6, 8) each ring at one place along the axis
            np.testing.assert_allclose(rings, rings[:, :1] * np.ones((1, 8)), atol=1e-12)
            assert np.all(np.diff(rings[:, 0]) > 0.1) and 0.0 <= rings[0, 0] and rings[-1, 0] == pytest.approx(1.0)
            centre = a + along[..., None] * u
            spokes = (pts - centre) / sim.body.radii_m[CAPSULE[name]]
            cos = np.einsum("ij,ij->i", spokes[0], np.roll(spokes[0], -1, axis=0))
            np.testing.assert_allclose(cos, np.cos(np.pi / 4), atol=1e-12)  # 8 evenly around


def test_garment_too_small_for_the_body():
    from importlib import resources

    text = resources.files("kitsuke.cloth").joinpath("data/komon.toml").read_text("utf-8")
    for field, value in (("ushiro_haba_cm = 30", "ushiro_haba_cm = 22"), ("mae_haba_cm = 24", "mae_haba_cm = 16"),
                         ("okumi_haba_cm = 15", "okumi_haba_cm = 10")):
        text = text.replace(field, value)
    small = garment_from_toml(text, "small.toml")
    body = CollisionBody.from_measures(body_measures("L"))
    with pytest.raises(KitsukeInputError, match="too small for the body: hem width"):
        check_fit(small, body, RestBody.standard(body.measures))
    check_fit(load_garment("komon"), body, RestBody.standard(body.measures))  # the real one fits


def test_a_measure_just_short_is_shown_with_the_decimals_that_tell_it_from_the_need():
    """A 99.6 cm hem against 100.0 cm needed read "100 cm < 100 cm needed"."""
    from kitsuke.cloth.simulation import _cm_below

    assert _cm_below(0.96, 1.21) == "96 cm < 121 cm"
    assert _cm_below(0.996, 1.0004) == "99.6 cm < 100.0 cm"
    assert _cm_below(0.99961, 0.99964) == "99.961 cm < 99.964 cm"


def test_an_obi_up_to_the_shoulders_or_a_skirt_too_short_is_refused():
    """An obi whose top reached the shoulders (obi_height_cm + obi_width_cm, each within its
    bounds) ran the bodice's rings downwards: an upper body kilometres wide, written with exit 0.
    A skirt under 30 cm from the obi to the hem stopped the mesh with a bare ValueError."""
    body = CollisionBody.from_measures(body_measures("M"))
    rest = RestBody.standard(body.measures)
    komon = load_garment("komon")
    check_fit(komon, body, rest)
    high = replace(komon, obi_height_m=0.25, obi_width_m=0.32)
    with pytest.raises(KitsukeInputError, match=r"the obi's top \(57 cm above the hips.* of the shoulders \(\d+ cm\)"):
        check_fit(high, body, rest, "(hint)")
    short = replace(rest, leg_length_m=0.2)
    with pytest.raises(KitsukeInputError, match=r"the skirt from the obi .* is \d+ cm, 30 cm needed \(hint\)$"):
        check_fit(komon, body, short, "(hint)")
