"""Frame sources on real photographs and a real H.264 clip made from them."""

from __future__ import annotations

import contextlib
import threading
import time
from pathlib import Path

import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
import pytest

from kitsuke import mp4
from kitsuke.errors import KitsukeInputError
from kitsuke.source.frames import (
    CameraSource,
    Frame,
    VideoFileSource,
    kind_by_content,
    read_image,
)
from tests.paths import IMAGES

BASKETBALL = IMAGES / "basketball1.png"  # 640x480 grayscale
MESSI = IMAGES / "messi5.jpg"  # 548x342 colour
N, W, H, FPS = 20, 320, 240, 10.0


def _write(path: Path, frames: list[np.ndarray], fps: float, faststart: bool = True) -> Path:
    params = ["-g", "1"]  # every frame a key frame: a cut file keeps its leading frames
    if faststart:
        params += ["-movflags", "+faststart"]  # index first, as VideoWriter writes it
    h, w = frames[0].shape[:2]
    writer = imageio_ffmpeg.write_frames(
        str(path),
        (w, h),
        fps=fps,
        macro_block_size=1,
        ffmpeg_log_level="error",
        output_params=params,
    )
    writer.send(None)
    for f in frames:
        writer.send(np.ascontiguousarray(f))
    writer.close()
    return path


def _pan(image: np.ndarray, n: int = N) -> list[np.ndarray]:
    """n (H, W, 3) crops panning left to right across ``image``, 1 row down each."""
    rgb = np.repeat(image[..., None], 3, 2) if image.ndim == 2 else image
    max_x = rgb.shape[1] - W
    return [rgb[i : i + H, round(i * max_x / (n - 1)) :][:, :W] for i in range(n)]


@pytest.fixture(scope="module")
def clip(tmp_path_factory) -> tuple[Path, list[np.ndarray]]:
    crops = _pan(iio.imread(BASKETBALL))
    return _write(tmp_path_factory.mktemp("video") / "pan.mp4", crops, FPS), crops


@pytest.fixture(scope="module")
def colour_clip(tmp_path_factory) -> Path:
    return _write(tmp_path_factory.mktemp("video") / "messi.mp4", _pan(iio.imread(MESSI), 8), 25.0)


def _diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a.astype(np.int16) - b.astype(np.int16)).mean())


# ----- photographs


def test_read_image_grayscale_becomes_three_equal_channels():
    frame = read_image(BASKETBALL)
    assert isinstance(frame, Frame)
    assert frame.image.shape == (480, 640, 3) and frame.image.dtype == np.uint8
    assert np.array_equal(frame.image[..., 0], frame.image[..., 2])
    assert np.array_equal(frame.image[..., 0], iio.imread(BASKETBALL))
    assert (frame.index, frame.t_s) == (0, 0.0)
    assert abs(frame.captured_s - time.perf_counter()) < 5.0


def test_read_image_colour_keeps_rgb_order():
    frame = read_image(MESSI)
    assert frame.image.shape == (342, 548, 3)
    assert np.array_equal(frame.image, iio.imread(MESSI))
    # green pitch at the bottom: G dominates R and B there
    r, g, b = frame.image[-60:].reshape(-1, 3).mean(0)
    assert g > r and g > b


def test_an_animation_is_refused_and_one_frame_of_it_is_an_image(tmp_path):
    """A stack of pictures read as "not an image array: shape (3, 20, 20, 3)"."""
    frames = (np.arange(3)[:, None, None, None] * 80 + np.zeros((3, 20, 20, 3))).astype(np.uint8)
    iio.imwrite(tmp_path / "three.gif", frames)
    with pytest.raises(KitsukeInputError, match=r"3 pictures in one file, a video or an animation"):
        read_image(tmp_path / "three.gif")
    iio.imwrite(tmp_path / "one.gif", frames[1:2])
    assert read_image(tmp_path / "one.gif").image.shape == (20, 20, 3)


def test_read_image_rgba_drops_alpha(tmp_path):
    rgba = np.dstack([read_image(MESSI).image, np.full((342, 548), 7, np.uint8)])
    iio.imwrite(tmp_path / "a.png", rgba)
    assert np.array_equal(read_image(tmp_path / "a.png").image, rgba[..., :3])


