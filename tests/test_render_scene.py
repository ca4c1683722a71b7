"""The dressed body rendered and measured: the kimono covers the corrected leg, not the raw kick."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.cloth.garment import load_garment
from kitsuke.cloth.run import corrected_pose
from kitsuke.cloth.simulation import ClothSimulation
from kitsuke.core.body_pose import KP
from kitsuke.core.mapping import find_mapping
from kitsuke.experiment.paper_motions import paper_motion
from kitsuke.render.renderer import Renderer
from kitsuke.render.scene import Look, body_layers, kimono_layers, view_camera

W, H = 320, 400


@pytest.fixture(scope="module")
def renderer(gl_context):
    r = Renderer(gl_context, W, H)
    yield r
    r.release()


@pytest.fixture(scope="module")
def lifted():
    """Front lift at its peak, raw and corrected, cloth stepped to that frame."""
    motion = paper_motion("front_lift")
    mapping = find_mapping(motion.skeleton, "front_lift")
    garment = load_garment("komon")
    out = {}
    for method in (None, "paper"):
        pose = corrected_pose(motion, mapping, method)
        sim = ClothSimulation.build(garment, pose)
        peak = pose.n_frames // 2
        for f in range(peak + 1):
            sim.step_frame(pose, f, pose.frame_time_s)
        out[method or "raw"] = (pose.keypoints_m[peak], sim)
    return garment, out


def leg_pixels_outside_kimono(renderer, kp, sim, garment, view):
    """Leg pixels seen (not hidden by the kimono) above the kimono's lower edge, and all leg pixels there.

    The kimono's and the legs' masks are rendered separately for the
    silhouettes, and together for what is in front: a leg poking out in
    front of the skirt is inside the skirt's silhouette but visible.
    """
    cam = view_camera(view, kp, W, H)
    layers = kimono_layers(sim.positions_m, sim.mesh, Look.of(garment)) + body_layers(kp, sim.body)
    kimono_alone = renderer.render_layer_alone(layers[0], cam)
    legs_alone = renderer.render_layer_alone(layers[2], cam)
    visible = renderer.render_masks(layers, cam)["legs"]
    # per image column, the kimono's lowest pixel: the hem as seen
    rows = np.arange(H)[:, None]
    hem = np.where(kimono_alone.any(axis=0), np.where(kimono_alone, rows, -1).max(axis=0), -1)
    above = rows < hem[None, :]
    return int((visible & above).sum()), int((legs_alone & above).sum())


@pytest.mark.parametrize("view", ["front", "side"])
def test_raw_kick_shows_the_leg_corrected_does_not(renderer, lifted, view):
    garment, states = lifted
    raw_out, raw_legs = leg_pixels_outside_kimono(renderer, *states["raw"], garment, view)
    cor_out, cor_legs = leg_pixels_outside_kimono(renderer, *states["paper"], garment, view)
    assert raw_legs > 0 and cor_legs > 0  # the legs are in the picture above the hem
    assert raw_out > 200, raw_out  # measured: 469 px side, more in front
    assert cor_out == 0, cor_out


def test_dressed_frame_is_not_blank(renderer, lifted):
    garment, states = lifted
    kp, sim = states["paper"]
    layers = kimono_layers(sim.positions_m, sim.mesh, Look.of(garment)) + body_layers(kp, sim.body)
    img = renderer.render(layers, view_camera("front", kp, W, H))
    drawn = img[:, :, 3] > 0
    assert 0.1 < drawn.mean() < 0.6
    assert img[drawn, :3].std() > 10  # shaded and patterned, not one flat colour


@pytest.mark.parametrize("view", ["front", "side"])
def test_a_tall_body_is_framed_floor_to_head_and_a_usual_one_as_before(view):
    """The Character Creator clips' heads (2.0 m up) were cut off by the default frame (to 1.8 m)."""
    from kitsuke.render.scene import VIEW_TOP_M, frame_top_m

    kp = corrected_pose(paper_motion("front_lift"), find_mapping(paper_motion("front_lift").skeleton, "x"), None)
    assert frame_top_m(kp) < VIEW_TOP_M  # the demo's body: the default frame, to the bit
    k0 = kp.keypoints_m[0]
    default = view_camera(view, k0, W, H)
    np.testing.assert_array_equal(view_camera(view, k0, W, H, top_m=frame_top_m(kp)).view_matrix(),
                                  default.view_matrix())
    # the floor under the body, and the top of a head whose neck is 1.75 m up (top_m 2.05 m:
    # the head 0.26 m above the neck, and 4 cm of room)
    floor_and_head = np.array([[k0[0, 0], 0.0, k0[0, 2]], [k0[0, 0], 2.01, k0[0, 2]]])
    v_default = default.project(floor_and_head)[:, 1]
    assert v_default[1] < 0  # cut off by the default frame
    v_tall = view_camera(view, k0, W, H, top_m=2.05).project(floor_and_head)[:, 1]
    assert 0 <= v_tall[1] < 0.05 * H and 0.9 * H < v_tall[0] <= H  # head at the top, floor at the bottom


