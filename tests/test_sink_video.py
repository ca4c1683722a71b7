"""MP4 and PNG output: read back with the right frames, size and fps; complete or absent."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from kitsuke import mp4
from kitsuke.errors import KitsukeInputError
from kitsuke.mp4 import problem as mp4_problem
from kitsuke.sink.video import (
    PngFrameWriter,
    VideoWriter,
    h264_size_problem,
    probe_video,
    read_video_frames,
    write_png,
)


def frames(n: int, w: int = 96, h: int = 64) -> list[np.ndarray]:
    """Smooth frames (a moving gradient), which H.264 keeps closely."""
    yy, xx = np.mgrid[0:h, 0:w]
    out = []
    for i in range(n):
        r = (xx * 255 / w + 8 * i) % 256
        g = yy * 255 / h
        b = np.full_like(r, 40 + 10 * i)
        out.append(np.stack([r, g, b], -1).astype(np.uint8))
    return out


def test_mp4_reads_back_frame_count_size_fps_codec(tmp_path):
    path = tmp_path / "clip.mp4"
    written = frames(12)
    with VideoWriter(path, fps=24, size=(96, 64)) as video:
        for f in written:
            video.write(f)
    assert video.n_frames == 12
    info = probe_video(path)
    assert (info.n_frames, info.width_px, info.height_px) == (12, 96, 64)
    assert info.fps == pytest.approx(24.0)
    assert (info.codec, info.pix_fmt) == ("h264", "yuv420p")
    back = read_video_frames(path)
    assert back.shape == (12, 64, 96, 3)
    assert np.abs(back.astype(int) - np.stack(written)).mean() < 3
    data = path.read_bytes()
    assert data.index(b"moov") < data.index(b"mdat"), "faststart: index before the data"
    assert [p.name for p in tmp_path.iterdir()] == ["clip.mp4"]


def test_fractional_fps_and_rgba_frames(tmp_path):
    path = tmp_path / "ntsc.mp4"
    with VideoWriter(path, fps=30000 / 1001, size=(96, 64)) as video:
        for f in frames(5):
            video.write(np.dstack([f, np.full(f.shape[:2], 255, np.uint8)]))
    info = probe_video(path)
    assert info.n_frames == 5 and info.fps == pytest.approx(29.97, abs=0.01)


def test_exception_mid_write_leaves_no_file_and_keeps_an_old_one(tmp_path):
    path = tmp_path / "clip.mp4"
    with pytest.raises(RuntimeError, match="boom"), VideoWriter(path, 24, (96, 64)) as video:
        for i, f in enumerate(frames(6)):
            if i == 3:
                raise RuntimeError("boom")
            video.write(f)
    assert list(tmp_path.iterdir()) == []
    path.write_bytes(b"old")
    with pytest.raises(ValueError, match="frame must be"), VideoWriter(path, 24, (96, 64)) as video:
        video.write(frames(1)[0])
        video.write(np.zeros((10, 10, 3), np.uint8))  # wrong size
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.mp4"]


def test_an_mp4_cut_short_is_told_from_a_whole_one(tmp_path):
    path = tmp_path / "clip.mp4"
    with VideoWriter(path, fps=24, size=(96, 64)) as video:
        for f in frames(12):
            video.write(f)
    assert mp4_problem(path) is None
    data = path.read_bytes()
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(data[: len(data) // 2])
    assert "box runs past its end" in mp4_problem(cut)
    cut.write_bytes(data[:4])
    assert "ends inside a box header at byte 0" in mp4_problem(cut)


@pytest.mark.parametrize("frames, said", [
    (30, "clip.mp4: ffmpeg did not finish the video (it has no moov box); nothing written"),
    (2000, "clip.mp4: ffmpeg stopped at frame "),
])
def test_ffmpeg_stopped_by_a_full_disk_leaves_no_file_and_says_so(tmp_path, frames, said):
    """imageio-ffmpeg does not read ffmpeg's exit status: on a full disk (here a file-size
    limit, which ffmpeg meets as the same failed write) the video was renamed into place
    without its index and the command said "wrote", exit 0. Further on, ffmpeg gives up
    mid-way, and imageio-ffmpeg's error was a page (the command, an empty "stderr" heading)
    after a warning of its own."""
    code = textwrap.dedent(f"""
        import resource, signal, sys
        import numpy as np
        from kitsuke.errors import KitsukeInputError
        from kitsuke.sink.video import VideoWriter
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # inherited by ffmpeg: a failed write, not a kill
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))
        rng = np.random.default_rng(0)
        try:
            with VideoWriter({str(tmp_path / "clip.mp4")!r}, fps=30, size=(64, 48)) as video:
                for _ in range({frames}):  # noise: about 2 kB a frame, past the limit by frame 10
                    video.write(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8))
        except KitsukeInputError as err:
            print(err)
            sys.exit(2)
    """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert run.returncode == 2, (run.returncode, run.stdout, run.stderr)
    assert said in run.stdout and run.stdout.count("\n") == 1 and run.stderr == "", (run.stdout, run.stderr)
    assert list(tmp_path.iterdir()) == []


def test_ffmpegs_own_error_lines_are_kept_for_kitsukes_line(tmp_path):
    """ffmpeg writes to the standard error it inherits: on a full disk two lines of its own
    ("[out#0/mp4 @ 0x...] Error writing trailer: No space left on device") stood above
    kitsuke's (a tmpfs filled by hand; under a file-size limit ffmpeg fails silently). A
    frame libx264 cannot take makes it say why, nine lines, the first the cause."""
    import tempfile

    from kitsuke.sink.video import _first_line, _stderr_into

    child = ("import sys; sys.stderr.write('[out#0/mp4 @ 0x5a] Error writing trailer: No space left on device\\n"
             "[out#0/mp4 @ 0x5a] Error closing file: No space left on device\\n')")
    with tempfile.TemporaryFile() as log:
        with _stderr_into(log):
            subprocess.run([sys.executable, "-c", child], check=True)
        assert _first_line(log) == "Error writing trailer: No space left on device"
    with tempfile.TemporaryFile() as log:
        assert _first_line(log) == "" and _first_line(None) == ""
    # More frames than ffmpeg's reading thread queues ahead (8 packets): with 5, a loaded machine
    # let it take all five before it failed, and the error came at close, not at a frame (pytest -n 2).
    code = textwrap.dedent(f"""
        import sys
        import numpy as np
        from kitsuke.errors import KitsukeInputError
        from kitsuke.sink import video as video_module
        from kitsuke.sink.video import VideoWriter
        video_module.h264_size_problem = lambda w, h: None  # its own refusal of this size let through, for ffmpeg's
        try:
            with VideoWriter({str(tmp_path / "wide.mp4")!r}, fps=30, size=(65536, 2)) as video:
                for _ in range(200):
                    video.write(np.zeros((2, 65536, 3), np.uint8))
        except KitsukeInputError as err:
            print(err)
            sys.exit(2)
    """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert run.returncode == 2 and run.stderr == "", (run.stdout, run.stderr)
    assert "wide.mp4: ffmpeg stopped at frame " in run.stdout
    assert "; ffmpeg: invalid width x height (65536x2); nothing written" in run.stdout
    assert list(tmp_path.iterdir()) == []


def test_h264_size_problem_at_the_largest_frame():
    assert h264_size_problem(8192, 4352) is None  # level 6.2's MaxFS exactly
    assert "past H.264's largest frame" in h264_size_problem(8192, 4368)  # one macroblock row more
    assert "past H.264's largest frame" in h264_size_problem(16896, 16)  # few macroblocks, too wide
    assert h264_size_problem(16880, 16) is None
    assert "even" in h264_size_problem(97, 64)
    assert "even" in h264_size_problem(96, 63)
    assert "past H.264's largest frame" in h264_size_problem(8192, 4354)  # 272.1 macroblock rows: 273 counted


def test_bad_sizes_and_empty_video_are_refused(tmp_path):
    with pytest.raises(KitsukeInputError, match="even"):
        VideoWriter(tmp_path / "odd.mp4", fps=24, size=(97, 64))
    with pytest.raises(KitsukeInputError, match="fps"):
        VideoWriter(tmp_path / "z.mp4", fps=0, size=(96, 64))
    with pytest.raises(KitsukeInputError, match="big.mp4: video size 8192x8192 is past H.264's largest"):
        VideoWriter(tmp_path / "big.mp4", fps=24, size=(8192, 8192))
    with pytest.raises(KitsukeInputError, match="no frames"), VideoWriter(
        tmp_path / "empty.mp4", fps=24, size=(96, 64)
    ):
        pass
    with pytest.raises(RuntimeError, match="not open"):
        VideoWriter(tmp_path / "x.mp4", fps=24, size=(96, 64)).write(frames(1)[0])
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "junk.mp4").write_bytes(b"\x00" * 100)
    with pytest.raises(KitsukeInputError, match="junk.mp4"):
        probe_video(tmp_path / "junk.mp4")


def test_png_round_trip_and_numbered_frames(tmp_path):
    import imageio.v3 as iio

    img = frames(1)[0]
    rgba = np.dstack([img, np.arange(img.size // 3, dtype=np.uint8).reshape(img.shape[:2])])
    for name, a in (("rgb.png", img), ("rgba.png", rgba)):
        write_png(tmp_path / name, a)
        np.testing.assert_array_equal(iio.imread(tmp_path / name), a)
    with PngFrameWriter(tmp_path / "seq") as seq:
        for f in frames(3):
            seq.write(f)
    names = sorted(p.name for p in (tmp_path / "seq").iterdir())
    assert names == ["frame_00000.png", "frame_00001.png", "frame_00002.png"]
    with pytest.raises(ValueError):
        write_png(tmp_path / "bad.png", np.zeros((4, 4, 3), np.float32))
    assert not (tmp_path / "bad.png").exists()


def test_write_image_writes_the_format_its_suffix_names(tmp_path):
    import imageio.v3 as iio

    from kitsuke.sink.video import write_image

    img = np.zeros((32, 48, 3), np.uint8)
    img[:, 24:] = (200, 60, 30)
    write_image(tmp_path / "a.JPG", img)
    assert (tmp_path / "a.JPG").read_bytes()[:3] == b"\xff\xd8\xff"  # JPEG, not PNG under a .jpg name
    assert np.abs(iio.imread(tmp_path / "a.JPG").astype(int) - img).mean() < 3.0
    write_image(tmp_path / "b.png", img)
    assert np.array_equal(iio.imread(tmp_path / "b.png"), img)
    with pytest.raises(KitsukeInputError, match=r"c.gif: an image is written as .png, .jpg, .jpeg"):
        write_image(tmp_path / "c.gif", img)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.JPG", "b.png"]


@pytest.mark.parametrize("name", ["a.jpg", "b.png"])
def test_pictures_are_encoded_in_memory_then_written_by_python(tmp_path, monkeypatch, name):
    """Pillow's JPEG encoder writes to the file itself and lost a failed write: on a full disk
    (a 64 kB tmpfs) a truncated photo was renamed into place and the command said "wrote", exit
    0; PNG's printed a traceback after the line. Encoded to bytes, Python's own write raises."""
    import imageio.v3 as iio

    from kitsuke.sink.video import write_image

    seen = []
    real = iio.imwrite

    def imwrite(uri, *args, **kw):
        seen.append(uri)
        return real(uri, *args, **kw)

    monkeypatch.setattr(iio, "imwrite", imwrite)
    write_image(tmp_path / name, np.zeros((8, 8, 3), np.uint8))
    assert seen == ["<bytes>"] and (tmp_path / name).stat().st_size > 0


def test_a_video_is_not_written_under_a_picture_s_name(tmp_path):
    """dress_video('in.mp4', 'out.png', ...) wrote an MP4 named .png (the CLI refused it; the API did not)."""
    with pytest.raises(KitsukeInputError, match=r"a video is written as \.mp4, \.m4v, \.mov; name it so"):
        VideoWriter(tmp_path / "out.png", fps=24, size=(96, 64))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fps, meant", [(1 / (4 * 0.008333), 30.0), (1 / 0.0333333, 30.0), (1 / 0.008333, 120.0),
                                         (29.97, 30000 / 1001), (25.0, 25.0), (12.5, 12.5)])
def test_a_rate_read_from_six_digits_is_written_as_the_one_it_means(tmp_path, fps, meant):
    """render on the CMU walk (Frame Time 0.008333, every 4th frame: 30.0012 fps) wrote an MP4
    of 24991/833 fps, on a 30 fps clip 999991/33333."""
    from kitsuke.core.timing import rate_meant

    path = tmp_path / "rate.mp4"
    with VideoWriter(path, fps=fps, size=(32, 32)) as video:
        for _ in range(3):
            video.write(np.zeros((32, 32, 3), np.uint8))
    assert video.fps == meant and float(rate_meant(fps)) == meant
    track = mp4.video_track(path)  # the file's own timing (ffmpeg prints 29.97 for 30000/1001)
    assert track.samples / track.duration_s == pytest.approx(meant, rel=1e-9)


def test_write_image_goes_by_the_suffix_whatever_its_case(tmp_path):
    """b.PNG is a PNG and c.JPG a JPEG, by their first bytes."""
    from kitsuke.sink.video import write_image

    img = np.zeros((8, 8, 3), np.uint8)
    assert write_image(tmp_path / "b.PNG", img).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert write_image(tmp_path / "c.JPG", img).read_bytes()[:3] == b"\xff\xd8\xff"


@pytest.mark.parametrize("name", ["old.png", "old.jpg"])
def test_a_picture_that_fails_half_written_leaves_the_old_one(tmp_path, monkeypatch, name):
    """The disk fills half way through the bytes: the picture there before is as it was, and no
    temporary file is left beside it."""
    import errno
    from pathlib import Path

    from kitsuke.sink.video import write_image

    target = tmp_path / name
    target.write_bytes(b"the old picture")
    real = Path.write_bytes

    def half(self, data):
        real(self, data[: len(data) // 2])
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_bytes", half)
    with pytest.raises(OSError):
        write_image(target, np.full((64, 64, 3), 200, np.uint8))
    monkeypatch.undo()
    assert target.read_bytes() == b"the old picture" and [p.name for p in tmp_path.iterdir()] == [name]
