"""Rendering a dressed clip: backdrop, labels, one panel's feedback, and the tiled video, on real EGL."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from kitsuke.cloth.run import corrected_pose
from kitsuke.cloth.simulation import ClothSimulation
from kitsuke.core.body_pose import BodyPose
from kitsuke.core.lower_body import lower_body_from_motion
from kitsuke.core.mapping import find_mapping
from kitsuke.correction.baselines import make_corrector
from kitsuke.experiment.paper_motions import paper_motion
from kitsuke.render import clip as clip_module
from kitsuke.render.clip import (
    FEEDBACK,
    GHOST_KEY,
    TINT_KEY,
    ClipStats,
    Variant,
    background,
    label,
    render_clip,
    render_panel,
)
from kitsuke.render.renderer import Renderer
from kitsuke.render.scene import Look, body_layers, clip_framing
from kitsuke.sink.video import VideoWriter, probe_video, read_video_frames
from kitsuke.source.frames import read_image
from tests.coarse import COARSE_MESH as COARSE
from tests.conftest import make_current

pytestmark = pytest.mark.usefixtures("gl_context_current")

W, H = 96, 120  # one panel, pixels
FRAMES = (80, 83, 86)  # the front lift held high (30 fps): the correction is active on each


@pytest.fixture(scope="module")
def lift(profile):
    """Raw and corrected front-lift poses on FRAMES, and where the correction acted."""
    motion = paper_motion("front_lift")
    mapping = find_mapping(motion.skeleton, "front_lift")
    raw, cor = (corrected_pose(motion, mapping, m, profile) for m in (None, "paper"))
    needed = make_corrector("paper", profile).correct(lower_body_from_motion(motion, mapping)).needed
    cut = list(FRAMES)
    sub = lambda p: BodyPose(p.keypoints_m[cut], p.present, p.frame_time_s)
    assert needed[cut].all()
    return sub(raw), sub(cor), needed[cut]


def variants(komon, lift) -> list[Variant]:
    """Fresh simulations, dressed on each pose's first frame."""
    raw, cor, needed = lift
    return [Variant("uncorrected", raw, ClothSimulation.build(komon, raw, **COARSE)),
            Variant("corrected", cor, ClothSimulation.build(komon, cor, **COARSE), needed, raw)]


@pytest.fixture(scope="module")
def built(komon, lift):
    return variants(komon, lift)


@pytest.fixture(scope="module")
def renderer(gl_context):
    make_current(gl_context)
    r = Renderer(gl_context, W, H)
    yield r
    make_current(gl_context)
    r.release()


@pytest.fixture(scope="module")
def look(komon):
    return Look.of(komon)


# ---------------------------------------------------------------- background, label

def test_background_by_hand():
    """Wall 232, 228, 220 less 30 y; floor from 62 % down, 176, 168, 156 less 40 (y - 0.62); y = row / (H - 1)."""
    img = background(5, 100)
    assert img.shape == (100, 5, 3) and img.dtype == np.uint8 and img.flags.writeable
    np.testing.assert_array_equal(img[0], np.tile([232, 228, 220], (5, 1)))
    np.testing.assert_array_equal(img[61, 0], [213, 209, 201])  # y = 0.616: 232 - 18.5 ...
    np.testing.assert_array_equal(img[62, 0], [175, 167, 155])  # y = 0.626: the floor
    np.testing.assert_array_equal(img[99, 0], [160, 152, 140])  # y = 1: 176 - 15.2 ...
    assert (img == img[:, :1]).all()  # the same in every column
    assert np.all(np.diff(img[:62].astype(int), axis=0) <= 0) and np.all(np.diff(img[62:].astype(int), axis=0) <= 0)