@pytest.mark.parametrize("view", ["front", "side", "orbit"])
def test_the_view_cameras_keep_their_height_and_distance_when_the_hips_roll(view):
    """The leg-above-hip clip rolls its hips 35°: the side camera's eye rose from 0.97 to 2.92 m
    with them (it followed the hips' own axis, as the orbit did part of its way round)."""
    from scipy.spatial.transform import Rotation

    kp = corrected_pose(paper_motion("front_lift"), find_mapping(paper_motion("front_lift").skeleton, "x"), None)
    level = kp.keypoints_m[0].copy()
    rolled = level.copy()
    pelvis = level[KP["pelvis"]]
    rolled[[KP["hip_l"], KP["hip_r"]]] = pelvis + Rotation.from_euler("z", 35, degrees=True).apply(
        level[[KP["hip_l"], KP["hip_r"]]] - pelvis)  # rolled about the forward axis (+Z here)
    for t_s in (0.0, 2.0):
        a, b = view_camera(view, level, W, H, t_s=t_s), view_camera(view, rolled, W, H, t_s=t_s)
        np.testing.assert_allclose(a.view_matrix(), b.view_matrix(), atol=1e-9)


def test_the_kimono_covers_each_upper_arm_from_the_shoulder_to_its_sleeve(lifted):
    """The sleeve is sewn on 裄 − 袖幅 from the neck: on raised arms it hung clear of the
    shoulders and nothing drew the upper arm between (a new-user walkthrough on messi5)."""
    from kitsuke.cloth.body import CAPSULE
    from kitsuke.core.body_pose import KP

    garment, states = lifted
    kp, sim = states["paper"]
    plain = kimono_layers(sim.positions_m, sim.mesh, Look.of(garment))[0]
    radius = float(sim.body.radii_m[CAPSULE["upper_arm_l"]])
    covered = kimono_layers(sim.positions_m, sim.mesh, Look.of(garment), kp, sim.body)[0]
    np.testing.assert_array_equal(covered.vertices_m[: len(plain.vertices_m)], plain.vertices_m)
    extra = covered.vertices_m[len(plain.vertices_m):]
    assert len(extra) > 0 and covered.uv is not None and len(covered.uv) == len(covered.vertices_m)
    pins = sim.mesh.sleeve_pins
    for i, side in enumerate("lr"):
        start = sim.positions_m[pins[(pins[:, 1] == i) & (pins[:, 2] == 0), 0]].mean(axis=0)
        shoulder = kp[KP[f"shoulder_{side}"]]
        # some cover vertex within the cover's radius of the shoulder and of the sleeve's start
        for end in (shoulder, start):
            assert np.linalg.norm(extra - end, axis=1).min() < radius + 0.02


@pytest.mark.parametrize("view", ["front", "side"])
def test_a_clip_whose_floor_is_not_at_zero_is_framed_on_its_own_floor(read_clip, view):
    """A file with its origin at the hips (the CMU walk 1 m lower): the camera aimed at a floor at
    Y = 0 and showed the head and the obi. Framed on the floor its feet stand on, it looks as
    the clip does on Y = 0; the shared clips are framed on Y = 0 as before."""
    from dataclasses import replace

    from kitsuke.render.scene import frame_floor_m

    walk = read_clip("cmu_02_01_walk")
    pose = corrected_pose(walk.motion, walk.mapping, None)
    assert frame_floor_m([pose]) == 0.0
    low = replace(pose, keypoints_m=pose.keypoints_m - [0.0, 1.0, 0.0])
    floor = frame_floor_m([low])
    assert -1.0 < floor < -0.9
    k, k_low = pose.keypoints_m[0], low.keypoints_m[0]
    cam = view_camera(view, k, W, H)
    cam_low = view_camera(view, k_low, W, H, floor_m=floor)
    np.testing.assert_allclose(cam_low.project(k_low), cam.project(k + [0.0, -1.0 - floor, 0.0]), atol=1e-6)
    assert (view_camera(view, k_low, W, H).project(k_low)[:, 1] > H).any()  # the feet below the panel, as it was


