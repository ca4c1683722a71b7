"""Image sources for the live pipeline: a photograph, a video file, a camera.

Every source yields :class:`Frame` objects: an (H, W, 3) uint8 RGB image
(row 0 = top) with its frame number, presentation time and the
``time.perf_counter()`` instant it was read, where latency measurements start.

Video files are decoded by imageio-ffmpeg's ffmpeg; cameras go through
``cv2.VideoCapture`` on a reader thread of their own, so that a driver that
stops answering cannot hang the caller (each wait for a frame has a timeout).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import queue
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from types import TracebackType
from typing import Self

import numpy as np

from kitsuke import mp4
from kitsuke.core.timing import rate_meant
from kitsuke.errors import KitsukeInputError, first_line, image_read_error, video_read_error
from kitsuke.source.picture import read_picture


def _cv2():
    """OpenCV, with its own logging off: a missing camera is reported in one line of ours,
    not beside V4L2 and Orbbec-probe warnings (the obsensor backend is skipped too), nor
    beside FFmpeg's own lines on a file that is not a video ("moov atom not found")."""
    os.environ.setdefault("OPENCV_VIDEOIO_PRIORITY_OBSENSOR", "0")  # read when videoio starts
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET; read when FFmpeg is first used
    import cv2

    cv2.setLogLevel(0)  # 0: silent
    return cv2


class _ClosedOnExit:
    """``with source:`` closes it."""

    def close(self) -> None:  # pragma: no cover - each source has its own
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


@dataclass(frozen=True)
class Frame:
    """One image from a source.

    Attributes
    ----------
    image
        (H, W, 3) uint8 RGB, row 0 = top; the frame's own (writable) array.
    index
        0-based frame number in its source (a camera's dropped frames leave gaps).
    t_s
        Presentation time from the source start, seconds.
    captured_s
        ``time.perf_counter()`` when the frame was read, seconds.
    """

    image: np.ndarray
    index: int
    t_s: float
    captured_s: float


def _to_rgb(image: np.ndarray) -> np.ndarray:
    """(H, W), (H, W, 1), (H, W, 3) or (H, W, 4) uint8 -> (H, W, 3) uint8 RGB."""
    a = np.asarray(image)
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim == 4 and a.shape[0] == 1:  # a one-frame stack (a GIF)
        a = a[0]
    if a.ndim == 4:
        raise ValueError(f"{a.shape[0]} pictures in one file, a video or an animation")
    if a.ndim != 3 or a.shape[2] not in (1, 2, 3, 4):
        raise ValueError(f"not an image array: shape {a.shape}")
    if a.shape[2] in (1, 2):  # gray or gray + alpha
        a = np.repeat(a[..., :1], 3, axis=2)
    elif a.shape[2] == 4:
        a = a[..., :3]
    return np.ascontiguousarray(a)


def kind_by_content(path: str | os.PathLike) -> str | None:
    """``"photo"`` or ``"video"`` by a file's first bytes (JPEG, PNG; MP4/MOV, Matroska/WebM,
    AVI), None for anything else or a file that cannot be read: for a photo named .mp4 (dressed
    as a clip of one frame) or a video named .png (refused as "not a picture format")."""
    try:
        with open(path, "rb") as f:
            head = f.read(12)
    except OSError:
        return None
    if head.startswith((b"\xff\xd8\xff", b"\x89PNG\r\n\x1a\n")):
        return "photo"
    if head[4:8] == b"ftyp" or head.startswith(b"\x1a\x45\xdf\xa3") or (head[:4] == b"RIFF" and head[8:12] == b"AVI "):
        return "video"
    return None


