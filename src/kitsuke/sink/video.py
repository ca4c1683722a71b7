"""Video and image output, complete or absent: MP4 (H.264, yuv420p) and PNG frames.

The MP4 goes through imageio-ffmpeg's ffmpeg (its wheel ships one with
libx264), written under a temporary name beside the target and renamed on a
clean close; an exception mid-way kills the encoder and leaves no file.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import re
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import BinaryIO, Self

import numpy as np

from kitsuke import mp4
from kitsuke.core.timing import rate_meant
from kitsuke.errors import KitsukeInputError, video_read_error
from kitsuke.signals import held
from kitsuke.sink.atomic import atomic_path, write_bytes_atomic

# H.264's largest frame, level 6.2's MaxFS in 16x16 macroblocks (8192x4352, or about 5,970 px
# square), and its longest side, sqrt(8 MaxFS) macroblocks: libx264 writes a larger frame with exit 0
# and a "level limit" warning, into a file that players and hardware decoders refuse
H264_MAX_MACROBLOCKS = 139_264
H264_MAX_SIDE_PX = 16 * math.isqrt(8 * H264_MAX_MACROBLOCKS)


def h264_size_problem(width_px: int, height_px: int) -> str | None:
    """Why a (width_px, height_px) frame cannot be H.264 yuv420p, or None when it can."""
    w, h = int(width_px), int(height_px)
    if w <= 0 or h <= 0 or w % 2 or h % 2:
        return f"video size {w}x{h}: H.264 yuv420p needs even width and height"
    if max(w, h) > H264_MAX_SIDE_PX or -(-w // 16) * -(-h // 16) > H264_MAX_MACROBLOCKS:
        return (f"video size {w}x{h} is past H.264's largest frame ({H264_MAX_MACROBLOCKS:,} macroblocks "
                f"of 16x16 px, e.g. 8192x4352, and {H264_MAX_SIDE_PX:,} px a side)")
    return None


def _as_rgb(frame: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(H, W, 3) uint8, or (H, W, 4) with alpha dropped, of ``size`` = (W, H)."""
    a = np.asarray(frame)
    if a.ndim == 3 and a.shape[2] == 4:
        a = a[..., :3]
    w, h = size
    if a.shape != (h, w, 3) or a.dtype != np.uint8:
        raise ValueError(f"frame must be ({h}, {w}, 3) uint8, got {a.shape} {a.dtype}")
    return np.ascontiguousarray(a)


@contextlib.contextmanager
def _imageio_quiet() -> Iterator[None]:
    """imageio-ffmpeg's warning that no frames were written, kept off the terminal: the
    file it speaks of is being thrown away, and kitsuke says why in its own line."""
    log = logging.getLogger("imageio_ffmpeg")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)