def test_the_debug_floor_drawing_has_a_colour_per_level(renderer, lifted):
    """--debug drew K and E for knees and ankles in one yellow, with no key to them: now the
    knees yellow and the ankles cyan (the panel's key says so), each level its own layer."""
    from kitsuke.correction.profile import load_profile
    from kitsuke.render.scene import DEBUG_COLOURS, DEBUG_KEY, floor_debug_layers

    _, out = lifted
    kp, _ = out["paper"]
    layers = floor_debug_layers(kp, load_profile())
    assert [layer.name for layer in layers] == ["debug_knee", "debug_ankle"]
    assert [layer.material.colour for layer in layers] == [DEBUG_COLOURS["knee"], DEBUG_COLOURS["ankle"]]
    assert DEBUG_COLOURS["knee"] != DEBUG_COLOURS["ankle"] and "ankles cyan" in DEBUG_KEY
    masks = renderer.render_masks(layers, view_camera("front", kp, W, H))
    assert masks["debug_knee"].sum() > 50 and masks["debug_ankle"].sum() > 50  # both drawn, on the floor


@pytest.mark.parametrize("name, view, low, high, size, foot, also", [
    # the front lift's foot and ghost, 0.95 m ahead of the pelvis, ran off the side panel (the demo's picture)
    ("front_lift", "side", 0.3, 0.6, (480, 640), "ankle_r", "pelvis"),
    # the side spread's raw foot, 0.8 m out to the right, off the front panel (its figure-4 key frame)
    ("side_spread", "front", -0.6, -0.2, (360, 450), "toe_r", "ankle_l"),
])
def test_a_leg_reaching_far_out_is_kept_in_its_panel(read_clip, name, view, low, high, size, foot, also):
    """Where a body reaches more than 0.6 m ahead or aside, the side or front camera looks that
    way by the middle of its extent; a clip that stays within 0.6 m is framed as before."""
    from kitsuke.core.body_pose import KP
    from kitsuke.render.scene import frame_ahead_m, frame_aside_m

    look = {"side": ("ahead_m", frame_ahead_m), "front": ("aside_m", frame_aside_m)}[view]
    motion = paper_motion(name)
    mapping = find_mapping(motion.skeleton, name)
    raw, corrected = corrected_pose(motion, mapping, None), corrected_pose(motion, mapping, "paper")
    offset = look[1]([raw, corrected])
    assert low < offset < high
    f = int(np.argmax(raw.keypoints_m[:, KP["ankle_r"], 1]))  # the foot at its highest
    kp = raw.keypoints_m[f]
    w, h = size
    assert not 0 <= view_camera(view, kp, w, h).project(kp[None, KP[foot]])[0, 0] <= w  # off it, as it was
    for joint in (foot, also):
        assert 0 <= view_camera(view, kp, w, h, **{look[0]: offset}).project(kp[None, KP[joint]])[0, 0] <= w
    bow = read_clip("bandai_bow_normal_001")
    assert look[1]([corrected_pose(bow.motion, bow.mapping, None)]) == 0.0


def _framed_before(view, kp, poses, t_s=0.0, w=480, h=640):
    """The camera before ``clip_framing``: the head's height, the floor and the look off the pelvis."""
    from kitsuke.render import scene

    return view_camera(view, kp, w, h, t_s, top_m=max(scene.frame_top_m(p) for p in poses),
                       floor_m=scene.frame_floor_m(poses), ahead_m=scene.frame_ahead_m(poses),
                       aside_m=scene.frame_aside_m(poses))


def _raw_and_corrected(read_clip, name):
    if name in ("front_lift", "side_spread"):
        motion = paper_motion(name)
        mapping = find_mapping(motion.skeleton, name)
        return corrected_pose(motion, mapping, None), corrected_pose(motion, mapping, "paper")
    clip = read_clip(name)
    return (corrected_pose(clip.motion, clip.mapping, None).every(4),
            corrected_pose(clip.motion, clip.mapping, "paper").every(4))


@pytest.mark.parametrize("name", ["cmu_05_06_dance_jete", "cmu_05_05_leg_above_hip_cc", "cmu_05_03_side_arabesque_cc",
                                  "front_lift"])
def test_clip_framing_keeps_every_drawn_keypoint_in_every_view(read_clip, name):
    """The jete's split feet, the leg above hip's raw foot over its head and the arabesque's hands
    ran off 480x640 front and side panels on 4-38 % of frames, the front lift's raw foot off the
    orbit; framed by ``clip_framing``, with the raw legs drawn over the corrected body, every
    keypoint stays 10 px inside the sides and top on every frame, and above the foot (a foot
    nearer the side camera than its target was under it)."""
    from kitsuke.render import scene

    raw, cor = _raw_and_corrected(read_clip, name)
    framing = scene.clip_framing([raw, cor], [None, raw])
    w, h = 480, 640
    cut_before = 0
    for f in range(cor.n_frames):
        t_s = f * cor.frame_time_s
        kp = cor.keypoints_m[f]
        ghost = raw.keypoints_m[f] + [0.0, kp[KP["pelvis"], 1] - raw.keypoints_m[f, KP["pelvis"], 1], 0.0]
        for view in ("front", "side", "orbit"):
            for body, pts in ((kp, kp), (kp, ghost), (raw.keypoints_m[f], raw.keypoints_m[f])):
                uv = framing.camera(view, body, w, h, t_s).project(pts)
                assert (uv > 10).all() and (uv[:, 0] < w - 10).all() and (uv[:, 1] < h).all(), (f, view)
                before = _framed_before(view, body, [raw, cor], t_s).project(pts)
                cut_before += not ((before >= 0).all() and (before[:, 0] <= w).all() and (before[:, 1] <= h).all())
    assert cut_before > 0  # the frame before this one cut them