def read_image(path: str | os.PathLike) -> Frame:
    """A photograph as a single Frame (index 0, t_s 0).

    Grayscale becomes three equal channels, RGBA loses its alpha, CMYK is
    converted; 16-bit images are scaled to 8 bits. A photo is turned upright as
    its EXIF orientation says.

    Raises
    ------
    KitsukeInputError
        When the file is missing, empty or not an image.
    """

    p = str(path)
    if Path(p).is_dir():
        raise KitsukeInputError(p, "is a folder, not an image")
    if not Path(p).is_file():
        raise KitsukeInputError(p, "cannot read as an image (no such file)")
    if Path(p).stat().st_size == 0:
        raise KitsukeInputError(p, "cannot read as an image (empty file)")
    try:
        a = read_picture(p)  # turned as its EXIF says, CMYK as RGB
    except Exception as exc:  # noqa: BLE001 - imageio's plugins raise their own types
        if kind_by_content(p) == "video":
            raise KitsukeInputError(p, "is a video (by its content), not a photo; `kitsuke video` dresses a video") from None
        raise KitsukeInputError(p, image_read_error(exc)) from None
    captured_s = time.perf_counter()
    if a.dtype == np.uint16:
        a = (a >> 8).astype(np.uint8)
    elif a.dtype == bool:
        a = a.astype(np.uint8) * 255
    if a.dtype != np.uint8 or a.size == 0:
        raise KitsukeInputError(p, f"cannot read as an image (unsupported {a.dtype} {a.shape})")
    try:
        rgb = _to_rgb(a)
    except ValueError as exc:
        raise KitsukeInputError(p, f"cannot read as an image ({exc})") from None
    return Frame(rgb, 0, 0.0, captured_s)


# The rate a video's frames are decoded at: the stream's base rate ("tbr"), which keeps a variable-
# rate clip's timing (frames repeated), unless it is over this and the average under 70; then the
# average (ffmpeg's own av_guess_frame_rate rule).
_TBR_TRUSTED_UP_TO = 210.0
# A raw H.264 stream (no container; ffmpeg's "25 fps" a guess) gives its timing as fields: its
# base rate is twice its frame rate (30 fps progressive "25 fps, 60 tbr", 25 interlaced "50 tbr";
# raw HEVC's "30 tbr" is its frame rate).
_FIELD_RATE_STREAMS = frozenset({"h264"})


def _rate(text: str) -> Fraction:
    """A rate as ffmpeg prints it, exactly: "29.97" is 30000/1001, as is any two-decimal rate
    within 0.005 of k x 1000/1001 (23.98, 47.95, 59.94, ...; read as printed, a long clip lost a
    frame in 62,338; ``core.timing.rate_meant``); "25" is 25."""
    return rate_meant(float(text), tol_fps=0.005) if "." in text else Fraction(text)


def _decode_rate(path: str) -> Fraction | None:
    """The rate ``path``'s video is decoded at, frames a second (the decoder is told it): the
    stream's base rate (half it for a raw H.264 stream's fields); None where ffmpeg names none
    (its own rate is then used).

    imageio-ffmpeg's ``fps`` is the average (a phone's variable-rate clip, 30 fps then 10: 13.24),
    and frames timed by it came out 2.3 times too slow, where ffmpeg gave them at 30 (repeated); a
    raw H.264 stream at 30 fps reads "25 fps, 60 tbr", and was timed at 60.
    """
    import re
    import subprocess

    import imageio_ffmpeg

    try:
        head = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", path], capture_output=True,
                              text=True, errors="replace", timeout=30, check=False).stderr
    except (OSError, subprocess.TimeoutExpired):
        return None
    container = re.search(r"Input #0, ([^,]+),", head)
    stream = next((line for line in head.splitlines() if re.search(r"Stream #.*: Video:", line)), "")
    tbr = re.search(r" ([0-9]+(?:\.[0-9]+)?) tbr", stream)
    fps = re.search(r" ([0-9]+(?:\.[0-9]+)?) fps", stream)
    average = _rate(fps.group(1)) if fps and float(fps.group(1)) > 0 else None
    if tbr is None or float(tbr.group(1)) <= 0.0:
        return average
    if container is not None and container.group(1) in _FIELD_RATE_STREAMS:
        return _rate(tbr.group(1)) / 2
    if float(tbr.group(1)) > _TBR_TRUSTED_UP_TO and average is not None and average < 70:
        return average
    return _rate(tbr.group(1))