def test_label_writes_white_text_on_a_dark_box_top_left_on_a_copy():
    """A dark box at the top left with white letters in it, readable on a light studio wall and on
    a black photo alike; nothing else changes and the input is kept."""
    img = background(200, 60)
    before = img.copy()
    out = label(img, "corrected - front")
    np.testing.assert_array_equal(img, before)
    assert out.shape == img.shape and out.dtype == np.uint8
    changed = np.argwhere((out != img).any(axis=2))
    rows, cols = changed[:, 0], changed[:, 1]
    assert rows.min() >= 4 and rows.max() < 8 + 20 and cols.min() >= 6 and cols.max() < 10 + 17 * 10
    darker = out[rows, cols].astype(int).sum(1) < img[rows, cols].astype(int).sum(1)
    assert darker.mean() > 0.5  # the box
    assert out[rows, cols].min(axis=1).max() > 230  # the letters: white
    on_black = label(np.zeros((60, 200, 3), np.uint8), "corrected - front")
    assert (on_black.min(axis=2) > 200).sum() > 20  # still there on a dark photo
    np.testing.assert_array_equal(label(img, ""), img)
    assert not np.array_equal(label(img, "uncorrected - front"), out)
    low = label(img, "corrected - front", bottom=True)  # live's frame rate: the bottom left, the same box
    low_changed = np.argwhere((low != img).any(axis=2))
    assert len(low_changed) == len(changed)  # the same text and box, moved down
    assert low_changed[:, 0].max() <= img.shape[0] - 4 and low_changed[:, 0].min() >= img.shape[0] - 28
    np.testing.assert_array_equal(np.sort(low_changed[:, 1]), np.sort(changed[:, 1]))


# ---------------------------------------------------------------- render_panel

