"""Render a whole clip, dressed: uncorrected beside corrected, in chosen views, to MP4 and PNG.

One pass per frame: both variants' cloth is stepped, every view drawn,
the ghost of the raw legs laid faintly over the corrected panel (the
restriction made visible), labels written, and the panels tiled into one
video frame.
"""

from __future__ import annotations

import contextlib
import functools
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from tqdm import tqdm

from kitsuke.cloth.garment import Garment
from kitsuke.cloth.simulation import ClothSimulation
from kitsuke.core.body_pose import KP, BodyPose
from kitsuke.render.composite import composite_over
from kitsuke.render.context import headless_context
from kitsuke.render.renderer import Renderer
from kitsuke.render.scene import (
    DEBUG_KEY,
    Framing,
    Look,
    body_layers,
    clip_framing,
    floor_debug_layers,
    kimono_layers,
    skeleton_layer,
)
from kitsuke.sink.video import VideoWriter, write_png

if TYPE_CHECKING:
    from kitsuke.correction.profile import ConstraintProfile

GHOST_ALPHA = 0.35
FEEDBACK = ("ghost", "tint", "none")


@dataclass
class Variant:
    """One version of the motion to show (raw or corrected) and its cloth."""

    label: str
    pose: BodyPose
    sim: ClothSimulation
    needed: np.ndarray | None = None  # (F,) frames the correction changed
    ghost: BodyPose | None = None  # the raw motion, drawn faintly over this one


@dataclass
class ClipStats:
    """What a render produced and how long it took.

    Attributes
    ----------
    frames, size_px
        Video frames written; each frame's (W, H), pixels.
    seconds, ms_per_frame
        Wall-clock time of the whole render (cloth, drawing, encoding), seconds, and per frame.
    leg_outside_m
        By variant label: the deepest leg point outside that variant's kimono over the clip, metres.
    """

    frames: int
    size_px: tuple[int, int]
    seconds: float
    ms_per_frame: float
    leg_outside_m: dict[str, float] = field(default_factory=dict)


def background(width_px: int, height_px: int) -> np.ndarray:
    """(H, W, 3) a studio backdrop: light wall, a darker floor from 62 % down."""
    y = np.linspace(0.0, 1.0, height_px)[:, None, None]
    wall = np.array([232, 228, 220]) - 30 * y
    floor = np.array([176, 168, 156]) - 40 * (y - 0.62)
    img = np.where(y < 0.62, wall, floor)
    return np.broadcast_to(img, (height_px, width_px, 3)).astype(np.uint8).copy()