@pytest.mark.parametrize("content", [None, b"", b"not a picture at all" * 20])
def test_read_image_bad_file_names_it(tmp_path, content):
    path = tmp_path / "x.png"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(KitsukeInputError, match="cannot read as an image") as err:
        read_image(path)
    assert str(path) in str(err.value)
    if content is not None and not content:
        assert "(empty file)" in str(err.value)


def test_a_16_bit_photo_keeps_its_brightness(tmp_path):
    """A 16-bit PNG is read to 8 bits by its high byte: 0xFF00 is 255, 0x8000 is 128 (not wrapped)."""
    grey = np.zeros((4, 6), np.uint16)
    grey[:, :3], grey[:, 3:] = 0xFF00, 0x8000
    iio.imwrite(tmp_path / "deep.png", grey)
    img = read_image(tmp_path / "deep.png").image
    assert img.dtype == np.uint8 and (img[:, :3] == 255).all() and (img[:, 3:] == 128).all()


def test_a_file_no_image_plugin_knows_is_named_in_plain_words(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("hello world\n")
    with pytest.raises(KitsukeInputError, match=r"not a picture format imageio knows: PNG, JPEG, \.\.\.\)$"):
        read_image(path)


def test_a_folder_given_as_an_image_or_a_video_is_called_a_folder(tmp_path):
    with pytest.raises(KitsukeInputError, match="is a folder, not an image$"):
        read_image(tmp_path)
    with pytest.raises(KitsukeInputError, match="is a folder, not a video$"):
        VideoFileSource(tmp_path)


# ----- video files


def test_video_frames_count_order_size_and_times(clip):
    path, crops = clip
    with VideoFileSource(path) as video:
        assert video.size_px == (W, H)
        assert video.fps == pytest.approx(FPS)
        assert video.n_frames == N and video.n_frames_declared == N
        frames = list(video)
    assert [f.index for f in frames] == list(range(N))
    assert [f.t_s for f in frames] == pytest.approx([i / FPS for i in range(N)])
    assert all(f.image.shape == (H, W, 3) and f.image.dtype == np.uint8 for f in frames)
    assert all(f.image.flags.writeable for f in frames)  # callers may draw on them
    # each decoded frame is closest to its own crop: order kept, nothing skipped
    for f in frames:
        diffs = [_diff(f.image, c) for c in crops]
        assert int(np.argmin(diffs)) == f.index and diffs[f.index] < 4.0
    captured = [f.captured_s for f in frames]
    assert captured == sorted(captured)
    assert not video.ended_early and video.stop_reason == "source ended"


def test_video_realtime_paces_at_fps(colour_clip):
    start = time.perf_counter()
    with VideoFileSource(colour_clip, realtime=True) as video:
        n = sum(1 for _ in video)
    elapsed = time.perf_counter() - start
    assert n == 8
    assert elapsed >= 7 / 25.0 - 0.01  # frame 7 not before 7/fps


def test_video_realtime_skips_what_a_slow_consumer_would_have_missed(clip):
    """Realtime, a consumer taking 3 frame periods a frame gets about every third frame, the clip
    keeping its own length, each frame stamped when it was due; the rest counted as dropped."""
    path, crops = clip
    period_s = 1.0 / FPS
    start = time.perf_counter()
    with VideoFileSource(path, realtime=True) as video:
        got = []
        for f in video:
            got.append(f)
            time.sleep(3 * period_s)
    elapsed = time.perf_counter() - start
    index = [f.index for f in got]
    assert index[0] == 0 and index == sorted(index) and len(got) + video.dropped == len(crops)
    assert max(np.diff(index)) >= 2 and video.dropped >= len(crops) // 3  # frames were skipped
    assert elapsed < len(crops) * period_s + 4 * period_s + 1.0  # not len(crops) * 3 periods
    t0 = got[0].captured_s
    assert all(abs(f.captured_s - (t0 + f.index * period_s)) < 1e-9 for f in got)  # stamped when due
    assert video.stop_reason == "source ended" and not video.ended_early


def test_truncated_video_ends_early_without_exception(clip, tmp_path):
    path, crops = clip
    data = path.read_bytes()
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with VideoFileSource(cut) as video:
        frames = list(video)
    assert 0 < len(frames) < N
    assert video.ended_early and "ended early" in video.stop_reason
    assert f"of {N} frames" in video.stop_reason
    for f in frames:  # what came is right
        assert _diff(f.image, crops[f.index]) < 4.0


def _with_audio(video: Path, out: Path, audio_s: float, container_args: tuple[str, ...] = ()) -> Path:
    """``video`` with a silent AAC track of ``audio_s`` seconds muxed in (the picture copied)."""
    import subprocess

    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-y", "-i", str(video), "-f", "lavfi",
                    "-i", f"anullsrc=r=44100:cl=mono:d={audio_s}", "-map", "0:v", "-map", "1:a", "-c:v", "copy",
                    "-c:a", "aac", *container_args, str(out)], check=True, capture_output=True, timeout=60)
    return out