class _NotTheSizeNote(logging.Filter):
    """imageio-ffmpeg's note that a rotated clip reads at another size than stored, left out."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "is different from the source frame size" not in record.getMessage()


@contextlib.contextmanager
def _rotation_note_off() -> Iterator[None]:
    """imageio-ffmpeg's rotation note kept off the terminal for the block (its other lines shown)."""
    logger, note = logging.getLogger("imageio_ffmpeg"), _NotTheSizeNote()
    logger.addFilter(note)
    try:
        yield
    finally:
        logger.removeFilter(note)


def _frames_declared(path: Path, meta: dict, fps: float) -> int | None:
    """The frames a video file says it holds; None when unknown.

    An MP4 or MOV's index gives its video track's: the samples stored, or fewer
    where the track plays shorter (an edit list: a clip trimmed without
    re-encoding). Any other container, its duration times the frame rate: the
    duration is the longest stream's, so a Matroska file whose sound runs on
    past its picture reads as ending early (``--partial`` keeps its frames),
    where a phone's MP4 with the same sound is read whole.
    """
    track = mp4.video_track(path)
    if track is not None:
        if track.duration_s is not None and fps > 0:
            return min(track.samples, round(track.duration_s * fps))
        return track.samples
    duration_s = float(meta.get("duration") or 0.0)
    return round(duration_s * fps) if duration_s > 0 and fps > 0 else None