@pytest.mark.parametrize("name", ["bandai_bow_normal_001", "cmu_02_01_walk", "bandai_walk_feminine_001", "side_spread",
                                  "front_lift"])
def test_clip_framing_leaves_bodies_within_the_default_frame_as_they_were(read_clip, name):
    """Bodies that stay within the frame before ``clip_framing`` are drawn as before, to the bit,
    in the front and side views (the orbit may move back for a foot its turn brings near)."""
    from kitsuke.render.scene import clip_framing

    raw, cor = _raw_and_corrected(read_clip, name)
    framing = clip_framing([raw, cor], [None, raw])
    for f in (0, raw.n_frames // 2):
        kp = cor.keypoints_m[f]
        for view in ("front", "side"):
            np.testing.assert_array_equal(framing.camera(view, kp, 480, 640).view_matrix(),
                                          _framed_before(view, kp, [raw, cor]).view_matrix(), err_msg=view)


def test_clip_framing_frames_a_ghost_only_where_it_is_drawn_and_one_per_pose():
    """A ghost changes the frame only on its own pose's frames, and a list of ghosts that does not
    pair with the poses is refused, not zipped short."""
    from kitsuke.render.scene import clip_framing

    motion = paper_motion("front_lift")
    mapping = find_mapping(motion.skeleton, "front_lift")
    raw, cor = corrected_pose(motion, mapping, None), corrected_pose(motion, mapping, "paper")
    assert clip_framing([cor]) != clip_framing([cor], [raw])  # the raw foot, 0.95 m ahead
    still = raw.first(1)  # standing: drawn only on frame 0
    assert clip_framing([cor.first(1)], [raw]) == clip_framing([cor.first(1)], [still])
    with pytest.raises(ValueError, match="one ghost"):
        clip_framing([cor], [None, raw])


def test_the_zori_follows_a_tilted_foot(lifted):
    """The sole was held level at the foot's lower end: under a lifted leg's toe-up tabi it came
    away from the foot, a bar under the heel. Each end now sits under its end of the tabi."""
    _, out = lifted
    kp, sim = out["raw"]  # the front lift at its peak: the right foot well off the floor, toe up
    ankle, toe = kp[KP["ankle_r"]], kp[KP["toe_r"]]
    assert toe[1] - ankle[1] > 0.05 and ankle[1] > 0.2, (ankle, toe)
    tabi, zori = (layer for layer in body_layers(kp, sim.body, parts=("tabi", "zori")))
    right = lambda v: v[np.linalg.norm(v - ankle, axis=1) < 0.3]  # the right foot's vertices
    sole, sock = right(zori.vertices_m), right(tabi.vertices_m)
    along = toe - ankle
    along[1] = 0.0
    along /= np.linalg.norm(along)
    s = (sole - ankle) @ along
    rise = np.polyfit(s, sole[:, 1], 1)[0]  # the sole's height per metre along the foot
    assert rise > 0.2, rise  # tilted up toward the toe as the tabi is (0 when held level)
    assert sole[:, 1].max() > sock[:, 1].min()  # touching the tabi, not a bar below it


def test_a_foot_pointing_down_is_drawn_down_not_flat_across(lifted):
    """The CMU walk's rear foot, toe 14 cm below the ankle and 1 cm across, was drawn as a tabi
    17 cm flat along that 1 cm's way: sideways out of the leg."""
    _, out = lifted
    kp, sim = out["raw"]
    kp = kp.copy()
    ankle = kp[KP["ankle_l"]] = kp[KP["ankle_l"]] + [0.0, 0.3, 0.0]  # the foot off the floor
    kp[KP["toe_l"]] = ankle + [0.01, -0.14, -0.01]
    tabi, _ = body_layers(kp, sim.body, parts=("tabi", "zori"))
    foot = tabi.vertices_m[np.linalg.norm(tabi.vertices_m - ankle, axis=1) < 0.25]
    across = np.linalg.norm((foot - ankle)[:, [0, 2]], axis=1).max()
    assert across < 0.09, across  # the heel's 4 cm and the tabi's radius, not 17 cm out
    assert foot[:, 1].min() < ankle[1] - 0.15  # down to the toe