def test_a_video_whose_audio_runs_on_past_the_picture_is_read_whole(clip, tmp_path):
    """The container's duration is its longest stream's: 2 s of picture with 2.5 s of sound
    read as 25 frames declared, and the 20 there as a file cut short ("video ended early
    after 20 of 25 frames"). An MP4's index gives its video track's own."""
    path, _ = clip
    av = _with_audio(path, tmp_path / "phone.mp4", (N + 5) / FPS)
    with VideoFileSource(av) as video:
        assert video.n_frames_declared == N
        frames = list(video)
    assert len(frames) == N
    assert not video.ended_early and video.stop_reason == "source ended"


def test_an_mp4_trimmed_without_reencoding_is_read_whole(tmp_path):
    """``ffmpeg -ss 1.3 -c copy`` keeps every sample from the key frame before the cut and hides
    those before it with an edit list, which the decoder follows: the samples stored (20) are
    not the frames there (7)."""
    import subprocess

    from kitsuke.sink.video import VideoWriter

    whole = tmp_path / "whole.mp4"
    with VideoWriter(whole, FPS, (W, H)) as video:  # x264's default: one key frame, at the start
        for crop in _pan(iio.imread(BASKETBALL)):
            video.write(np.ascontiguousarray(crop))
    trimmed = tmp_path / "trimmed.mp4"
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-y", "-ss", "1.3", "-i", str(whole),
                    "-c", "copy", str(trimmed)], check=True, capture_output=True, timeout=60)
    track = mp4.video_track(trimmed)
    assert track.samples == N and track.duration_s == pytest.approx(0.7, abs=0.05)
    with VideoFileSource(trimmed) as video:
        frames = list(video)
    assert video.n_frames_declared == len(frames) == 7
    assert not video.ended_early


def test_a_variable_rate_video_is_timed_at_the_rate_its_frames_come(tmp_path):
    """A phone's variable-rate clip (here 1 s at 30 fps, then 2 s at 10): ffmpeg hands the frames
    out at the stream's base rate (30), the slow part's repeated, and they were timed at the
    average (17.4 fps), so the 3 s came out as 5.2 s, its first second played over 1.7."""
    import subprocess

    vfr = tmp_path / "vfr.mp4"
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-y",
                    "-f", "lavfi", "-i", "testsrc=size=64x48:rate=30:duration=1",
                    "-f", "lavfi", "-i", "testsrc=size=64x48:rate=10:duration=2",
                    "-filter_complex", "[0][1]concat=n=2:v=1[v]", "-map", "[v]", "-fps_mode", "vfr",
                    "-c:v", "libx264", "-pix_fmt", "yuv420p", str(vfr)], check=True, capture_output=True, timeout=60)
    assert mp4.video_track(vfr).samples == 50  # 30 + 20 stored
    with VideoFileSource(vfr) as video:
        frames = list(video)
    assert video.fps == 30.0 and len(frames) == 90
    assert frames[-1].t_s + 1 / video.fps == pytest.approx(3.0, abs=1e-9)
    assert not video.ended_early


@pytest.mark.parametrize("rate, interlaced, header", [(25, True, "25 fps, 50 tbr"), (30, False, "25 fps, 60 tbr")])
def test_a_raw_h264_stream_is_timed_at_its_frame_rate(tmp_path, rate, interlaced, header):
    """A raw H.264 stream (no container) gives its timing as fields: ffmpeg reads its base rate
    as twice its frame rate, and its "25 fps" is a guess. Timed at the base rate it played twice
    as fast; decoded at it, every frame came twice."""
    import subprocess

    stream = tmp_path / "raw.h264"
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-y", "-f", "lavfi",
                    "-i", f"testsrc=size=64x48:rate={rate}:duration=2", "-c:v", "libx264", "-pix_fmt", "yuv420p",
                    *(["-flags", "+ildct+ilme", "-x264-params", "interlaced=1:tff=1"] if interlaced else []),
                    str(stream)], check=True, capture_output=True, timeout=60)
    probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(stream)],
                           capture_output=True, text=True, timeout=60, check=False).stderr
    assert header in probe  # what the stream says of itself
    with VideoFileSource(stream) as video:
        frames = list(video)
    assert video.fps == rate and len(frames) == 2 * rate