class VideoFileSource(_ClosedOnExit):
    """Frames of a video file, decoded to RGB by ffmpeg; iterate once.

    Use as a context manager (or call :meth:`close`)::

        with VideoFileSource("clip.mp4") as video:
            for frame in video:       # Frame, image (H, W, 3) uint8
                ...

    A file cut off mid-stream does not raise: iteration ends at the last
    whole frame and :attr:`ended_early` / :attr:`stop_reason` say so.

    Parameters
    ----------
    path
        The video file.
    realtime
        Pace frames at the file's fps, to stand in for a camera: frame n is
        not handed out before n / fps seconds after the first, and a frame
        decoded more than a frame period after that is skipped (counted in
        :attr:`dropped`), as a camera's would be gone, so a slow consumer
        does not slow the clip down. ``captured_s`` is then when the frame
        was due.
    count
        Count the file's frames first (``n_frames``; ffmpeg reads the whole file's packets):
        off for a look at its size or first frames.

    Attributes
    ----------
    fps
        Frames per second the frames come at: the stream's base rate, at which ffmpeg
        repeats a variable-rate video's frames (its average otherwise; 0 if unknown).
    size_px
        (width, height) of the frames.
    has_audio
        The file has a sound track.
    n_frames
        Frames in the file as ``imageio_ffmpeg.count_frames_and_secs`` counts
        them (ffmpeg reads every packet, without decoding); None when the count failed or was
        not asked for. May be approximate for some containers, and a variable-rate clip's
        counts its stored frames, not the repeated ones it is decoded to.
    n_frames_declared
        The video track's frame count from an MP4's index (``_frames_declared``),
        else round(duration * fps) from the container header; None if unknown.
        For a truncated file with its index up front this is larger than what
        can be decoded.
    frames_read
        Frames handed out so far.
    dropped
        Frames skipped by ``realtime`` for being late (0 otherwise).
    ended_early
        True once iteration ended before the expected frame count (or on a
        decode error).
    stop_reason
        "" while running; afterwards "source ended" or why it ended early.

    Raises
    ------
    KitsukeInputError
        At construction, when ffmpeg cannot read the file.
    """

    def __init__(self, path: str | os.PathLike, realtime: bool = False, count: bool = True) -> None:
        import imageio_ffmpeg

        self.path = Path(path)
        p = str(path)
        if self.path.is_dir():
            raise KitsukeInputError(p, "is a folder, not a video")
        if not self.path.is_file():
            raise KitsukeInputError(p, "cannot read as video (no such file)")
        if self.path.stat().st_size == 0:
            raise KitsukeInputError(p, "cannot read as video (empty file)")
        rate = _decode_rate(p)
        try:
            reader = imageio_ffmpeg.read_frames(
                p, pix_fmt="rgb24", output_params=[] if rate is None else ["-r", f"{rate.numerator}/{rate.denominator}"])
            with _rotation_note_off():  # a phone's rotated clip: "The frame size for
                meta = reader.__next__()  # reading (640, 480) is different from the source ..." (ffmpeg turns it)
        except (OSError, RuntimeError, StopIteration) as exc:
            raise KitsukeInputError(p, video_read_error(exc)) from None
        self._reader = reader
        w, h = (int(s) for s in meta["size"])
        if w <= 0 or h <= 0:
            reader.close()
            raise KitsukeInputError(p, f"cannot read as video (frame size {w}x{h})")
        self.size_px: tuple[int, int] = (w, h)
        self.has_audio = bool(meta.get("audio_codec"))
        self.fps = float(rate) if rate is not None else float(meta.get("fps") or 0.0)
        self.n_frames_declared: int | None = _frames_declared(self.path, meta, self.fps)
        self.n_frames: int | None = None
        try:
            if count:
                n, _ = imageio_ffmpeg.count_frames_and_secs(p)
                self.n_frames = int(n) if n is not None else None
        except (OSError, RuntimeError):
            self.n_frames = None
        self.realtime = bool(realtime)
        self.frames_read = 0
        self.dropped = 0
        self._decoded = 0  # frames taken from ffmpeg: handed out or dropped
        self.ended_early = False
        self.stop_reason = ""
        self._started = False
        self._lock = threading.Lock()
        self._decoding = False  # a thread is inside ffmpeg's generator
        self._closing = False

    def __iter__(self) -> Iterator[Frame]:
        if self._started:
            raise RuntimeError(f"{self.path}: a VideoFileSource can be iterated only once")
        self._started = True
        return self._frames()

    def _frames(self) -> Iterator[Frame]:
        w, h = self.size_px
        fps = self.fps if self.fps > 0 else 30.0
        t0: float | None = None
        ended: str | None = None  # None: the consumer stopped or close() was called
        try:
            while True:
                with self._lock:
                    reader = self._reader
                    if reader is None:
                        break
                    self._decoding = True
                try:
                    raw = next(reader)
                except StopIteration:
                    ended = ""
                    break
                except (OSError, RuntimeError) as exc:  # partial frame, decoder error
                    ended = first_line(exc)
                    break
                finally:
                    with self._lock:
                        self._decoding = False
                        closed = self._closing
                if closed:
                    break
                i = self._decoded  # the file's own frame number
                self._decoded += 1
                if self.realtime:
                    now = time.perf_counter()
                    if t0 is None:
                        t0 = now
                    captured_s = t0 + i / fps  # when a camera would have taken it
                    if now - captured_s > 1.0 / fps:  # a frame late: a camera's would be gone
                        self.dropped += 1
                        continue
                    if captured_s > now:
                        time.sleep(captured_s - now)
                else:
                    captured_s = time.perf_counter()
                image = np.frombuffer(bytearray(raw), np.uint8).reshape(h, w, 3)  # writable
                self.frames_read += 1
                yield Frame(image, i, i / fps, captured_s)
        finally:
            self._set_stop(ended)
            self.close()

    def _set_stop(self, ended: str | None) -> None:
        """Why iteration ended: ``ended`` None = interrupted, "" = end of stream, else an error."""
        n = self._decoded
        expected = max(self.n_frames or 0, self.n_frames_declared or 0)
        if ended is None:
            self.stop_reason = "stopped"
        elif ended:
            self.ended_early = True
            self.stop_reason = f"video ended early after {n} frames ({ended})"
        elif expected and n < expected - 1:  # container durations round by a frame
            self.ended_early = True
            self.stop_reason = f"video ended early after {n} of {expected} frames (file truncated?)"
        else:
            self.stop_reason = "source ended"

    def close(self) -> None:
        """Stop ffmpeg and release the file; safe to call again and from another thread.

        Called while another thread waits on ffmpeg for a frame, it only marks
        the source closed; that thread stops ffmpeg as soon as the frame is in.
        """
        with self._lock:
            self._closing = True
            if self._decoding:
                return
            reader, self._reader = self._reader, None
        if reader is not None:
            reader.close()



