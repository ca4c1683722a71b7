"""The try-on commands end to end, each in its own process: ``kitsuke image``, ``video``, ``live``."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest

from kitsuke.errors import KitsukeInputError
from kitsuke.sink.video import probe_video, read_video_frames
from kitsuke.source.frames import read_image
from tests.paths import IMAGES


def _kitsuke(*args, env=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "kitsuke", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})}, check=False)


def test_image_dresses_a_photo(tmp_path):
    out = tmp_path / "dressed.png"
    r = _kitsuke("image", IMAGES / "messi5.jpg", "-o", out, "--compare")
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip() == ""  # MediaPipe's start-up chatter is kept off the terminal
    assert "dressed (corrected;" in r.stdout
    # Both panels' legs measured: the kicking (left) leg out of the uncorrected kimono only.
    cm = [float(x) for x in re.findall(r"(?:left|right) ([0-9.]+) cm", r.stdout)]
    assert len(cm) == 4 and "; uncorrected: left" in r.stdout, r.stdout
    assert cm[0] < 1.0 < cm[2], r.stdout
    img = read_image(out).image
    assert img.shape == (342, 2 * 548, 3)  # uncorrected | corrected
    left, right = img[:, :548].astype(int), img[:, 548:].astype(int)
    assert np.abs(left - right).mean() > 1.0  # the two differ where the correction acted


@pytest.mark.parametrize("args, note", [
    (("--garment", "yukata", "--body", "L"), "acquired for komon on body M; this run dresses yukata on body L"),
    (("--garment", "yukata", "--body", "M", "--profile", "yukata-M"), None),
    (("--garment", "yukata"), None),  # yukata-M ships: it corrects with that one (it took komon M, and said so)
    (("--garment", "yukata", "--profile", "komon-M"), "acquired for komon on body M; this run dresses yukata on body M"),
])
def test_image_corrects_with_the_profile_asked_for_and_says_when_it_is_anothers(tmp_path, args, note):
    """image, video and live corrected with komon M whatever was dressed, and said nothing
    (render says so); they now take --profile, as render does."""
    r = _kitsuke("image", IMAGES / "messi5.jpg", "-o", tmp_path / "y.png", *args)
    assert r.returncode == 0, r.stderr
    if note is None:
        assert r.stderr.strip() == ""
    else:
        assert r.stderr.count("\n") == 1 and note in r.stderr and r.stderr.startswith("kitsuke: note: ")


def test_image_takes_tailor_as_simulate_and_render_do(tmp_path):
    """A garment too small for the person said to use --tailor, which image, video and live
    lacked; it now reaches their cloth: the same photo refused with the hint, then tailored
    (basketball1's player is measured under 1.60 m, so the cut shrinks and is still refused,
    with the tailored message)."""
    from pathlib import Path

    import kitsuke

    toml = (Path(kitsuke.__file__).parent / "cloth" / "data" / "komon.toml").read_text()
    small = tmp_path / "small.toml"  # a 110 cm hem, each field in range
    widths = {"ushiro_haba_cm": 24, "mae_haba_cm": 19, "okumi_haba_cm": 12}
    small.write_text(re.sub(r"(?m)^(ushiro_haba_cm|mae_haba_cm|okumi_haba_cm) = .*$",
                            lambda m: f"{m.group(1)} = {widths[m.group(1)]}", toml))
    for args, said in (((), "(--tailor, or tailor=True from Python, cuts it"),
                       (("--tailor",), "(cut to the body's height already")):
        r = _kitsuke("image", IMAGES / "basketball1.png", "-o", tmp_path / "y.png", "--garment", small, *args)
        assert r.returncode != 0 and "garment too small for the body" in r.stderr and said in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.toml"]


def test_debug_draws_the_uncorrected_panels_skeleton_red(tmp_path):
    """The uncorrected panel's corrected skeleton is its raw one: drawn green over the red,
    where the help says raw is red."""
    out = tmp_path / "debug.png"
    r = _kitsuke("image", IMAGES / "messi5.jpg", "-o", out, "--compare", "--debug")
    assert r.returncode == 0, r.stderr
    img = read_image(out).image.astype(int)
    left, right = img[:, :548], img[:, 548:]

    def count(panel, colour):
        return int((np.abs(panel - np.array(colour)).max(axis=2) == 0).sum())

    red, green = (230, 60, 60), (40, 200, 90)
    assert count(left, red) > 200 and count(left, green) == 0
    assert count(right, green) > 200 and count(right, red) > 0  # the raw legs beside the corrected


@pytest.mark.parametrize("case", ["nobody", "missing", "garbage", "upside down", "turned", "wide"])
def test_image_bad_input_is_one_line_and_no_file(tmp_path, case):
    """A photo upside down or on its side was "dressed", the kimono across the body, exit 0."""
    import imageio.v3 as iio

    src = tmp_path / "in.png"
    if case == "nobody":
        iio.imwrite(src, np.full((240, 320, 3), 128, np.uint8))
    elif case == "garbage":
        src.write_bytes(b"not an image at all")
    elif case == "wide":  # messi5 the full height of a strip 6.4 times as wide: the model's square shrinks him
        photo = read_image(IMAGES / "messi5.jpg").image
        h = photo.shape[0] // 2 * 2
        strip = np.full((h, int(6.4 * h), 3), 128, np.uint8)
        strip[:, :photo.shape[1]] = photo[:h]
        iio.imwrite(src, strip)
    elif case in ("upside down", "turned"):
        photo = read_image(IMAGES / "basketball1.png").image
        iio.imwrite(src, np.ascontiguousarray(photo[::-1, ::-1] if case == "upside down" else np.rot90(photo, -1)))
    out = tmp_path / "out.png"
    r = _kitsuke("image", src, "-o", out)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.count("\n") == 1 and str(src) in r.stderr, r.stderr
    said = {"nobody": "no person found", "upside down": "the person is upside down in the picture; turn the "
            "picture upright first", "turned": "on their side in the picture (turned 90 degrees clockwise)",
            "missing": "cannot read as an image (no such file)",
            "garbage": "cannot read as an image (not a picture format",
            "wide": "where a person at most 342 px tall is small; crop the picture nearer the person)"}
    assert said[case] in r.stderr, r.stderr
    assert not out.exists() and not list(tmp_path.glob(".*.part"))


@pytest.mark.slow  # over 10 s
def test_video_gives_one_frame_per_input_frame(tmp_path, person_video):
    src, frames_in = person_video
    out = tmp_path / "dressed.mp4"
    r = _kitsuke("video", src, "-o", out)
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip() == ""  # TensorFlow Lite's start-up line was flushed at exit once
    info = probe_video(out)
    assert (info.n_frames, info.width_px, info.height_px) == (40, 240, 240)
    frames_out = read_video_frames(out)
    diff = np.abs(frames_out.astype(int) - frames_in.astype(int)).mean(axis=(1, 2, 3))
    # Dressed from the first frame: the calibration is done on the first frames, read ahead (it
    # took the first 15 frames of the video, written undressed and labelled "calibrating").
    assert diff[:24].min() > 5.0, diff
    assert diff[25:30].max() < 3.0, diff  # the bare wall: the frame as it was, with no label on it
    assert diff[35:].min() > 5.0, diff  # MediaPipe finds him again within a few frames
    undressed = int(re.search(r", ([0-9]+) not dressed \(no person in view: \1 frames\)", r.stdout).group(1))
    assert 6 <= undressed <= 10, r.stdout
    r = _kitsuke("video", src, "-o", tmp_path / "compare.mp4", "--compare")
    assert r.returncode == 0, r.stderr
    assert probe_video(tmp_path / "compare.mp4").width_px == 480


@pytest.mark.parametrize("sound_s", [2.0, 0.5])
def test_video_keeps_its_sound(tmp_path, person_video, sound_s):
    """The dressed video had no sound track, and nothing said so. Sound shorter than the picture
    (1.33 s; phone clips' often ends a few ms first) is padded: cut at the shorter, it dropped
    the last frames, or stopped ffmpeg."""
    import subprocess

    import imageio_ffmpeg

    from kitsuke.source.frames import VideoFileSource

    src, frames_in = person_video
    with_sound = tmp_path / "with_sound.mp4"
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-y", "-i", str(src), "-f", "lavfi",
                    "-i", f"sine=frequency=440:sample_rate=44100:duration={sound_s}", "-map", "0:v", "-map", "1:a",
                    "-c:v", "copy", "-c:a", "aac", str(with_sound)], check=True, capture_output=True, timeout=60)
    out = tmp_path / "dressed.mp4"
    r = _kitsuke("video", with_sound, "-o", out)
    assert r.returncode == 0, r.stderr
    with VideoFileSource(out) as video:
        assert video.has_audio and video.n_frames == len(frames_in)
    with VideoFileSource(src) as video:  # the fixture's own has none, as a camera's recording
        assert not video.has_audio


def test_an_odd_sized_video_is_said_to_be_cropped(tmp_path, person_video):
    """641 x 479 came out 640 x 478 without a word (here 239 x 239)."""
    import subprocess

    import imageio_ffmpeg

    src, _ = person_video
    odd = tmp_path / "odd.mp4"
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-y", "-i", str(src), "-vf", "format=yuv444p,crop=239:239:0:0",
                    "-c:v", "libx264", "-pix_fmt", "yuv444p", str(odd)], check=True, capture_output=True, timeout=60)
    r = _kitsuke("video", odd, "-o", tmp_path / "dressed.mp4")
    assert r.returncode == 0, r.stderr
    assert f"kitsuke: note: {odd}: 239x239 written as 238x238 (H.264 needs even sides" in r.stderr, r.stderr
    r = _kitsuke("video", src, "-o", tmp_path / "even.mp4")
    assert "note:" not in r.stderr, r.stderr


def test_live_without_a_camera_is_one_line():
    r = _kitsuke("live", "--camera", "7", timeout=60)
    assert r.returncode == 2
    assert r.stderr.startswith("kitsuke: camera 7: no camera found") and r.stderr.count("\n") == 1, r.stderr


def test_live_on_a_file_that_is_not_a_video_is_one_line(tmp_path):
    src = tmp_path / "notes.mp4"
    src.write_text("not a video\n")
    r = _kitsuke("live", "--camera", src, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr  # no "[mov,mp4,...] moov atom not found"
    assert f"{src}: cannot read as video" in r.stderr


@pytest.mark.parametrize("name, how", [("basketball1.png", ""), ("basketball1_photo.mp4", " (by its content)")])
def test_live_on_a_photo_is_pointed_to_image(tmp_path, name, how):
    """A photo played as the camera showed one frame, calibrating, and exited 0 (a walkthrough)."""
    import shutil

    src = tmp_path / name
    shutil.copy(IMAGES / "basketball1.png", src)
    r = _kitsuke("live", "--camera", src, "--record", tmp_path / "r.mp4", timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert f"--camera {src}: is a photo{how}, not a video; `kitsuke image` dresses a photo" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_live_does_not_record_over_the_file_it_plays(tmp_path, person_video):
    import shutil

    src = tmp_path / "in.mp4"
    shutil.copy(person_video[0], src)
    before = src.read_bytes()
    r = _kitsuke("live", "--camera", src, "--record", tmp_path / "." / "in.mp4", timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "is the input itself" in r.stderr, r.stderr
    assert src.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["in.mp4"]


def test_live_refuses_a_negative_camera_index():
    r = _kitsuke("live", "--camera=-1", timeout=60)
    assert r.returncode == 2 and r.stderr.strip() == "kitsuke: --camera -1: a camera index is 0 or more", r.stderr


_LIVE = """
import sys
from kitsuke.live.app import TryOnOptions, run_live
stats = run_live(sys.argv[1], TryOnOptions(mirror=True), show_stats=True, record=sys.argv[2], visible=False,
                 keys=["c", "c", "g", "p", "d", "f", "m", "s"], screenshot_dir=sys.argv[3])
print(stats.frames_in, stats.frames_out, stats.dropped, stats.skipped_at_source, round(stats.wall_s, 3), stats.stop_reason)
"""


def test_live_mirror_runs_until_the_camera_stops(tmp_path, person_video, display):
    """A video file stands in for the camera, played at its own rate; it ends (the camera stops):
    the run ends cleanly, the recording is complete, the keys did what they say."""
    src, _ = person_video
    rec = tmp_path / "rec.mp4"
    r = subprocess.run([sys.executable, "-c", _LIVE, str(src), str(rec), str(tmp_path)], capture_output=True,
                       text=True, timeout=300, env={**os.environ, "DISPLAY": display}, check=False)
    assert r.returncode == 0, r.stderr[-3000:]
    frames_in, frames_out, dropped, skipped, wall_s, *reason = r.stdout.split()
    # every frame taken or, late by a frame period, skipped as a camera's would be: how many
    # is the machine's load (none here, usually; 11 of 40 once in a clean-clone CI run)
    assert int(frames_in) + int(skipped) == 40 and int(frames_in) > 0
    assert int(frames_out) + int(dropped) == int(frames_in) and int(frames_out) > 0
    assert " ".join(reason) == "source ended"  # the file played to its end
    assert float(wall_s) >= 39 / 30  # at its own rate: its last frame not before 1.3 s
    # capture time kept: a dropped frame repeats the one before, up to the last frame shown
    assert int(frames_out) <= probe_video(rec).n_frames <= 40
    assert len(list(tmp_path.glob("kitsuke_*.png"))) == 1  # the screenshot key


def test_live_that_dresses_no_frame_says_why(tmp_path, person_video, display):
    """A garment too small for the person: every frame undressed, the reason on the picture only
    (cut at its edge), exit 0 and nothing said (a walkthrough); now a line on stderr says why."""
    from pathlib import Path

    import kitsuke

    toml = (Path(kitsuke.__file__).parent / "cloth" / "data" / "komon.toml").read_text()
    small = tmp_path / "small.toml"
    widths = {"ushiro_haba_cm": 22, "mae_haba_cm": 16, "okumi_haba_cm": 10}  # a 96 cm hem: each field in range
    small.write_text(re.sub(r"(?m)^(ushiro_haba_cm|mae_haba_cm|okumi_haba_cm) = .*$",
                            lambda m: f"{m.group(1)} = {widths[m.group(1)]}", toml))
    r = _kitsuke("live", "--camera", person_video[0], "--garment", small, "--max-frames", 25,
                 env={"DISPLAY": display})
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.startswith("kitsuke live: "), r.stdout  # the note on the garment's cut, then this line
    said = r.stderr.strip().splitlines()[-1]
    assert said.startswith("kitsuke: live: no frame was dressed (") and " frames" in said, r.stderr


_FAILS_MID_STREAM = """
import sys
from kitsuke.live import pipeline
from kitsuke.live.app import TryOnOptions, dress_video
calls = [0]
real = pipeline.TryOn.draw
def failing(self, *args):
    calls[0] += 1
    if calls[0] == 20:
        raise RuntimeError("stage B failed on purpose")
    return real(self, *args)
pipeline.TryOn.draw = failing
try:
    dress_video(sys.argv[1], sys.argv[2], TryOnOptions(), progress=False)
except RuntimeError as exc:
    print("raised:", exc)
"""


def test_video_failing_mid_stream_leaves_no_file(tmp_path, person_video):
    src, _ = person_video
    out = tmp_path / "dressed.mp4"
    r = subprocess.run([sys.executable, "-c", _FAILS_MID_STREAM, str(src), str(out)], capture_output=True,
                       text=True, timeout=300, check=False)
    assert r.returncode == 0 and "raised: stage B failed on purpose" in r.stdout, r.stderr[-2000:]
    assert not out.exists() and not list(tmp_path.glob(".*.part"))


def test_the_try_on_corrects_with_the_profile_it_is_given(gl_context):
    """--profile reached only the note that names the profile; the corrector is what must take it."""
    from kitsuke.live.app import Dresser, TryOnOptions

    dresser = Dresser(TryOnOptions(compare=True, profile="komon-L"), ctx=gl_context)
    try:
        assert dresser.corrected.profile.name == "komon-L" and dresser.raw.profile.name == "komon-L"
    finally:
        dresser.close()
    dresser = Dresser(TryOnOptions(), ctx=gl_context)
    try:
        assert dresser.corrected.profile.name == "komon-M"  # the default
    finally:
        dresser.close()


def test_the_live_keys(tmp_path, gl_context, capsys, photos, observations):
    """Each live key does what it names, not only its flag. c must swap the corrected panel's
    corrector too: a flag flipped over the old corrector went on correcting with "correction off"
    on screen. g must cut the new garment's cloth: the old one's cloth went on under the new name.
    p must put the next pattern's texture on: a new look of the garment's own pattern changed
    nothing on screen. The raw panel never corrects."""
    from kitsuke.live.app import PATTERNS, Dresser, LiveState, TryOnOptions, _on_key
    from kitsuke.render.scene import Look

    dresser = Dresser(TryOnOptions(compare=True), ctx=gl_context)
    state = LiveState(screenshot_dir=tmp_path)
    image = np.zeros((8, 8, 3), np.uint8)
    h, w = photos["basketball1"].shape[:2]
    try:
        assert dresser.calibrate([observations["basketball1"]] * 15, w, h)
        dresser.step(photos["basketball1"], 0.0, observations["basketball1"])  # the komon's cloth cut
        assert dresser.corrected.sim.garment.name == dresser.raw.sim.garment.name == "komon"
        assert dresser.corrected._corrector.name == "paper" and dresser.raw._corrector.name == "none"
        _on_key("c", dresser, state, image)
        assert dresser.corrected.correct is False and dresser.raw.correct is False  # the raw one stays raw
        assert dresser.corrected._corrector.name == "none" and dresser.raw._corrector.name == "none"
        _on_key("c", dresser, state, image)
        assert dresser.corrected.correct is True and dresser.raw.correct is False
        assert dresser.corrected._corrector.name == "paper" and dresser.raw._corrector.name == "none"
        _on_key("g", dresser, state, image)
        assert dresser.corrected.garment.name == dresser.raw.garment.name == "furisode"
        assert dresser.corrected.sim is None and dresser.raw.sim is None  # cut again on the next frame
        furisode = dresser.corrected.garment
        assert PATTERNS[1] is not None and PATTERNS[1] != furisode.pattern  # p shows another pattern
        look = dresser.corrected.look
        _on_key("p", dresser, state, image)
        assert state.pattern == 1 and dresser.corrected.look is not look
        wanted = Look.of(furisode, PATTERNS[1]).kimono.pattern
        for t in dresser.tryons():
            assert np.array_equal(t.look.kimono.pattern, wanted)
            assert not np.array_equal(t.look.kimono.pattern, look.kimono.pattern)
        for key, flag in (("d", "debug"), ("m", "mirror")):
            before = getattr(dresser.corrected, flag)
            _on_key(key, dresser, state, image)
            assert getattr(dresser.corrected, flag) is not before and getattr(dresser.raw, flag) is not before
        _on_key("f", dresser, state, image)
        assert state.stats
        assert dresser.corrected.fit is not None and dresser.raw.rig is not None
        _on_key("r", dresser, state, image)
        assert dresser.corrected.fit is None and dresser.raw.fit is None and dresser.raw.rig is None
        _on_key("s", dresser, state, image)
        assert len(list(tmp_path.glob("kitsuke_*.png"))) == 1
        state.screenshot_dir = tmp_path / "kitsuke_missing" / "deeper"
        (tmp_path / "kitsuke_missing").write_text("a file, not a folder")
        _on_key("s", dresser, state, image)  # cannot be written: one line, the run goes on
        assert "screenshot not written" in capsys.readouterr().err
    finally:
        dresser.close()


def test_video_with_no_person_on_any_frame_is_one_line_and_no_file(tmp_path):
    from kitsuke.sink.video import VideoWriter

    src = tmp_path / "empty_room.mp4"
    with VideoWriter(src, 30.0, (160, 120)) as w:
        for k in range(8):
            w.write(np.full((120, 160, 3), 100 + 10 * k, np.uint8))
    out = tmp_path / "dressed.mp4"
    r = _kitsuke("video", src, "-o", out)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.strip().splitlines()[-1] == f"kitsuke: {src}: no person in view in any of its 8 frames"
    assert not out.exists() and not list(tmp_path.glob(".*.part"))


def test_a_video_of_a_person_upside_down_is_not_dressed(tmp_path, person_video):
    """An upside-down video was dressed, an upright kimono over the inverted man, exit 0, where
    ``image`` refused the same frame (a new-user walkthrough): its frames are "not upright"."""
    from kitsuke.sink.video import VideoWriter

    _, decoded = person_video
    src = tmp_path / "upside_down.mp4"
    with VideoWriter(src, 30.0, (240, 240)) as w:
        for f in decoded[:20]:
            w.write(np.ascontiguousarray(f[::-1, ::-1]))
    out = tmp_path / "dressed.mp4"
    r = _kitsuke("video", src, "-o", out)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.strip().splitlines()[-1] == (
        f"kitsuke: {src}: could not dress the person on any of its 20 frames (the person is not upright in the "
        "picture (upside down or on their side): 20 frames); nothing written"), r.stderr
    assert not out.exists() and not list(tmp_path.glob(".*.part"))


@pytest.mark.parametrize("n", [10, 1])
def test_a_video_shorter_than_the_calibration_is_dressed_on_every_frame(tmp_path, person_video, n):
    """The standing man's first 10 frames (or one): calibration takes 15 frames, so no frame was
    dressed and the command refused the clip ("calibrating ..., on 10"); now it calibrates on
    the frames the clip has, read ahead."""
    from kitsuke.sink.video import VideoWriter

    _, decoded = person_video
    src = tmp_path / "short.mp4"
    with VideoWriter(src, 30.0, (240, 240)) as w:
        for f in decoded[:n]:
            w.write(f)
    out = tmp_path / "dressed.mp4"
    r = _kitsuke("video", src, "-o", out)
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert "not dressed" not in r.stdout, r.stdout
    diff = np.abs(read_video_frames(out).astype(int) - read_video_frames(src).astype(int)).mean(axis=(1, 2, 3))
    assert diff.shape == (n,) and diff.min() > 5.0, diff


@pytest.mark.parametrize("name, content, command, said", [
    ("standing.png", "photo", "video", "is a photo, not a video; `kitsuke image` dresses a photo"),
    ("standing.mp4", "video", "image", "is a video, not a photo; `kitsuke video` dresses a video"),
    # named as the other (a walkthrough): a one-frame MP4 written, exit 0; "not a picture format"
    ("standing_photo.mp4", "photo", "video", "is a photo (by its content), not a video; `kitsuke image` dresses a photo"),
    ("standing_video.png", "video", "image", "is a video (by its content), not a photo; `kitsuke video` dresses a video"),
])
def test_a_photo_given_to_video_is_pointed_to_image_and_a_video_to_video(tmp_path, person_video, name, content,
                                                                          command, said):
    """A photo read as a clip of one frame, which the calibration never got past ("on any of
    its 1 frames"); a video given to ``image`` was read whole and called "not an image array"."""
    import shutil

    import imageio.v3 as iio

    path, decoded = person_video
    src = tmp_path / name
    if content == "photo":
        iio.imwrite(src, decoded[0], extension=".png")
    else:
        shutil.copy(path, src)
    r = _kitsuke(command, src, "-o", tmp_path / ("dressed.mp4" if command == "video" else "dressed.png"))
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.strip().splitlines()[-1] == f"kitsuke: {src}: {said}"
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_a_recording_holds_the_frame_before_over_dropped_frames(tmp_path):
    """Frames 2 and 3 dropped: the recording shows frame 1 there, then frame 4 at its own
    time (the new frame was repeated over the gap, shown before it was captured)."""
    from kitsuke.live.app import _CaptureTimeRecording
    from kitsuke.sink.video import VideoWriter

    path = tmp_path / "rec.mp4"
    with VideoWriter(path, 30.0, (32, 32)) as writer:
        recording = _CaptureTimeRecording(writer)
        for index in (1, 4, 5):  # frame 0 dropped too: the first held before it
            recording.add(index, np.full((32, 32, 3), 40 * index, np.uint8))
    grey = read_video_frames(path).reshape(6, -1).mean(axis=1)
    np.testing.assert_allclose(grey, [40, 40, 40, 40, 160, 200], atol=3)


def test_a_truncated_video_is_refused_unless_partial(tmp_path, person_video):
    src, _ = person_video
    data = src.read_bytes()
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(data[: len(data) * 6 // 10])  # the index is at the front: the first frames decode
    out = tmp_path / "dressed.mp4"
    r = _kitsuke("video", cut, "-o", out)
    assert r.returncode == 2, (r.stdout, r.stderr)
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith(f"kitsuke: {cut}: video ended early after ") and "nothing written (--partial" in line, line
    assert not out.exists() and not list(tmp_path.glob(".*.part"))
    r = _kitsuke("video", cut, "-o", out, "--partial")
    assert r.returncode == 0, r.stderr
    n = probe_video(out).n_frames
    assert 0 < n < 40 and f"video ended early after {n} of 40 frames" in r.stderr, (n, r.stderr)


@pytest.mark.parametrize("args, expect", [
    (("--fov-deg", "0"), "--fov-deg 0: the field of view must be 10-150 degrees"),
    (("--pattern", "paisley"), "pattern paisley: not a pattern"),
])
def test_image_bad_option_is_one_line_before_anything_runs(tmp_path, args, expect):
    out = tmp_path / "out.png"
    r = _kitsuke("image", IMAGES / "messi5.jpg", "-o", out, *args)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and expect in r.stderr, r.stderr
    assert not out.exists()


def test_a_photo_cut_off_above_the_knees_is_refused_not_guessed(tmp_path):
    """MediaPipe still places legs it cannot see; a photo is dressed only with its legs in view."""
    import imageio.v3 as iio

    src = tmp_path / "top_half.png"
    iio.imwrite(src, read_image(IMAGES / "messi5.jpg").image[:170])  # the knees and feet cut off
    out = tmp_path / "out.png"
    r = _kitsuke("image", src, "-o", out)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert f"{src}: could not dress the person (the legs are not in view" in r.stderr
    assert not out.exists()


def test_kitsuke_live_says_what_it_took_and_what_the_source_skipped(person_video, display):
    """The closing line counts frames shown, dropped by the pipeline and skipped by the source."""
    import re

    r = _kitsuke("live", "--camera", person_video[0], "--max-frames", "5", env={"DISPLAY": display})
    assert r.returncode == 0, r.stderr[-3000:]
    said = re.search(r"kitsuke live: (\d+) frames, [0-9.]+ fps, (\d+) dropped, (\d+) skipped by the source", r.stdout)
    assert said and int(said.group(1)) == 5, r.stdout
    assert int(said.group(1)) + int(said.group(2)) + int(said.group(3)) <= 40
    assert r.stdout.rstrip().endswith("; stopped at --max-frames 5")  # was "; stopped", as by a key


def test_a_video_or_recording_not_named_mp4_is_refused_before_anything_opens(tmp_path):
    """dress_video wrote MP4 bytes to out.png (the API), and both checked the name only once the
    source, MediaPipe and the read-ahead (or the camera and the window) were open."""
    from kitsuke.live.app import TryOnOptions, dress_video, run_live

    missing = tmp_path / "not_there.mp4"  # a source that would fail to open, if anything opened it
    for call in (lambda: dress_video(missing, tmp_path / "out.png", TryOnOptions(), progress=False),
                 lambda: run_live(7, TryOnOptions(), record=tmp_path / "rec.png", visible=False)):
        with pytest.raises(KitsukeInputError, match=r"a video is written as \.mp4, \.m4v, \.mov; name it so"):
            call()
    assert list(tmp_path.iterdir()) == []


def test_a_photos_legs_out_of_the_kimono_are_named_on_its_panel():
    """messi5's corrected panel showed a bare leg below the skirt with only "corrected" above it:
    the legs further than 1 cm out are named as the command prints them; a stream's (NaN) are not."""
    from kitsuke.live.app import _labelled
    from kitsuke.live.pipeline import TryOnFrame
    from kitsuke.render.clip import label

    img = np.full((342, 548, 3), 90, np.uint8)
    photo = TryOnFrame(img, "dressed", legs_outside_m=(0.004, 0.283))
    np.testing.assert_array_equal(_labelled(photo, "corrected"), label(img, "corrected - right leg 28 cm out"))
    stream = TryOnFrame(img, "dressed")
    np.testing.assert_array_equal(_labelled(stream, "corrected"), label(img, "corrected"))