def test_a_phone_clip_turned_by_its_metadata_is_read_turned_and_says_nothing(tmp_path, caplog):
    """imageio-ffmpeg warned "The frame size for reading (64, 48) is different from the source
    frame size (48, 64)." on every such clip: ffmpeg turns it upright, as it should."""
    import logging
    import subprocess

    flat, turned = tmp_path / "flat.mp4", tmp_path / "turned.mp4"
    ffmpeg = imageio_ffmpeg.get_ffmpeg_exe()
    subprocess.run([ffmpeg, "-v", "error", "-y", "-f", "lavfi", "-i", "testsrc=size=64x48:rate=30:duration=0.2",
                    "-c:v", "libx264", "-pix_fmt", "yuv420p", str(flat)], check=True, capture_output=True, timeout=60)
    subprocess.run([ffmpeg, "-v", "error", "-y", "-display_rotation", "90", "-i", str(flat), "-c", "copy", str(turned)],
                   check=True, capture_output=True, timeout=60)
    with caplog.at_level(logging.WARNING), VideoFileSource(turned) as video:
        frames = list(video)
    assert video.size_px == (48, 64) and frames[0].image.shape == (64, 48, 3)
    assert not [r for r in caplog.records if r.name == "imageio_ffmpeg"], caplog.text