_END = object()  # reader thread -> consumer: the camera stopped delivering


class CameraSource(_ClosedOnExit):
    """Frames from a camera via ``cv2.VideoCapture``, converted BGR -> RGB.

    All capture calls happen on a daemon reader thread; the consumer waits
    for each frame at most ``read_timeout_s``, so a hung driver ends the
    iteration instead of hanging it. Iteration also ends after
    ``max_failures`` failed reads in a row (unplugged camera, end of a file).

    Parameters
    ----------
    device
        Camera index, or a string (video file, URL) that cv2 opens in its
        place -- how tests exercise this class without a camera.
    size_px
        Requested (width, height); the camera may choose another, see
        :attr:`size_px` after opening. Not applied to string devices.
    fps
        Requested frames per second (not applied to string devices).
    keep_latest
        Keep only the newest frame between reads (live cameras: a slow
        consumer gets fresh frames, the skipped ones are counted in
        :attr:`dropped`). Default: True for an index, False for a string.
    read_timeout_s
        Longest wait for one frame, seconds.
    open_timeout_s
        Longest wait for the device to open and report its size, seconds.
    max_failures
        Failed reads in a row that end the stream.

    Attributes
    ----------
    size_px, fps
        As the opened device reports them (fps 0 if unknown).
    frames_read, dropped
        Frames handed out; frames skipped by ``keep_latest``.
    stop_reason
        "" while running; then e.g. "camera stopped delivering frames after 20 frames".

    Raises
    ------
    KitsukeInputError
        ``KitsukeInputError(f"camera {device}", "no camera found (...)")``
        when the device cannot be opened within ``open_timeout_s``; "not a
        video OpenCV can read (...)" for a file that opens as none.
    """

    def __init__(
        self,
        device: int | str = 0,
        size_px: tuple[int, int] = (640, 480),
        fps: float = 30.0,
        keep_latest: bool | None = None,
        read_timeout_s: float = 2.0,
        open_timeout_s: float = 5.0,
        max_failures: int = 5,
    ) -> None:
        self.device = device
        self.where = f"camera {device}"
        self.keep_latest = isinstance(device, int) if keep_latest is None else bool(keep_latest)
        self.read_timeout_s = float(read_timeout_s)
        self.max_failures = int(max_failures)
        self.frames_read = 0
        self.dropped = 0
        self.stop_reason = ""
        self._stop = threading.Event()
        self._opened = threading.Event()
        self._open_info: dict = {}
        self._frames: queue.Queue = queue.Queue(maxsize=1 if self.keep_latest else 4)
        self._thread = threading.Thread(
            target=self._run,
            args=(size_px, fps),
            name=f"kitsuke-{self.where}",
            daemon=True,
        )
        self._thread.start()
        if not self._opened.wait(open_timeout_s):
            self._stop.set()
            raise KitsukeInputError(
                self.where, f"no camera found (opening did not finish within {open_timeout_s:g} s)"
            )
        if "error" in self._open_info:
            self._stop.set()
            self._thread.join(1.0)
            reason = self._open_info["error"]
            if isinstance(self.device, str) and Path(self.device).is_file():
                raise KitsukeInputError(self.where, f"not a video OpenCV can read ({reason})")
            raise KitsukeInputError(self.where, f"no camera found ({reason})")
        self.size_px: tuple[int, int] = self._open_info["size_px"]
        self.fps: float = self._open_info["fps"]

    # ----- reader thread: owns the cv2.VideoCapture

    def _run(self, size_px: tuple[int, int], fps: float) -> None:
        cv2 = _cv2()

        cap = None
        try:
            cap = cv2.VideoCapture(self.device)
            if not cap.isOpened():
                self._open_info["error"] = _why_not_opened(self.device)
                return
            if isinstance(self.device, int):
                cap.set(cv2.CAP_PROP_FRAME_WIDTH, float(size_px[0]))
                cap.set(cv2.CAP_PROP_FRAME_HEIGHT, float(size_px[1]))
                cap.set(cv2.CAP_PROP_FPS, float(fps))
            w = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
            h = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
            got_fps = float(cap.get(cv2.CAP_PROP_FPS))
            self._open_info["size_px"] = (w, h)
            self._open_info["fps"] = got_fps if math.isfinite(got_fps) and got_fps > 0 else 0.0
        except Exception as exc:  # noqa: BLE001 - cv2.error and backend errors
            self._open_info["error"] = f"cv2.VideoCapture failed: {first_line(exc)}"
            return
        finally:
            self._opened.set()
            if "error" in self._open_info and cap is not None:
                cap.release()
        try:
            self._read_loop(cap)
        finally:
            cap.release()

    def _read_loop(self, cap) -> None:
        cv2 = _cv2()

        failures = 0
        index = 0
        t0: float | None = None
        while not self._stop.is_set():
            try:
                ok, bgr = cap.read()
            except Exception:  # noqa: BLE001 - a broken driver's cv2.error is a failed read
                ok, bgr = False, None
            if not ok or bgr is None:
                failures += 1
                if failures >= self.max_failures:
                    break
                time.sleep(0.01)
                continue
            failures = 0
            captured_s = time.perf_counter()
            if t0 is None:
                t0 = captured_s
            if bgr.ndim == 2:
                rgb = cv2.cvtColor(bgr, cv2.COLOR_GRAY2RGB)
            elif bgr.shape[2] == 4:
                rgb = cv2.cvtColor(bgr, cv2.COLOR_BGRA2RGB)
            else:
                rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
            self._put(Frame(rgb, index, captured_s - t0, captured_s))
            index += 1
        self._put(_END)

    def _put(self, item: object) -> None:
        """Hand over one item; newest-only drops the waiting frame, else block (until stop)."""
        while not self._stop.is_set():
            if self.keep_latest and item is not _END:
                try:
                    self._frames.get_nowait()
                    self.dropped += 1
                except queue.Empty:
                    pass
            try:
                self._frames.put(item, timeout=0.1)
                return
            except queue.Full:
                continue

    # ----- consumer side

    def __iter__(self) -> Iterator[Frame]:
        while not self.stop_reason:
            item = self._next_item()
            if item is None:  # closed from another thread, or timed out
                break
            if item is _END:
                self._end(f"{self.max_failures} failed reads in a row")
                break
            if not isinstance(item, Frame):
                raise TypeError(f"the reader queued a {type(item).__name__}, not a frame")
            self.frames_read += 1
            yield item

    def _next_item(self) -> object | None:
        """The next frame or _END; None once closed or after ``read_timeout_s`` without one.

        Waits in short slices so that :meth:`close` from another thread ends it promptly.
        """
        deadline = time.perf_counter() + self.read_timeout_s
        while not self.stop_reason:
            left = deadline - time.perf_counter()
            if left <= 0:
                self._end(f"no frame within {self.read_timeout_s:g} s")
                return None
            try:
                return self._frames.get(timeout=min(0.05, left))
            except queue.Empty:
                continue
        return None

    def _end(self, why: str) -> None:
        if not self.stop_reason:
            self.stop_reason = (
                f"camera stopped delivering frames after {self.frames_read} frames ({why})"
            )
        self._stop.set()

    def close(self, timeout_s: float = 1.0) -> None:
        """Stop the reader thread and release the device (waits at most ``timeout_s``)."""
        if not self.stop_reason:
            self.stop_reason = "stopped"
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)



def _why_not_opened(device: int | str) -> str:
    """A few words on why cv2 could not open ``device``."""
    if isinstance(device, str):
        if "://" not in device and not Path(device).exists():
            return f"cv2.VideoCapture({device!r}) did not open: no such file"
        return f"cv2.VideoCapture({device!r}) did not open"
    msg = f"cv2.VideoCapture({device}) did not open"
    dev = Path("/dev")
    if dev.is_dir():
        cams = sorted(p.name for p in dev.glob("video*"))
        msg += f"; /dev has {', '.join(cams)}" if cams else "; no /dev/video* on this machine"
    return msg
