"""The runnable examples in examples/: each runs as a user would start it and prints what it claims."""

from __future__ import annotations

import re
import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest

from tests.paths import CLIPS, IMAGES, MOCAP, REPO


def _start(script: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / "examples" / script), *args], check=False,
                          capture_output=True, text=True, timeout=300, cwd=REPO)


def _run(script: str, *args: str) -> str:
    proc = _start(script, *args)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    return proc.stdout


def _outside_frames_and_move(written, source) -> tuple[int, int, float]:
    """A corrected BVH read back against its source clip: frames with a knee or ankle outside K
    (over the metrics' 1 cm), the source's, and how far the written legs moved from it, metres."""
    from kitsuke import load_profile, lower_body_from_motion, read_bvh
    from kitsuke.correction.metrics import VIOLATION_TOL_M, outside_m

    back = read_bvh(written)
    got, raw = (lower_body_from_motion(c.motion, c.mapping).positions_m for c in (back, source))
    assert got.shape == raw.shape
    profile = load_profile()
    n_got, n_raw = (int((outside_m(p, profile) > VIOLATION_TOL_M).sum()) for p in (got, raw))
    return n_got, n_raw, float(np.abs(got - raw).max())


def test_correct_bvh_puts_the_front_lift_inside_k_and_writes_a_bvh_that_reads_back(tmp_path):
    """The front lift breaks K raw and not corrected, and the BVH written is the corrected motion:
    read back, no frame outside K and the legs moved from the raw (the raw clip written passed,
    the file only read back for its frame count)."""
    from kitsuke import paper_clip

    out = _run("correct_bvh.py", "-o", str(tmp_path))
    none, paper = (re.search(rf"^{m}\s*: (\d+) of (\d+) frames outside K", out, re.MULTILINE) for m in ("none", "paper"))
    assert int(none.group(1)) > 0 and int(paper.group(1)) == 0  # the lift breaks K raw, not corrected
    n_back, n_raw, moved = _outside_frames_and_move(tmp_path / "corrected.bvh", paper_clip("front_lift"))
    assert n_raw == int(none.group(1)) and n_back == 0 and moved > 0.05, (n_raw, n_back, moved)


def test_correct_bvh_takes_a_shared_clip(tmp_path):
    """The Daz kick corrected from its file: the BVH written, read back, has no frame outside K,
    where the clip has many, and is not the input rewritten."""
    from kitsuke import read_bvh

    clip = next(p for p in CLIPS if p.stem == "cmu_135_04_front_kick_daz")
    out = _run("correct_bvh.py", str(clip), "-o", str(tmp_path))
    assert re.search(r"^paper: 0 of 1317 frames outside K", out, re.MULTILINE)
    raw_frames = re.search(r"^none : (\d+) of 1317 frames outside K", out, re.MULTILINE)
    n_back, n_raw, moved = _outside_frames_and_move(tmp_path / "corrected.bvh", read_bvh(clip))
    assert n_raw == int(raw_frames.group(1)) > 0 and n_back == 0 and moved > 0.05, (n_raw, n_back, moved)


def test_stream_equals_the_whole_clip_correction():
    out = _run("stream.py")
    m = re.search(r"(\d+) poses, (\d+) needed correcting.*stream equals the whole-clip correction", out)
    assert m and 0 < int(m.group(2)) < int(m.group(1))


def test_dress_clip_shows_the_leg_out_raw_and_in_corrected(tmp_path):
    out = _run("dress_clip.py", "--frames", "75", "-o", str(tmp_path))
    raw = re.search(r"^uncorrected: 75 frames, leg outside the cloth at worst ([\d.]+) cm", out, re.MULTILINE)
    fixed = re.search(r"^paper\s*: 75 frames, leg outside the cloth at worst ([\d.]+) cm", out, re.MULTILINE)
    assert float(raw.group(1)) > 10.0 and float(fixed.group(1)) < 0.5  # the paper's figure 5, measured
    for name in ("uncorrected", "paper"):
        assert iio.imread(tmp_path / f"{name}.png").ndim == 3