def test_a_matroska_file_with_sound_cut_short_ends_early(clip, tmp_path):
    """Matroska has no index of frames here: its duration (the longest stream's) is what a cut
    file is held to, sound or no sound."""
    path, _ = clip
    av = _with_audio(path, tmp_path / "av.mkv", N / FPS)
    cut = tmp_path / "cut.mkv"
    cut.write_bytes(av.read_bytes()[: av.stat().st_size * 6 // 10])
    with VideoFileSource(cut) as video:
        frames = list(video)
    assert 0 < len(frames) < N - 2
    assert video.ended_early and f"of {N} frames" in video.stop_reason


def test_truncated_video_without_index_is_refused(clip, tmp_path):
    # a plain MP4 (index at the end, as a crashed recorder leaves it) cut short
    crops = _pan(iio.imread(BASKETBALL))
    plain = _write(tmp_path / "plain.mp4", crops, FPS, faststart=False)
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(plain.read_bytes()[: int(plain.stat().st_size * 0.6)])
    with pytest.raises(KitsukeInputError, match="cannot read as video") as err:
        VideoFileSource(cut)
    assert str(cut) in str(err.value) and "\n" not in str(err.value)
    assert "an MP4 cut off before its end, or not an MP4" in str(err.value)  # said in kitsuke's words
    assert "probably interrupted" not in str(err.value)  # not imageio-ffmpeg's paragraph on recordings


@pytest.mark.parametrize("content, why", [(None, "no such file"), (b"garbage" * 100, ""), (b"", "empty file")])
def test_bad_video_file_names_it(tmp_path, content, why):
    path = tmp_path / "bad.mp4"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(KitsukeInputError, match=f"cannot read as video \\({why}") as err:
        VideoFileSource(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_video_closed_mid_way_says_stopped_and_iterates_once(clip):
    video = VideoFileSource(clip[0])
    it = iter(video)
    first = next(it)
    assert first.index == 0
    it.close()  # the consumer stops early
    assert video.stop_reason == "stopped" and not video.ended_early
    assert video._reader is None
    with pytest.raises(RuntimeError, match="only once"):
        iter(video)


# ----- camera


def test_missing_camera_raises_promptly():
    start = time.perf_counter()
    with pytest.raises(KitsukeInputError, match="no camera found") as err:
        CameraSource(99)
    assert time.perf_counter() - start < 3.0
    assert err.value.where == "camera 99"
    assert str(err.value).startswith("camera 99: no camera found")


def test_a_camera_that_never_finishes_opening_is_given_up_on(tmp_path):
    """A device that blocks in open (here a FIFO nobody writes) ends after ``open_timeout_s``."""
    import os

    fifo = tmp_path / "stuck"
    os.mkfifo(fifo)
    start = time.perf_counter()
    with pytest.raises(KitsukeInputError, match=r"no camera found \(opening did not finish within 1 s\)"):
        CameraSource(str(fifo), open_timeout_s=1.0)
    assert time.perf_counter() - start >= 1.0
    with contextlib.suppress(OSError):  # ENXIO: the reader thread is not in its open yet
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))  # its open gets its EOF, and it ends


def test_a_file_that_is_not_a_video_is_no_camera_and_says_so(tmp_path):
    path = tmp_path / "notes.mp4"
    path.write_text("not a video\n")
    with pytest.raises(KitsukeInputError, match="not a video OpenCV can read") as err:
        CameraSource(str(path))
    assert err.value.where == f"camera {path}"


def test_camera_over_a_video_file_yields_frames_then_stops(clip):
    path, crops = clip
    before = threading.active_count()
    cam = CameraSource(str(path))
    assert cam.size_px == (W, H)
    frames = list(cam)
    cam.close()
    assert [f.index for f in frames] == list(range(N))
    assert all(f.image.shape == (H, W, 3) for f in frames)
    for f in frames:
        assert _diff(f.image, crops[f.index]) < 4.0
    assert cam.stop_reason.startswith(f"camera stopped delivering frames after {N} frames")
    assert threading.active_count() == before


def test_camera_converts_bgr_to_rgb(colour_clip):
    with VideoFileSource(colour_clip) as video:
        reference = [f.image for f in video]
    with CameraSource(str(colour_clip)) as cam:
        frames = [f.image for f in cam]
    assert len(frames) == len(reference) == 8
    for got, want in zip(frames, reference):
        assert _diff(got, want) < 3.0
        assert _diff(got[..., ::-1], want) > 3 * _diff(got, want)  # channel order matters


def test_camera_keep_latest_drops_for_a_slow_consumer(clip):
    with CameraSource(str(clip[0]), keep_latest=True) as cam:
        frames = []
        for f in cam:
            frames.append(f)
            time.sleep(0.03)  # far slower than decoding 320x240
    indices = [f.index for f in frames]
    assert indices == sorted(set(indices))
    assert cam.dropped > 0 and len(frames) + cam.dropped == N


def test_rates_as_ffmpeg_prints_them_are_read_exactly():
    """ffmpeg prints 48000/1001 as 47.95: read as printed, a long clip lost a frame; a
    time-lapse's 0.0040 became 0 when taken for an NTSC rate."""
    from fractions import Fraction

    from kitsuke.source.frames import _rate

    assert _rate("47.95") == Fraction(48000, 1001) and _rate("29.97") == Fraction(30000, 1001)
    assert _rate("25") == 25 and _rate("13.24") == Fraction(1324, 100)
    assert _rate("0.0040") == Fraction(1, 250)


def test_a_files_kind_is_read_from_its_first_bytes(tmp_path, photos):
    """What ``image`` and ``video`` point the other way by, whatever the file's name."""
    import imageio.v3 as iio

    from kitsuke.sink.video import VideoWriter

    iio.imwrite(tmp_path / "a.bin", photos["basketball1"], extension=".jpg")
    iio.imwrite(tmp_path / "b.bin", photos["basketball1"], extension=".png")
    with VideoWriter(tmp_path / "c.mp4", 30.0, (64, 48)) as w:
        w.write(np.zeros((48, 64, 3), np.uint8))
    (tmp_path / "d.bin").write_bytes(b"BVH\nHIERARCHY")
    kinds = [kind_by_content(tmp_path / n) for n in ("a.bin", "b.bin", "c.mp4", "d.bin", "missing")]
    assert kinds == ["photo", "photo", "video", None, None]


def test_mp4_video_track_reads_the_index(clip, tmp_path):

    path, _ = clip
    assert mp4.video_track(path) == mp4.VideoTrack(N, pytest.approx(N / FPS))
    assert mp4.video_track(_with_audio(path, tmp_path / "av.mp4", 0.5)).samples == N  # audio shorter
    assert mp4.video_track(BASKETBALL) is None  # not an MP4
