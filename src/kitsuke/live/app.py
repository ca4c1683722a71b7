"""The three try-on commands: a photo, a video file, the live mirror.

Each wires the same two stages (``threads.run_pipeline``): the pose
(MediaPipe) on a worker thread; on the calling thread, which owns the
OpenGL context, the correction, cloth, render, erase and composite
(``pipeline.TryOn``) and the sink (PNG, MP4, the window). Three stages
(the correction and cloth on a thread of their own, ``TryOn.step`` |
``TryOn.draw``) gave no more throughput and more latency on 2 cores
(``bench_live``: 28.9 against 30.9 fps, live latency median 64 against
53 ms; README, "Live try-on"): three threads contend for two cores.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm import tqdm

from kitsuke.cloth.garment import PATTERNS as GARMENT_PATTERNS
from kitsuke.cloth.garment import PRESETS, load_garment
from kitsuke.correction.profile import profile_for
from kitsuke.errors import KitsukeInputError
from kitsuke.live.pipeline import Stepped, TryOn, TryOnFrame, legs_in_view, turned_in_picture
from kitsuke.live.threads import RunStats, run_pipeline
from kitsuke.pose.mediapipe_pose import PoseEstimator, PoseObservation
from kitsuke.render.clip import label
from kitsuke.signals import handling
from kitsuke.sink.video import (
    IMAGE_SUFFIXES,
    VideoWriter,
    check_image_suffix,
    check_video_suffix,
    write_image,
    write_png,
)

if TYPE_CHECKING:
    import moderngl

    from kitsuke.source.frames import Frame

GARMENTS = PRESETS  # what the g key cycles through
PATTERNS = (None, *GARMENT_PATTERNS)  # what the p key cycles through; None: the garment's own
STATUS_TEXT = {
    "calibrating": "calibrating: stand still, whole body in view",
    "no person": "no person in view",
    "legs not in view": "the legs are not in view: the whole body must be in the picture",
    "not upright": "the person is not upright in the picture (upside down or on their side)",
}


#: A photo's leg further than this outside its kimono is named on the picture, metres (the paper's 1 cm).
LEG_OUT_SHOWN_M = 0.01

#: Vertical fields of view a camera can have, degrees: a long lens to a wide one.
FOV_RANGE_DEG = (10.0, 150.0)


@dataclass
class TryOnOptions:
    """What the user chose for a run (the CLI's flags).

    Attributes
    ----------
    garment, pattern, body
        The kimono, its pattern (None: the garment's own), the body preset.
    compare
        Uncorrected beside corrected.
    mirror
        Flip left-right (the live default).
    fov_y_deg
        The camera's vertical field of view, degrees (``FOV_RANGE_DEG``).
    debug
        Skeletons drawn over the frame.
    erase_raw
        Erase the raw legs the correction moved.
    profile
        The constraint profile: a JSON file or a shipped one's name (None: the one shipped for
        this garment and body, ``furisode-M``, where there is one, else komon M).
    tailor
        Cut the garment to the person's height (``garment.tailored``) instead of refusing a
        person it is too small for.
    """

    garment: str = "komon"
    pattern: str | None = None
    body: str = "M"
    compare: bool = False
    mirror: bool = False
    fov_y_deg: float = 55.0
    debug: bool = False
    erase_raw: bool = True
    profile: str | None = None
    tailor: bool = False

    def __post_init__(self) -> None:
        lo, hi = FOV_RANGE_DEG
        if not lo <= self.fov_y_deg <= hi:  # NaN fails too
            raise KitsukeInputError(f"--fov-deg {self.fov_y_deg:g}", f"the field of view must be {lo:g}-{hi:g} degrees")


class Dresser:
    """Stage B for one or two variants (corrected; raw beside it when comparing)."""

    def __init__(self, options: TryOnOptions, static: bool = False, ctx: moderngl.Context | None = None,
                 status_text: bool = True) -> None:
        # the profile first: a bad one raised after the headless context was made, which leaked
        garment = load_garment(options.garment)  # read once, for the profile and both variants
        profile = profile_for(garment, options.body, options.profile)
        self._own_ctx: moderngl.Context | None = None
        if ctx is None:
            from kitsuke.render.context import headless_context

            ctx = self._own_ctx = headless_context()
        common: dict[str, Any] = {"garment": garment, "pattern": options.pattern, "body": options.body,
                                  "fov_y_deg": options.fov_y_deg, "mirror": options.mirror, "static": static,
                                  "debug": options.debug, "ctx": ctx, "profile": profile, "tailor": options.tailor}
        self.raw: TryOn | None = None
        try:
            self.corrected = TryOn(correct=True, erase_raw=options.erase_raw, **common)
        except BaseException:
            self._release_context()
            raise
        try:
            self.raw = TryOn(correct=False, erase_raw=False, **common) if options.compare else None
        except BaseException:
            self.close()
            raise
        self.last: TryOnFrame | None = None
        self.statuses: dict[str, int] = {}  # frames drawn, by the corrected panel's status (video's and live's summary)
        self.status_text = status_text  # a frame not dressed says why in its picture (the mirror's)

    def calibrate(self, observations: list[PoseObservation], width_px: int, height_px: int,
                  min_frames: int | None = None) -> bool:
        """Every pipeline calibrated ahead of the stream (``TryOn.calibrate``); False if any was not."""
        done = [t.calibrate(observations, width_px, height_px, min_frames) for t in self.tryons()]  # each tried
        return all(done)

    def __call__(self, image: np.ndarray, t_s: float, obs: PoseObservation | None) -> np.ndarray:
        """(H', W', 3) the dressed frame, labelled; uncorrected | corrected when comparing.

        Each panel is cropped to even width and height (H.264 yuv420p).
        """
        return self.draw(self.step(image, t_s, obs))

    def step(self, image: np.ndarray, t_s: float, obs: PoseObservation | None) -> list[Stepped]:
        """The first half for every variant (correction, cloth): any thread."""
        return [t.step(image, t_s, obs) for t in self.tryons()]

    def draw(self, stepped: list[Stepped]) -> np.ndarray:
        """The second half (render, erase, composite), tiled: the OpenGL context's thread."""
        frames = [t.draw(s) for t, s in zip(self.tryons(), stepped)]
        self.last = frames[0]
        self.statuses[frames[0].status] = self.statuses.get(frames[0].status, 0) + 1
        if self.raw is None:
            return _even(_labelled(frames[0], "", self.status_text))
        self.last = replace(frames[0], uncorrected_legs_outside_m=frames[1].legs_outside_m)
        name = "corrected" if self.corrected.correct else "correction off"
        panels = [_labelled(frames[1], "uncorrected", self.status_text), _labelled(frames[0], name, self.status_text)]
        return np.concatenate([_even(p) for p in panels], axis=1)

    def size_px(self, width_px: int, height_px: int) -> tuple[int, int]:
        """(W, H) of the frames ``__call__`` returns for input frames of that size."""
        return (len(self.tryons()) * (width_px - width_px % 2), height_px - height_px % 2)

    def tryons(self) -> list[TryOn]:
        """The pipelines in use: corrected, and raw when comparing."""
        return [t for t in (self.corrected, self.raw) if t is not None]

    def close(self) -> None:
        """Release every pipeline and the headless context this made."""
        for t in self.tryons():
            t.close()
        self._release_context()

    def _release_context(self) -> None:
        if self._own_ctx is not None:
            self._own_ctx.release()
            self._own_ctx = None


def _labelled(frame: TryOnFrame, name: str, status_text: bool = True) -> np.ndarray:
    text = STATUS_TEXT.get(frame.status, frame.status if frame.status != "dressed" else "") if status_text else ""
    # a photo's legs out of its kimono (measured for photos only: NaN in a stream), as the command prints
    # them: a "corrected" panel with a bare leg below the skirt and nothing said read as a failure
    out = ", ".join(f"{side} leg {v * 100:.0f} cm out" for side, v in zip(("left", "right"), frame.legs_outside_m)
                    if v > LEG_OUT_SHOWN_M)
    text = " - ".join(t for t in (name, text, out) if t)
    return label(frame.image, text) if text else frame.image


def _even(image: np.ndarray) -> np.ndarray:
    """Crop to even width and height (H.264 yuv420p)."""
    h, w = image.shape[:2]
    return image[: h - h % 2, : w - w % 2]


#: A picture this many times as wide as it is tall is named as the likely reason where no person
#: is found: messi5 pasted into 2192x342 (the person the full height) was not. (A tall picture's
#: padding does not shrink a person standing along it.)
WIDE_PICTURE = 2.0


def dress_image(path: str | Path, out: str | Path, options: TryOnOptions) -> TryOnFrame:
    """Dress the person in photo ``path``; write ``out`` (PNG, or JPEG by its suffix). Returns the corrected frame.

    Raises
    ------
    KitsukeInputError
        Unreadable image, or no person found in it.
    """
    from kitsuke.source.frames import read_image

    check_image_suffix(out)
    _check_options(options)
    if Path(path).suffix.lower() in VIDEO_SUFFIXES:  # read whole as an image stack first, then refused
        raise KitsukeInputError(str(path), "is a video, not a photo; `kitsuke video` dresses a video")
    frame = read_image(path)
    with PoseEstimator(static_image=True) as est:
        obs = est.estimate(frame.image)
    if obs is None:
        h, w = frame.image.shape[:2]
        why = ""
        if w > WIDE_PICTURE * h:  # a standing person the strip's height, shrunk in the model's square
            why = (f" ({w}x{h}: the pose model sees it padded to {w}x{w}, where a person at most "
                   f"{h} px tall is small; crop the picture nearer the person)")
        raise KitsukeInputError(str(path), "no person found in the image" + why)
    turned = turned_in_picture(obs)
    if turned is not None:  # it was dressed as found, the kimono across the body, exit 0
        raise KitsukeInputError(str(path), f"the person is {turned}; turn the picture upright first")
    dresser = Dresser(options, static=True)
    try:
        image = dresser(frame.image, 0.0, obs)
        result = dresser.last
    finally:
        dresser.close()
    if result is None:
        raise RuntimeError("the dresser drew a frame and kept none")
    if result.status != "dressed":
        raise KitsukeInputError(str(path), f"could not dress the person ({STATUS_TEXT.get(result.status, result.status)})")
    write_image(out, image)
    return result


def _check_options(options: TryOnOptions) -> None:
    """Load the garment, pattern and body once, so that a bad one is one line before anything opens
    (an unknown body read "photo.png: could not dress the person (error: unknown body preset)")."""
    from kitsuke.cloth.body import body_measures
    from kitsuke.render.scene import Look

    Look.of(load_garment(options.garment), options.pattern)
    body_measures(options.body)


def photo_not_video(path: str | Path) -> str | None:
    """What is wrong with a photo given where a video goes (``video``, ``live --camera``), by its
    name or its first bytes (a photo named .mp4); None for anything else. Read as a clip, a photo
    was one frame, calibrating."""
    from kitsuke.source.frames import kind_by_content

    if Path(path).suffix.lower() in IMAGE_SUFFIXES:
        return "is a photo, not a video; `kitsuke image` dresses a photo"
    if kind_by_content(path) == "photo":
        return "is a photo (by its content), not a video; `kitsuke image` dresses a photo"
    return None


def dress_video(
    path: str | Path, out: str | Path, options: TryOnOptions, progress: bool = True, partial: bool = False,
) -> RunStats:
    """Dress every frame of video ``path`` into MP4 ``out`` (one output frame per input frame).

    The MP4 appears only when complete; on any error nothing is left behind.
    ``partial``: a video that ends early (truncated, a frame that does not
    decode) gives the MP4 of the frames before it, and ``RunStats.stop_reason``
    says why, instead of an error.

    Raises
    ------
    KitsukeInputError
        An unreadable video, one that ends early (unless ``partial``), or one
        with no person in view on any frame.
    """
    from kitsuke.source.frames import VideoFileSource

    _check_options(options)
    check_video_suffix(out)  # before the source, the estimator and the read-ahead open
    photo = photo_not_video(path)
    if photo is not None:  # read as a clip of one frame
        raise KitsukeInputError(str(path), photo)
    with contextlib.ExitStack() as stack:
        source = stack.enter_context(VideoFileSource(path))
        est = stack.enter_context(PoseEstimator(static_image=False))
        dresser = Dresser(options, status_text=False)  # a file's frames undressed say nothing (counted instead)
        stack.callback(dresser.close)
        ahead, whole = _read_ahead(path, dresser.corrected.calibration_frames)
        dresser.calibrate(ahead, *source.size_px, min_frames=1 if whole else None)
        del ahead
        bar = stack.enter_context(tqdm(total=source.n_frames or None, desc="kitsuke video", unit="frame",
                                       disable=None if progress else True, leave=False))
        fps = source.fps if source.fps > 0 else 30.0  # as the source paces an unknown rate
        writer = stack.enter_context(VideoWriter(out, fps, dresser.size_px(*source.size_px),
                                                 audio_from=path if source.has_audio else None))

        def stage_b(frame: Frame, obs: PoseObservation | None) -> None:
            writer.write(dresser(frame.image, frame.t_s, obs))
            bar.update()

        stats = run_pipeline(source, lambda f: est.estimate(f.image), stage_b, drop=False)
        stats.statuses = statuses = dict(dresser.statuses)  # "no person": no observation
        if source.ended_early and not partial:  # raised inside the writer: no MP4 is left
            raise KitsukeInputError(str(path), f"{source.stop_reason}; nothing written "
                                               f"(--partial keeps the {stats.frames_out} frames before it)")
        if stats.frames_out and statuses.get("no person", 0) == stats.frames_out:
            raise KitsukeInputError(str(path), f"no person in view in any of its {stats.frames_out} frames")
        if stats.frames_out and not statuses.get("dressed"):  # as dress_image refuses a photo it cannot dress
            frames = "its one frame" if stats.frames_out == 1 else f"any of its {stats.frames_out} frames"
            raise KitsukeInputError(str(path), f"could not dress the person on {frames} ({not_dressed(statuses)}); "
                                               "nothing written")
        return stats


#: Files ``image`` refuses by name as videos (imageio reads them whole, as a stack of frames).
VIDEO_SUFFIXES = (".mp4", ".m4v", ".mov", ".mkv", ".webm", ".avi", ".wmv", ".flv", ".mpg", ".mpeg", ".ts")

#: How far into a video file its first frames are read ahead for the calibration, seconds.
READ_AHEAD_S = 3.0


def _read_ahead(path: str | Path, n: int) -> tuple[list[PoseObservation], bool]:
    """The first ``n`` frames of video ``path`` whose person shows the legs (within its first
    ``READ_AHEAD_S``), as MediaPipe sees them, and whether the whole video was read: the
    calibration is done before the first frame is dressed, where the mirror spends its first
    half second calibrating (written into the video as frames undressed, and labelled)."""
    from kitsuke.source.frames import VideoFileSource

    found: list[PoseObservation] = []
    # no person masks (8 MB a frame at 1080p, kept through the encode) and no frame count
    with VideoFileSource(path, count=False) as source, PoseEstimator(static_image=False, segmentation=False) as est:
        for frame in source:
            if frame.t_s > READ_AHEAD_S:
                return found, False
            obs = est.estimate(frame.image)
            if obs is not None and legs_in_view(obs) and turned_in_picture(obs) is None:
                found.append(obs)
                if len(found) >= n:
                    return found, False
    return found, not source.ended_early


def not_dressed(statuses: dict[str, int]) -> str:
    """``no person in view: 12 frames, calibrating: 3 frames``: the frames not dressed, by why."""
    return ", ".join(f"{STATUS_TEXT.get(k, k)}: {v} frame{'s' if v != 1 else ''}"
                     for k, v in sorted(statuses.items(), key=lambda kv: -kv[1]) if k != "dressed")


class _CaptureTimeRecording:
    """One video frame per captured frame: over frames dropped between two shown, the one
    shown before is held (the new one repeated there ran up to 4 frames ahead of its capture)."""

    def __init__(self, writer: VideoWriter) -> None:
        self.writer = writer
        self.last_index = -1
        self.held: np.ndarray | None = None

    def add(self, index: int, image: np.ndarray) -> None:
        """Write ``image``, captured as frame ``index``, after the frames dropped since the last."""
        fill = self.held if self.held is not None else image  # before the first: the first
        for _ in range(index - self.last_index - 1):
            self.writer.write(fill)
        self.writer.write(image)
        self.held = image.copy()  # a frame's image may be a buffer the next one reuses
        self.last_index = index


def run_live(camera: int | str, options: TryOnOptions, fullscreen: bool = False, show_stats: bool = False,
             record: str | Path | None = None, screenshot_dir: str | Path = ".", max_frames: int | None = None,
             visible: bool = True, keys: list[str] | None = None) -> RunStats:
    """The mirror: camera -> dressed frames in a window, until the user quits or the camera stops.

    Keys: ``q``/Escape quit, ``c`` correction on/off, ``g`` next garment,
    ``p`` next pattern, ``d`` debug skeletons, ``f`` frame rate and latency,
    ``m`` mirror, ``r`` calibrate again, ``s`` screenshot. Stepping out of
    view for a moment gives the background plate (the frames with nobody in them).
    Ctrl-C stops as ``q`` does. ``record``: the MP4 keeps capture time (a
    dropped frame repeats the one before), and is complete however the run ends.

    Raises
    ------
    KitsukeInputError
        No camera, no display, a bad garment or pattern, or a camera that
        opened but delivered no frame.
    """
    from kitsuke.render.window import MirrorWindow
    from kitsuke.source.frames import CameraSource, VideoFileSource

    _check_options(options)
    if record:
        check_video_suffix(record)  # before the camera, the estimator and the window open
    stop = threading.Event()
    with contextlib.ExitStack() as stack:
        source: VideoFileSource | CameraSource
        if isinstance(camera, str) and Path(camera).is_file():
            # a file stands in for a camera as one delivers: at its own rate, the pipeline taking the
            # newest frame (read as fast as it was taken, frames waited in the reader's queue: 348 ms)
            source = stack.enter_context(VideoFileSource(camera, realtime=True))
        else:
            source = stack.enter_context(CameraSource(camera))
        w, h = source.size_px
        est = stack.enter_context(PoseEstimator(static_image=False))
        win = stack.enter_context(MirrorWindow((2 if options.compare else 1) * w, h, "kitsuke",
                                               fullscreen=fullscreen, visible=visible))
        for key in keys or []:
            win.press(key)
        dresser = Dresser(options, ctx=win.context)
        stack.callback(dresser.close)
        state = LiveState(garment=GARMENTS.index(options.garment) if options.garment in GARMENTS else -1,
                          stats=show_stats, screenshot_dir=Path(screenshot_dir))
        times: deque[float] = deque(maxlen=30)  # the last second's display times, for the fps overlay
        writer = None
        if record:
            writer = stack.enter_context(VideoWriter(record, source.fps or 30.0, dresser.size_px(w, h)))
        recording = _CaptureTimeRecording(writer) if writer is not None else None

        def stage_b(frame: Frame, obs: PoseObservation | None) -> bool:
            image = dresser(frame.image, frame.t_s, obs)
            now = time.perf_counter()
            times.append(now)
            if state.stats and len(times) > 1:
                fps = (len(times) - 1) / max(times[-1] - times[0], 1e-6)
                image = _stats_overlay(image, fps, 1000.0 * (now - frame.captured_s))
            if recording is not None:
                recording.add(frame.index, image)
            win.show(image)
            state.frames += 1
            for key in win.keys_pressed():
                if key in ("q", "escape"):
                    return False
                _on_key(key, dresser, state, image)
            if max_frames is not None and state.frames >= max_frames:
                return False
            return win.is_open() and not stop.is_set()

        with _interrupt_sets(stop):
            stats = run_pipeline(source, lambda f: est.estimate(f.image), stage_b, drop=True, stop=stop)
        stats.statuses = dict(dresser.statuses)  # said after the run, as video's
        if stats.frames_out == 0:
            raise KitsukeInputError(f"camera {camera}", stats.stop_reason or "no frame arrived")
        return stats


@contextlib.contextmanager
def _interrupt_sets(stop: threading.Event) -> Iterator[None]:
    """Ctrl-C and SIGTERM (``docker stop``, systemd) set ``stop`` instead of raising: a clean
    end, the recording finished."""
    with handling(lambda *_: stop.set()):
        yield


@dataclass
class LiveState:
    """What the live keys change besides the try-on itself.

    Attributes
    ----------
    garment, pattern
        Indices into ``GARMENTS`` (-1: a garment file) and ``PATTERNS``.
    stats
        Frame rate and latency drawn on the frame.
    frames, shots
        Frames shown, screenshots taken.
    screenshot_dir
        Where ``s`` writes.
    """

    garment: int = 0
    pattern: int = 0
    stats: bool = False
    frames: int = 0
    shots: int = 0
    screenshot_dir: Path = Path(".")


def _stats_overlay(image: np.ndarray, fps: float, latency_ms: float) -> np.ndarray:
    """The frame rate and latency at the bottom left, as the panels' labels are drawn (bare yellow
    10 px text was barely legible on a white shirt, and as small on a 1280-pixel frame)."""
    return label(image, f"{fps:.1f} fps  {latency_ms:.0f} ms", bottom=True)


def _on_key(key: str, dresser: Dresser, state: LiveState, image: np.ndarray) -> None:
    """Apply one live key (see ``run_live``)."""
    if key == "c":
        dresser.corrected.set_correct(not dresser.corrected.correct)
    elif key == "g":
        state.garment = (state.garment + 1) % len(GARMENTS)
        state.pattern = 0  # the new garment's own pattern
        for t in dresser.tryons():
            t.set_garment(GARMENTS[state.garment])
    elif key == "p":
        state.pattern = (state.pattern + 1) % len(PATTERNS)
        for t in dresser.tryons():
            t.set_pattern(PATTERNS[state.pattern])
    elif key == "d":
        for t in dresser.tryons():
            t.debug = not t.debug
    elif key == "f":
        state.stats = not state.stats
    elif key == "m":
        for t in dresser.tryons():
            t.mirror = not t.mirror
    elif key == "r":
        for t in dresser.tryons():
            t.reset()
    elif key == "s":
        state.shots += 1
        path = state.screenshot_dir / f"kitsuke_{time.strftime('%Y%m%d_%H%M%S')}_{state.shots}.png"
        try:
            write_png(path, image)
        except KitsukeInputError as exc:  # a screenshot folder that cannot be written ends nothing
            print(f"kitsuke: screenshot not written: {exc}", file=sys.stderr)
        except OSError as exc:  # the disk filled while writing
            print(f"kitsuke: screenshot not written: {path}: {exc.strerror or exc}", file=sys.stderr)