@functools.lru_cache(maxsize=64)
def _label_mask(text: str, size_px: int) -> tuple[np.ndarray, int, int]:
    """(h, w) float coverage of ``text`` in Pillow's default font with its box's padding, and
    where the box's top left goes. Cached: the same few labels on every frame of a clip."""
    from PIL import Image, ImageDraw, ImageFont

    font = ImageFont.load_default(size=size_px)
    box = ImageDraw.Draw(Image.new("L", (1, 1))).textbbox((10, 8), text, font=font)
    left, top, right, bottom = (int(v) for v in box)  # whole pixels already: Pillow's stub says float
    pad = max(3, (bottom - top) // 4)
    x0, y0 = max(0, left - pad), max(0, top - pad)
    mask = Image.new("L", (right + pad - x0, bottom + pad - y0), 0)
    ImageDraw.Draw(mask).text((10 - x0, 8 - y0), text, font=font, fill=255)
    coverage = np.asarray(mask, dtype=np.float32) / 255.0
    coverage.setflags(write=False)
    return coverage, x0, y0


def _wrapped(text: str, size_px: int, room_px: int) -> str:
    """``text`` broken at spaces into lines each no wider than ``room_px`` at ``size_px``
    where its words allow (a word wider than the room stands alone on its line)."""
    lines: list[str] = []
    for word in text.split():
        joined = f"{lines[-1]} {word}" if lines else word
        if lines and _label_mask(joined, size_px)[0].shape[1] <= room_px:
            lines[-1] = joined
        else:
            lines.append(word)
    return "\n".join(lines)


def label(img: np.ndarray, text: str, bottom: bool = False, size_px: int | None = None,
          right: bool = False) -> np.ndarray:
    """Write ``text`` at the top left of ``img`` (H, W, 3) uint8 (``bottom``: the bottom left):
    white on a 60 % black box, so that it reads on a photo's dark crowd as on the light studio
    background; the letters a 32nd of the panel's height (at least 11 px), smaller where the
    line would run off the panel's right edge (a portrait video's "calibrating: stand still,
    whole body in vie"), down to 8 px, and past that broken into lines at spaces; ``size_px``
    sets the letters' height instead (a title under a grid of panels, as large as a panel's
    label); ``right``: at the right instead (a side view looking ahead puts the head top
    left). Returns a copy."""
    out = np.array(img, dtype=np.uint8, copy=True)
    if not text:
        return out
    size = max(11, out.shape[0] // 32) if size_px is None else int(size_px)
    coverage, x0, y0 = _label_mask(text, size)
    room = out.shape[1] - 2 * x0
    while coverage.shape[1] > room and size > 8:
        size = max(8, min(size - 1, int(size * room / coverage.shape[1])))
        coverage, x0, y0 = _label_mask(text, size)
    if coverage.shape[1] > room:  # too long even at 8 px (a garment too small, said in 150 letters): lines
        text = _wrapped(text, size, room)
        coverage, x0, y0 = _label_mask(text, size)
    if bottom:  # as far from the bottom edge as the top label is from the top one
        y0 = max(0, out.shape[0] - coverage.shape[0] - y0)
    if right:  # as far from the right edge as a left label is from the left one
        x0 = max(0, out.shape[1] - coverage.shape[1] - x0)
    h = min(coverage.shape[0], out.shape[0] - y0)
    w = min(coverage.shape[1], out.shape[1] - x0)
    if h <= 0 or w <= 0:
        return out
    a = coverage[:h, :w, None]
    region = out[y0:y0 + h, x0:x0 + w].astype(np.float32) * 0.4
    out[y0:y0 + h, x0:x0 + w] = (region * (1.0 - a) + 255.0 * a).round().astype(np.uint8)
    return out


def _blend(base: np.ndarray, layer_rgba: np.ndarray, alpha: float) -> None:
    m = layer_rgba[:, :, 3] > 0
    base[m] = ((1 - alpha) * base[m] + alpha * layer_rgba[m, :3]).astype(np.uint8)


GHOST_KEY = "pale: the raw leg"  # at the foot of a panel where the ghost is drawn
TINT_KEY = "pink: the kimono restricting the legs"  # where the tint is
CAPTION_RGB = (32, 32, 32)  # the bar under a titled clip's frames


def _caption_letters_px(panel_height_px: int) -> int:
    """A caption's letter height, pixels: a panel label's, a 32nd of the panel's height."""
    return max(11, panel_height_px // 32)


def caption_bar_px(panel_height_px: int) -> int:
    """Height of the bar ``render_clip`` puts under each frame of a titled clip, pixels (even, for
    H.264): a panel label's letters (a 32nd of the panel's height) with their box and margins."""
    coverage, _, y0 = _label_mask("Agjpqy", _caption_letters_px(panel_height_px))  # ascenders and descenders
    return 2 * -(-(coverage.shape[0] + 2 * y0) // 2)


def tiled_size_px(panel_px: tuple[int, int], n_variants: int, n_views: int, titled: bool = False) -> tuple[int, int]:
    """(W, H) of ``render_clip``'s frames, pixels: a column per variant and a row per view of
    ``panel_px`` (W, H) panels, and the caption bar under them when ``titled``."""
    w, h = panel_px
    return w * n_variants, h * n_views + (caption_bar_px(h) if titled else 0)


def caption_bar(text: str, width_px: int, panel_height_px: int) -> np.ndarray:
    """(``caption_bar_px``, width_px, 3) uint8: ``text`` on a dark bar, at a panel label's size."""
    bar = np.empty((caption_bar_px(panel_height_px), width_px, 3), np.uint8)
    bar[:] = CAPTION_RGB
    return label(bar, text, size_px=_caption_letters_px(panel_height_px))


def render_panel(
    renderer: Renderer, variant: Variant, f: int, view: str, look: Look, feedback: str,
    profile: ConstraintProfile | None = None, t_s: float = 0.0, skeleton: bool = False,
    framing: Framing | None = None,
) -> np.ndarray:
    """(H, W, 3) one variant, one frame (its cloth as stepped last), one view.

    ``framing``: the camera's frame (``scene.clip_framing``), the same for every panel of a clip
    so that uncorrected and corrected share one frame; default: this variant's own body's over
    its whole clip, the ghost left out so that a panel with and without it share the frame
    (worked out on each call: pass one where many frames are drawn).
    """
    kp = variant.pose.keypoints_m[f]
    if framing is None:
        framing = clip_framing([variant.pose])
    cam = framing.camera(view, kp, renderer.width_px, renderer.height_px, t_s)
    corrected_now = variant.needed is not None and bool(variant.needed[f])
    layers = kimono_layers(variant.sim.positions_m, variant.sim.mesh, look, kp, variant.sim.body)
    keys = []  # what the panel's foot says of what is drawn on it
    if feedback == "tint" and corrected_now:
        keys.append(TINT_KEY)
        from dataclasses import replace

        layers[0] = replace(layers[0], material=replace(layers[0].material, tint="#ffc8bc"))
    layers += body_layers(kp, variant.sim.body)
    if profile is not None:
        layers += floor_debug_layers(kp, profile, framing.floor_m + 0.004)
    img = background(renderer.width_px, renderer.height_px)
    composite_over(img, renderer.render(layers, cam), out=img)
    if feedback == "ghost" and variant.ghost is not None and corrected_now:
        # the raw legs on the corrected body's pelvis: raised with it by the floor lift
        raw = variant.ghost.keypoints_m[f] + [0.0, kp[KP["pelvis"], 1] - variant.ghost.keypoints_m[f][KP["pelvis"], 1], 0.0]
        ghost = body_layers(raw, variant.sim.body, prefix="ghost_")[0]
        _blend(img, renderer.render([ghost], cam), GHOST_ALPHA)
        keys.append(GHOST_KEY)  # a raw leg out of the skirt, nothing on the frame to say so, read as a leg out
    if skeleton:
        _blend(img, renderer.render([skeleton_layer(kp)], cam), 1.0)
    if profile is not None:  # the floor drawing's key, and the others on its line: two at the foot overlapped
        img = label(img, "; ".join([DEBUG_KEY, *keys]), bottom=True)
    elif keys:  # at the floor's corner: the panel's name is at the top, over the head's side
        img = label(img, "; ".join(keys), bottom=True, right=True)
    return img


def render_clip(
    variants: list[Variant],
    garment: Garment,
    out_path: str | Path,
    views: tuple[str, ...] = ("front",),
    size_px: tuple[int, int] = (480, 640),
    pattern: str | None = None,
    feedback: str = "ghost",
    debug_profile: ConstraintProfile | None = None,
    fps: float | None = None,
    keyframes: tuple[int, ...] = (),
    keyframe_dir: str | Path | None = None,
    progress: bool = False,
    video: VideoWriter | None = None,
    skeleton: bool = False,
    title: str = "",
) -> ClipStats:
    """Step every variant's cloth through its pose and write the tiled video.

    Rows are views, columns variants; each panel ``size_px`` (W, H). The
    MP4 is written to a temporary name and renamed when complete; pass an
    open ``video`` (then ``out_path`` is ignored, and the video's own rate holds) to append
    several clips, each with its ``title`` on a bar under every frame (and key frame),
    ``caption_bar_px`` high. One video frame is written per pose frame, at ``fps`` frames per
    second (None: the poses' own rate, 1 / ``frame_time_s``, so that the video plays at the
    motion's speed), which also clocks the orbit view's turn.
    """
    if feedback not in FEEDBACK:
        raise ValueError(f"feedback must be one of {FEEDBACK}, got {feedback!r}")
    w, h = size_px
    look = Look.of(garment, pattern)
    ctx = headless_context()
    try:
        renderer = Renderer(ctx, w, h)
    except BaseException:  # the context too (the try below releases both)
        ctx.release()
        raise
    n = min(v.pose.n_frames for v in variants)
    # one camera frame for every panel, round the ghosts where they are drawn
    framing = clip_framing([v.pose for v in variants], [v.ghost if feedback == "ghost" else None for v in variants])
    worst = {v.label: 0.0 for v in variants}
    t0 = time.perf_counter()
    size = tiled_size_px(size_px, len(variants), len(views), bool(title))
    rate = 1.0 / variants[0].pose.frame_time_s if fps is None else fps  # also the orbit camera's clock
    try:  # released on an error too: a failed render leaks no context
        with (VideoWriter(out_path, rate, size) if video is None else contextlib.nullcontext(video)) as writer:
            for f in tqdm(range(n), desc="kitsuke render", unit="frame", disable=None if progress else True, leave=False):
                rows = []
                for v in variants:
                    d = v.sim.step_frame(v.pose, f, v.pose.frame_time_s)
                    worst[v.label] = max(worst[v.label], d.leg_outside_m)
                for view in views:
                    panels = [label(render_panel(renderer, v, f, view, look, feedback, debug_profile, f / rate, skeleton,
                                                 framing),
                                    f"{v.label} - {view}", right=view == "side" and framing.ahead_m > 0.0)
                              for v in variants]
                    rows.append(np.concatenate(panels, axis=1))
                frame = np.concatenate(rows, axis=0)
                if title:  # which clip is playing, where several run in one video; under the panels, not
                    # over them: at their foot it covered the side view's feet
                    frame = np.concatenate([frame, caption_bar(title, frame.shape[1], h)], axis=0)
                writer.write(frame)
                if keyframe_dir is not None and f in keyframes:
                    write_png(Path(keyframe_dir) / f"frame_{f:05d}.png", frame)
    finally:
        renderer.release()
        ctx.release()
    seconds = time.perf_counter() - t0
    return ClipStats(n, size, seconds, 1000.0 * seconds / max(n, 1), worst)