def test_dress_clip_tailors_the_kimono_to_a_tall_rig_when_asked(tmp_path):
    """The Character Creator clips' 1.9 m rig is refused by the komon as written; the refusal
    named tailor=True, which the script had no way to pass."""
    out = _run("dress_clip.py", str(MOCAP / "cmu_05_03_side_arabesque_cc.bvh"), "--tailor", "--frames", "5",
               "-o", str(tmp_path))
    assert re.search(r"^paper\s*: 5 frames", out, re.MULTILINE), out
    assert "correcting with profile komon-M" in out


def test_dress_clip_corrects_a_furisode_with_the_furisode_profile(tmp_path):
    """``--garment furisode`` was corrected with komon M's profile, saying nothing."""
    out = _run("dress_clip.py", "--garment", "furisode", "--frames", "2", "-o", str(tmp_path))
    assert "correcting with profile furisode-M" in out, out


def test_dress_photo_writes_the_comparison_and_refuses_a_file_that_is_no_image(tmp_path):
    photo = IMAGES / "basketball1.png"
    out = _run("dress_photo.py", str(photo), "-o", str(tmp_path / "p.png"))
    assert "wrote" in out
    h, w = iio.imread(photo).shape[:2]
    image = iio.imread(tmp_path / "p.png")
    assert image.shape[0] == h - h % 2 and image.shape[1] >= 2 * (w - w % 2)  # raw beside corrected
    proc = _start("dress_photo.py", str(REPO / "README.md"), "-o", str(tmp_path / "q.png"))
    assert proc.returncode == 2 and proc.stdout == "" and proc.stderr.count("\n") == 1 and "README.md" in proc.stderr
    assert not (tmp_path / "q.png").exists()


def test_acquire_profile_measures_a_profile_the_corrector_takes(tmp_path):
    from kitsuke import load_profile

    out = _run("acquire_profile.py", "--step-deg", "60", "-o", str(tmp_path))
    profile = load_profile(tmp_path / "profile.json")
    assert len(profile.knee.E_m) == 3 and not profile.provisional
    assert re.search(r"^front lift, measured profile: (\d+) of 181 frames outside K raw, 0 corrected", out, re.MULTILINE)
    assert iio.imread(tmp_path / "regions.png").ndim == 3


@pytest.mark.parametrize("script", ["correct_bvh.py", "stream.py", "dress_clip.py", "dress_photo.py", "acquire_profile.py"])
def test_every_example_says_what_it_does(script):
    proc = _start(script, "--help")
    assert proc.returncode == 0 and "usage:" in proc.stdout


@pytest.mark.parametrize("script, args", [
    ("correct_bvh.py", ("README.md",)),
    ("stream.py", ("README.md",)),
    ("dress_clip.py", ("README.md",)),
    ("acquire_profile.py", ("--body", "Q")),
])
def test_every_example_answers_bad_input_in_one_line(tmp_path, script, args):
    proc = _start(script, *args, "-o", str(tmp_path / "out")) if script != "stream.py" else _start(script, *args)
    assert proc.returncode == 2 and proc.stdout == "" and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith(script.removesuffix(".py") + ": ")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("script, expect", [
    ("correct_bvh.py", "corrected.bvh: {out} is a file, not a folder"),
    ("dress_clip.py", "{out}: exists and is not a folder"),
    ("acquire_profile.py", "{out}: exists and is not a folder"),
])
def test_an_output_folder_that_is_a_file_is_refused_before_the_work(tmp_path, script, expect):
    """One line and exit 2 before the clip is corrected, dressed or acquired (each had worked first,
    for minutes with acquire_profile --fine, and then failed): nothing printed of the work."""
    out = tmp_path / "a_file"
    out.write_text("kept")
    proc = _start(script, "-o", str(out))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert expect.format(out=out) in proc.stderr and proc.stdout == "", (proc.stderr, proc.stdout)
    assert out.read_text() == "kept" and sorted(tmp_path.iterdir()) == [out]