@contextlib.contextmanager
def _stderr_into(log: BinaryIO) -> Iterator[None]:
    """This process's standard error (fd 2) pointed at ``log`` while a child starts, which
    inherits it: ffmpeg's own error lines ("Error closing file: No space left on device") then
    go to ``log``, for kitsuke's one line to quote, not to the terminal beside it. Anything
    this process writes to fd 2 meanwhile goes there too; the start takes milliseconds."""
    if sys.stderr is not None:  # None where Python started without one (2>&-)
        sys.stderr.flush()
    saved = os.dup(2)
    try:
        os.dup2(log.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _first_line(log: BinaryIO | None) -> str:
    """The first line ``log`` holds, less ffmpeg's ``[out#0/mp4 @ 0x...]`` prefixes ('' if none):
    the cause ("invalid width x height"; "Error writing trailer: No space left on device"),
    where the lines after it are what followed from it."""
    if log is None:
        return ""
    log.seek(0)
    lines = [ln.strip() for ln in log.read().decode("utf-8", "replace").splitlines() if ln.strip()]
    return re.sub(r"^(\[[^\]]*\]\s*)+", "", lines[0]) if lines else ""


class VideoWriter:
    """MP4 writer (H.264, yuv420p, +faststart: plays in browsers), atomic.

    Use as a context manager::

        with VideoWriter("out/demo.mp4", fps=30, size=(640, 480)) as video:
            for frame in frames:          # (480, 640, 3) uint8, row 0 = top
                video.write(frame)

    Parameters
    ----------
    path
        The target; appears only when the writer closes without an exception
        after at least one frame (none: ``KitsukeInputError``, no file).
    fps
        Frames per second.
    size
        (width, height) in pixels, both even (yuv420p halves the chroma).
    quality
        x264 CRF, 0 (lossless) to 51; 18 is visually lossless.
    audio_from
        A media file whose first sound track is carried into the video (as AAC, cut at the
        picture's end to within an AAC frame or two, padded with silence where it ends first):
        a dressed video keeps its source's sound. None: no sound.
    """

    def __init__(
        self, path: str | os.PathLike, fps: float, size: tuple[int, int], quality: int = 18,
        audio_from: str | os.PathLike | None = None,
    ) -> None:
        check_video_suffix(path)  # MP4 bytes under any name (the CLI checked)
        w, h = (int(s) for s in size)
        why = h264_size_problem(w, h)
        if why:
            raise KitsukeInputError(str(path), why)
        if not fps > 0:
            raise KitsukeInputError(str(path), f"fps must be positive, got {fps}")
        self.path = Path(path)
        # a rate from a BVH's six-digit Frame Time (1/0.0333333, 4/0.008333) is written as the one
        # it means, 30 (imageio-ffmpeg wrote 999991/33333 and 24991/833), the NTSC rates as theirs
        self.fps = float(rate_meant(float(fps)))
        self.size = (w, h)
        self.quality = int(quality)
        self.audio_from = None if audio_from is None else str(audio_from)
        self.n_frames = 0
        self._stack: contextlib.ExitStack | None = None
        self._encoder = None
        self._tmp: Path | None = None
        self._log: BinaryIO | None = None  # ffmpeg's standard error

    def __enter__(self) -> Self:
        import imageio_ffmpeg

        try:
            with held():  # ffmpeg's start is not cut in two by a SIGTERM (kitsuke.signals)
                stack = contextlib.ExitStack()
                tmp = stack.enter_context(atomic_path(self.path))
                try:
                    encoder = imageio_ffmpeg.write_frames(
                        str(tmp),
                        self.size,
                        fps=self.fps,
                        codec="libx264",
                        pix_fmt_out="yuv420p",
                        macro_block_size=1,  # sizes are checked even above; never rescale
                        ffmpeg_log_level="error",
                        # the sound padded with silence and cut at the picture's end: -shortest alone
                        # dropped the last frames of a clip whose sound ran a few ms short
                        output_params=["-crf", str(self.quality), "-movflags", "+faststart", "-f", "mp4"]
                        + (["-af", "apad", "-shortest"] if self.audio_from else []),
                        audio_path=self.audio_from, audio_codec="aac" if self.audio_from else None,
                    )
                    self._log = stack.enter_context(tempfile.TemporaryFile())
                    with _stderr_into(self._log):
                        encoder.send(None)  # start ffmpeg
                except BaseException as err:
                    stack.__exit__(type(err), err, err.__traceback__)  # the temporary file goes
                    raise
                self._stack, self._encoder, self._tmp = stack, encoder, Path(tmp)
        except BaseException as err:  # a signal held back above, raised on its release
            self.__exit__(type(err), err, err.__traceback__)
            raise
        return self

    def write(self, frame: np.ndarray) -> None:
        """Append one (H, W, 3) uint8 frame (RGBA: alpha dropped), row 0 = top."""
        if self._encoder is None:
            raise RuntimeError("VideoWriter is not open; use it in a with statement")
        rgb = _as_rgb(frame, self.size)
        try:
            with _imageio_quiet():  # its warning that ffmpeg would not stop, as it has stopped
                self._encoder.send(rgb)
        except OSError:  # ffmpeg has gone (a disk full mid-way); imageio-ffmpeg's message is a page long
            raise KitsukeInputError(str(self.path), f"ffmpeg stopped at frame {self.n_frames + 1}{self._why()}; "
                                    "nothing written") from None
        self.n_frames += 1

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        encoder, stack = self._encoder, self._stack
        self._encoder = self._stack = None
        if encoder is None or stack is None:
            return
        with held():  # ffmpeg stopped and its file renamed or removed, then any signal
            self._close(encoder, stack, exc_type, exc, tb)

    def _why(self) -> str:
        """'; ffmpeg: ITS FIRST ERROR LINE', or '; the disk is full' where ffmpeg's log holds none (on a
        full temporary folder it could not be written either) and the target's disk is, or ''."""
        said = _first_line(self._log)
        if said:
            return f"; ffmpeg: {said}"
        return "; the disk is full" if _free_bytes(self.path) < 1 << 20 else ""

    def _close(self, encoder, stack: contextlib.ExitStack, exc_type, exc, tb) -> None:
        if exc_type is None and self.n_frames == 0:
            err = KitsukeInputError(str(self.path), "no frames written; no video made")
            with contextlib.suppress(Exception), _imageio_quiet():
                encoder.close()
            stack.__exit__(type(err), err, None)
            raise err
        if exc_type is None:
            try:
                encoder.close()  # flushes and waits for ffmpeg
                problem = mp4.problem(self._tmp) if self._tmp is not None else None  # ffmpeg's status is not read
                if problem is not None:
                    raise KitsukeInputError(str(self.path), f"ffmpeg did not finish the video ({problem}"
                                            f"{self._why()}); nothing written")
            except BaseException as err:
                stack.__exit__(type(err), err, err.__traceback__)
                raise
            stack.__exit__(None, None, None)  # rename into place
        else:
            with contextlib.suppress(Exception), _imageio_quiet():  # ffmpeg ends; its file is thrown away
                encoder.close()
            stack.__exit__(exc_type, exc, tb)  # removes the temporary file


def _free_bytes(path: Path) -> int:
    """Bytes free to this user on the file system that holds ``path``'s folder."""
    try:
        st = os.statvfs(path.parent)
    except OSError:
        return 1 << 62
    return st.f_bavail * st.f_frsize


def write_png(path: str | os.PathLike, image: np.ndarray) -> Path:
    """Write (H, W) grey, (H, W, 3) RGB or (H, W, 4) RGBA uint8 as PNG, atomically. Returns the path."""
    import imageio.v3 as iio

    a = np.asarray(image)
    if a.ndim not in (2, 3) or a.dtype != np.uint8 or (a.ndim == 3 and a.shape[2] not in (3, 4)):
        raise ValueError(f"image must be (H, W[, 3|4]) uint8, got {a.shape} {a.dtype}")
    target = Path(path)
    write_bytes_atomic(target, iio.imwrite("<bytes>", a, extension=".png"))  # encoded in memory: see there
    return target


#: Still-image formats ``write_image`` writes, by file suffix.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
MP4_SUFFIXES = (".mp4", ".m4v", ".mov")  # what VideoWriter's MP4 may be named


def check_video_suffix(path: str | os.PathLike) -> None:
    """Refuse an output name that is not an MP4's (``VideoWriter`` wrote MP4 bytes to a .png)."""
    if Path(path).suffix.lower() not in MP4_SUFFIXES:
        raise KitsukeInputError(str(path), f"a video is written as {', '.join(MP4_SUFFIXES)}; name it so")


def check_image_suffix(path: str | os.PathLike) -> None:
    """Refuse an output name whose suffix ``write_image`` would not honour (PNG bytes in a .gif)."""
    if Path(path).suffix.lower() not in IMAGE_SUFFIXES:
        raise KitsukeInputError(str(path), f"an image is written as {', '.join(IMAGE_SUFFIXES)}; name it so")


def write_image(path: str | os.PathLike, image: np.ndarray) -> Path:
    """Write (H, W, 3) uint8 as PNG or JPEG (quality 95) by the suffix of ``path``, atomically."""
    check_image_suffix(path)
    if Path(path).suffix.lower() == ".png":
        return write_png(path, image)
    import imageio.v3 as iio

    a = np.asarray(image)
    if a.ndim != 3 or a.dtype != np.uint8 or a.shape[2] != 3:
        raise ValueError(f"a JPEG image must be (H, W, 3) uint8, got {a.shape} {a.dtype}")
    target = Path(path)
    write_bytes_atomic(target, iio.imwrite("<bytes>", a, extension=".jpg", quality=95))
    return target


class PngFrameWriter:
    """Numbered PNG frames in a folder (``frame_00000.png`` ...), each written atomically.

    Same interface as :class:`VideoWriter`: ``with PngFrameWriter(d) as w: w.write(f)``.
    """

    def __init__(self, folder: str | os.PathLike, name: str = "frame_{:05d}.png") -> None:
        self.folder = Path(folder)
        self.name = name
        self.n_frames = 0

    def __enter__(self) -> Self:
        self.folder.mkdir(parents=True, exist_ok=True)
        return self

    def write(self, frame: np.ndarray) -> Path:
        """Write the next (H, W, 3) uint8 frame as its own PNG; its path."""
        path = write_png(self.folder / self.name.format(self.n_frames), frame)
        self.n_frames += 1
        return path

    def __exit__(self, *exc: object) -> None:
        return None


@dataclass(frozen=True)
class VideoInfo:
    """What a video file holds, read back with ffmpeg.

    Attributes
    ----------
    n_frames
        Frames decoded.
    width_px, height_px
        Frame size.
    fps
        Frames per second from the container.
    codec, pix_fmt
        As ffmpeg names them (e.g. ``"h264"``, ``"yuv420p"``).
    """

    n_frames: int
    width_px: int
    height_px: int
    fps: float
    codec: str
    pix_fmt: str


def probe_video(path: str | os.PathLike) -> VideoInfo:
    """Frame count, size, fps, codec and pixel format of a video file.

    Raises
    ------
    KitsukeInputError
        When ffmpeg cannot read the file.
    """
    import imageio_ffmpeg

    p = str(path)
    try:
        reader = imageio_ffmpeg.read_frames(p)
        meta = reader.__next__()
        reader.close()
        n_frames, _ = imageio_ffmpeg.count_frames_and_secs(p)
    except (OSError, RuntimeError) as exc:
        raise KitsukeInputError(p, video_read_error(exc)) from None
    w, h = meta["size"]
    codec = str(meta.get("codec", "")).split()[0] if meta.get("codec") else ""
    pix_fmt = str(meta.get("pix_fmt", "")).split("(")[0]
    return VideoInfo(int(n_frames), int(w), int(h), float(meta["fps"]), codec, pix_fmt)


def read_video_frames(path: str | os.PathLike) -> np.ndarray:
    """All frames of a video: (N, H, W, 3) uint8."""
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = reader.__next__()
    w, h = meta["size"]
    frames = [np.frombuffer(b, np.uint8).reshape(h, w, 3) for b in reader]
    return np.stack(frames) if frames else np.zeros((0, h, w, 3), np.uint8)