def test_panel_is_the_dressed_body_on_the_backdrop(renderer, built, look):
    """(H, W, 3) uint8; the backdrop at the corners, the kimono in the middle."""
    img = render_panel(renderer, built[0], 0, "front", look, "none")
    bg = background(W, H)
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    for r, c in ((0, 0), (0, W - 1), (H - 1, 0), (H - 1, W - 1)):
        np.testing.assert_array_equal(img[r, c], bg[r, c])
    drawn = (img != bg).any(axis=2)
    assert 0.05 < drawn.mean() < 0.6
    assert drawn[H // 3, W // 2]  # the body's middle
    side = render_panel(renderer, built[0], 0, "side", look, "none")
    assert not np.array_equal(side, img)
    with pytest.raises(ValueError, match="view must be one of front, side, orbit, got 'top'"):
        render_panel(renderer, built[0], 0, "top", look, "none")


def test_ghost_is_drawn_only_where_the_correction_acted(renderer, built, look):
    """Feedback "ghost": the raw legs laid over the corrected panel on corrected frames, only within
    the ghost's own silhouette and the key at the foot saying what they are (a pale leg out of the
    skirt with nothing to say so read as a leg out); on a frame the correction left alone, the
    panel is as with "none"."""
    cor = built[1]
    plain = render_panel(renderer, cor, 0, "side", look, "none")
    ghosted = render_panel(renderer, cor, 0, "side", look, "ghost")
    changed = (ghosted != plain).any(axis=2)
    assert changed.sum() > 20
    cam = clip_framing([cor.pose]).camera("side", cor.pose.keypoints_m[0], W, H)  # render_panel's own frame
    ghost_legs = body_layers(cor.ghost.keypoints_m[0], cor.sim.body, prefix="ghost_")[0]
    silhouette = renderer.render([ghost_legs], cam)[..., 3] > 0
    keyed = (label(plain, GHOST_KEY, bottom=True, right=True) != plain).any(axis=2)
    assert keyed.sum() > 50 and (changed & keyed).sum() == keyed.sum()  # the key is there
    assert not (changed & ~silhouette & ~keyed).any()
    untouched = replace(cor, needed=np.zeros(len(FRAMES), bool))
    np.testing.assert_array_equal(render_panel(renderer, untouched, 0, "side", look, "ghost"), plain)
    no_ghost = replace(cor, ghost=None)
    np.testing.assert_array_equal(render_panel(renderer, no_ghost, 0, "side", look, "ghost"), plain)


def test_tint_reddens_the_kimono_on_corrected_frames(renderer, built, look):
    """Feedback "tint" multiplies the kimono by #ffc8bc: red kept exactly, green and blue lowered;
    the key at the panel's foot says what the pink is (nothing did)."""
    cor = built[1]
    plain = render_panel(renderer, cor, 0, "front", look, "none").astype(int)
    tinted = render_panel(renderer, cor, 0, "front", look, "tint").astype(int)
    keyed = (label(plain.astype(np.uint8), TINT_KEY, bottom=True, right=True) != plain).any(axis=2)
    assert keyed.sum() > 50 and (tinted[keyed] != plain[keyed]).any()
    bare = plain.copy()
    tinted[keyed], bare[keyed] = 0, 0  # the key's box aside
    np.testing.assert_array_equal(tinted[..., 0], bare[..., 0])
    assert np.all(tinted[..., 1:] <= bare[..., 1:])
    lowered = (tinted[..., 1:] < bare[..., 1:]).any(axis=2)
    assert lowered.mean() > 0.05
    untouched = replace(cor, needed=np.zeros(len(FRAMES), bool))
    np.testing.assert_array_equal(render_panel(renderer, untouched, 0, "front", look, "tint"), plain)


def test_skeleton_and_floor_overlays(renderer, built, look, profile):
    """``skeleton`` draws green sticks (#20c060); ``profile`` draws K and E on the floor, below the hips."""
    v = built[1]
    plain = render_panel(renderer, v, 0, "front", look, "none").astype(int)
    sticks = render_panel(renderer, v, 0, "front", look, "none", skeleton=True).astype(int)
    green = lambda im: (im[..., 1] > im[..., 0] + 60) & (im[..., 1] > im[..., 2] + 30)
    assert not green(plain).any() and green(sticks).sum() > 10
    floor = render_panel(renderer, v, 0, "front", look, "none", profile=profile).astype(int)
    changed = np.argwhere((floor != plain).any(axis=2))
    assert len(changed) > 10 and changed[:, 0].min() > H // 2


# ---------------------------------------------------------------- render_clip

def test_clip_tiles_views_by_variants_into_an_mp4(komon, lift, look, renderer, gl_context, tmp_path):
    """Rows are views, columns variants: (2 x 96) x (2 x 120) frames, one per pose frame, at 30 fps; the
    keyframe PNG is the last frame, panel for panel what render_panel and label give; the worst leg
    outside is each variant's own simulation's."""
    vs = variants(komon, lift)
    out = tmp_path / "clip.mp4"
    keys = tmp_path / "keys"
    stats = render_clip(vs, komon, out, views=("front", "side"), size_px=(W, H),
                        keyframes=(2,), keyframe_dir=keys)
    assert isinstance(stats, ClipStats)
    assert stats.frames == 3 and stats.size_px == (2 * W, 2 * H)
    assert stats.ms_per_frame == pytest.approx(1000.0 * stats.seconds / 3)
    info = probe_video(out)
    assert (info.n_frames, info.width_px, info.height_px, info.fps, info.codec) == (3, 2 * W, 2 * H, 30.0, "h264")
    assert sorted(p.name for p in keys.iterdir()) == ["frame_00002.png"]
    key = read_image(keys / "frame_00002.png").image
    assert key.shape == (2 * H, 2 * W, 3)
    make_current(gl_context)  # render_clip made its own context current; the renderer's is the session's
    from kitsuke.render.scene import clip_framing

    framing = clip_framing([v.pose for v in vs], [v.ghost for v in vs])  # one frame for every panel
    for i, v in enumerate(vs):  # each simulation stands at the last frame
        assert v.sim.frames == 3
        for j, view in enumerate(("front", "side")):
            panel = label(render_panel(renderer, v, 2, view, look, "ghost", t_s=2 / 30, framing=framing),
                          f"{v.label} - {view}", right=view == "side" and framing.ahead_m > 0.0)
            np.testing.assert_array_equal(key[j * H:(j + 1) * H, i * W:(i + 1) * W], panel, err_msg=f"{v.label} {view}")
    last = read_video_frames(out)[-1].astype(int)
    assert np.abs(last - key).mean() < 3.0  # H.264 at CRF 18
    # the worst leg outside: each variant's simulation stepped again by hand
    for v, fresh in zip(vs, variants(komon, lift), strict=True):
        worst = max(fresh.sim.step(kp, fresh.pose.frame_time_s).leg_outside_m for kp in fresh.pose.keypoints_m)
        assert stats.leg_outside_m[v.label] == worst


def test_clip_stops_at_the_shortest_variant_and_appends_to_an_open_video(komon, lift, tmp_path):
    """Variants of 3 and 2 frames give 2; an open writer gets both clips' frames and ``out_path`` is not made."""
    raw, cor, _ = lift
    short = BodyPose(cor.keypoints_m[:2], cor.present, cor.frame_time_s)
    vs = [Variant("a", raw, ClothSimulation.build(komon, raw, **COARSE)),
          Variant("b", short, ClothSimulation.build(komon, short, **COARSE))]
    target = tmp_path / "both.mp4"
    with VideoWriter(target, 30.0, (2 * 64, 80)) as video:
        first = render_clip(vs, komon, tmp_path / "ignored.mp4", size_px=(64, 80), feedback="none", video=video)
        again = render_clip(vs, komon, tmp_path / "ignored.mp4", size_px=(64, 80), feedback="none", video=video)
        assert video.n_frames == 4
    assert first.frames == again.frames == 2 and first.size_px == (128, 80)
    assert not (tmp_path / "ignored.mp4").exists()
    assert probe_video(target).n_frames == 4


def test_bad_feedback_is_refused_before_anything(komon, built, tmp_path):
    """An unknown feedback: ValueError naming it and the choices; no video, no cloth stepped."""
    out = tmp_path / "never.mp4"
    with pytest.raises(ValueError, match=r"feedback must be one of \('ghost', 'tint', 'none'\), got 'glow'"):
        render_clip(built, komon, out, feedback="glow")
    assert FEEDBACK == ("ghost", "tint", "none")
    assert not out.exists() and all(v.sim.frames == 0 for v in built)


def test_bad_view_leaves_no_video_and_releases_the_context(komon, lift, tmp_path, monkeypatch):
    """An unknown view fails on the first frame: ValueError naming it, no MP4 left, and the OpenGL
    context render_clip made is released (a spy on the real ``headless_context`` keeps hold of it).

    Before the fix the context and the renderer were only released on success: each failed
    render leaked one, and left it current in the caller's thread.
    """
    made, real = [], clip_module.headless_context

    def spy(**kw):
        made.append(real(**kw))
        return made[-1]

    monkeypatch.setattr(clip_module, "headless_context", spy)
    out = tmp_path / "bad.mp4"
    with pytest.raises(ValueError, match="view must be one of front, side, orbit, got 'top'"):
        render_clip(variants(komon, lift), komon, out, views=("front", "top"), size_px=(64, 80))
    assert not out.exists() and not list(tmp_path.iterdir())
    assert len(made) == 1 and type(made[0].mglo).__name__ == "InvalidObject"


def test_the_video_plays_at_the_poses_own_rate(komon, lift, tmp_path):
    """render_clip wrote 30 fps whatever the poses' rate (only the CLI passed it): a 15 fps
    motion played at twice its speed."""
    raw, _, _ = lift
    slow = BodyPose(raw.keypoints_m, raw.present, 2 * raw.frame_time_s)
    for fps, want in ((None, 15.0), (24.0, 24.0)):
        out = tmp_path / f"{fps}.mp4"
        render_clip([Variant("a", slow, ClothSimulation.build(komon, slow, **COARSE))], komon, out,
                    size_px=(64, 80), feedback="none", fps=fps)
        assert probe_video(out).fps == want


def test_a_label_longer_than_its_panel_is_made_smaller_to_fit():
    """A portrait video's status ran off its panel: "calibrating: stand still, whole body in vie"."""
    text = "uncorrected - calibrating: stand still, whole body in view"
    wide, narrow = np.zeros((854, 1600, 3), np.uint8), np.zeros((854, 480, 3), np.uint8)
    cols = np.argwhere(label(narrow, text).any(axis=2))[:, 1]
    assert cols.max() < 480 - 4  # the whole line and its box inside, with the left margin's room
    rows_wide = np.argwhere(label(wide, text).any(axis=2))[:, 0]
    rows_narrow = np.argwhere(label(narrow, text).any(axis=2))[:, 0]
    assert rows_narrow.max() < rows_wide.max()  # smaller letters; a line that fits keeps its size


def test_a_label_too_long_even_at_8_px_is_broken_into_lines():
    """live's "garment too small" reason, 150 letters, ran off a 320 px frame at its smallest."""
    text = ("corrected - error: garment too small for the body: hem width 96 cm < 121 cm needed to wrap hips of "
            "92 cm (--tailor, or tailor=True from Python, cuts it to the body's height)")
    img = np.zeros((240, 320, 3), np.uint8)
    ink = np.argwhere(label(img, text).any(axis=2))
    assert ink[:, 1].max() < 320 - 4  # inside, with the left margin's room on the right
    wide_8px = np.argwhere(label(np.zeros((240, 4000, 3), np.uint8), text, size_px=8).any(axis=2))
    assert ink[:, 0].max() > wide_8px[:, 0].max() + 8  # two lines or more, below each other
    # every letter there: as much ink as the one line, at the same 8 px
    assert abs(len(ink) - len(wide_8px)) < 0.2 * len(wide_8px)


def test_a_clip_s_title_is_drawn_on_a_bar_under_its_frames(komon, lift, tmp_path):
    """The demo's video ran its two motions one after the other with nothing to say which was
    playing: each names itself under its frames and key frames, at a panel label's size, on a bar
    of its own (drawn over the panels' foot, it covered the side view's feet)."""
    from kitsuke.render.clip import caption_bar_px

    raw, _, _ = lift
    frames, stats = {}, {}
    for title in ("", "paper, figure 5"):
        vs = [Variant("a", raw, ClothSimulation.build(komon, raw, **COARSE))]
        stats[title] = render_clip(vs, komon, tmp_path / f"t{len(title)}.mp4", size_px=(96, 120), feedback="none",
                                   keyframes=(1,), keyframe_dir=tmp_path / f"k{len(title)}", title=title)
        frames[title] = read_image(tmp_path / f"k{len(title)}" / "frame_00001.png").image.astype(int)
    bar = caption_bar_px(120)
    assert bar % 2 == 0 and frames["paper, figure 5"].shape == (120 + bar, 96, 3) and frames[""].shape == (120, 96, 3)
    info = probe_video(tmp_path / "t15.mp4")
    assert stats["paper, figure 5"].size_px == (96, 120 + bar) == (info.width_px, info.height_px)
    np.testing.assert_array_equal(frames["paper, figure 5"][:120], frames[""])  # the panels untouched
    assert (frames["paper, figure 5"][120:] > 200).all(axis=2).sum() > 30  # white letters on the bar


def test_a_label_at_the_right_is_the_left_one_moved():
    """A side view looking ahead puts the head at the top left, under its panel's label."""
    img = np.zeros((120, 300, 3), np.uint8)
    left = np.argwhere(label(img, "corrected - side").any(axis=2))
    right = np.argwhere(label(img, "corrected - side", right=True).any(axis=2))
    assert len(left) == len(right) and left[:, 0].tolist() == right[:, 0].tolist()
    assert left[:, 1].min() < 20 and right[:, 1].max() > 300 - 20 and right[:, 1].min() > 150
