"""Atomic writes: a temporary name beside the target, renamed when complete, removed on failure; strict JSON."""

from __future__ import annotations

import errno
import json
import os
import signal
import socket
import stat
import subprocess
import sys

import numpy as np
import pytest

from kitsuke.errors import KitsukeInputError
from kitsuke.sink.atomic import (
    atomic_path,
    check_output,
    staged_folder,
    write_json_atomic,
    write_text_atomic,
)


def test_the_temporary_is_beside_the_target_and_renamed_over_it(tmp_path):
    target = tmp_path / "out.json"
    with atomic_path(target) as tmp:
        assert tmp.parent == target.parent  # same folder: the rename cannot cross file systems
        assert tmp.name.startswith(".out.json.") and tmp.name.endswith(".part")
        assert tmp.exists() and not target.exists()  # nothing under the real name while writing
        tmp.write_bytes(b"complete")
    assert target.read_bytes() == b"complete"
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_the_result_is_readable_by_others(tmp_path):
    # mkstemp makes 0600 files; an output is 0644 whatever the umask
    target = tmp_path / "r.txt"
    write_text_atomic(target, "x")
    assert stat.S_IMODE(target.stat().st_mode) == 0o644


def test_a_write_failing_midway_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "report.json"
    target.write_text("old", encoding="utf-8")
    with pytest.raises(RuntimeError, match="disk gone"), atomic_path(target) as tmp, open(tmp, "wb") as fh:
        fh.write(b"half of the new cont")
        fh.flush()
        assert tmp.stat().st_size == 20  # the partial bytes are really on disk
        raise RuntimeError("disk gone")
    assert target.read_text(encoding="utf-8") == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["report.json"]


def test_a_failed_first_write_leaves_nothing(tmp_path):
    # A lone surrogate cannot be encoded as UTF-8: write_text fails after the temporary exists.
    with pytest.raises(UnicodeEncodeError):
        write_text_atomic(tmp_path / "new.txt", "abc \ud800 def")
    assert list(tmp_path.iterdir()) == []


def test_a_rename_that_fails_removes_the_temporary(tmp_path, monkeypatch):
    def refuse(src, dst):
        raise OSError(errno.EXDEV, "Invalid cross-device link")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(KitsukeInputError, match=r"notes.txt: cannot write here \(Invalid cross-device link\)"):
        write_text_atomic(tmp_path / "notes.txt", "text")
    assert list(tmp_path.iterdir()) == []


def test_a_folder_a_device_or_a_path_under_a_file_is_refused_before_anything_is_written(tmp_path):
    (tmp_path / "taken").mkdir()
    (tmp_path / "file.txt").write_text("mine")
    with pytest.raises(KitsukeInputError, match="taken: exists and is a folder"):
        write_text_atomic(tmp_path / "taken", "text")
    with pytest.raises(KitsukeInputError, match="is a file, not a folder"):
        write_text_atomic(tmp_path / "file.txt" / "x.json", "text")
    with pytest.raises(KitsukeInputError, match="the path is empty"):
        check_output("")
    with pytest.raises(KitsukeInputError, match="exists and is not a folder"):
        check_output(tmp_path / "file.txt", folder=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt", "taken"]
    assert (tmp_path / "file.txt").read_text() == "mine"


def test_a_device_is_never_renamed_over(tmp_path):
    """As root, os.replace over /dev/null would turn the device into a plain file."""
    with pytest.raises(KitsukeInputError, match="/dev/null: exists and is not a regular file"):
        write_text_atomic("/dev/null", "text")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert check_output(tmp_path, folder=True) == tmp_path and check_output(tmp_path / "new" / "x") == tmp_path / "new" / "x"
    assert list(tmp_path.iterdir()) == []  # the probe file removed, no folder made


def test_a_folder_that_takes_no_new_file_is_refused_before_the_work():
    """/proc lets root through its permission bits and refuses the file: correct, image and the
    benchmarks ran their whole job first, then failed at the write (a walkthrough)."""
    with pytest.raises(KitsukeInputError, match=r"^/proc/kitsuke_x.json: cannot write in /proc \("):
        check_output("/proc/kitsuke_x.json")
    with pytest.raises(KitsukeInputError, match=r"^/proc/kitsuke_out: cannot write in /proc \("):
        check_output("/proc/kitsuke_out", folder=True)


def test_missing_folders_are_made_and_text_is_utf8(tmp_path):
    target = tmp_path / "a" / "b" / "notes.txt"
    text = "着付け: komon, 0.5 m\n"
    write_text_atomic(target, text)
    assert target.read_bytes() == text.encode("utf-8")
    write_text_atomic(target, "second")  # an existing file is replaced whole
    assert target.read_text(encoding="utf-8") == "second"


def test_a_failed_write_removes_the_folders_made_for_it_and_no_others(tmp_path):
    with pytest.raises(RuntimeError), atomic_path(tmp_path / "a" / "b" / "out.mp4"):
        raise RuntimeError("no person in view")
    assert list(tmp_path.iterdir()) == []  # not a/b/ left behind
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "mine.txt").write_text("kept")
    with pytest.raises(RuntimeError), atomic_path(tmp_path / "a" / "b" / "c" / "out.mp4"):
        raise RuntimeError("interrupted")
    assert [p.name for p in tmp_path.rglob("*")] == ["a", "mine.txt"]  # a/ was there before


def test_a_failed_write_leaves_a_folder_that_was_there_under_another_spelling(tmp_path, monkeypatch):
    """``a/../b/out.mp4``: only ``a`` is made (``b`` was there, empty); a failure removes ``a`` alone."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "b").mkdir()
    with pytest.raises(RuntimeError), atomic_path("a/../b/out.mp4"):
        raise RuntimeError("no person in view")
    assert [p.name for p in tmp_path.iterdir()] == ["b"]


def test_a_staged_folder_that_fails_removes_the_folders_made_above_it(tmp_path):
    with pytest.raises(RuntimeError), staged_folder(tmp_path / "x" / "y" / "run"):
        raise RuntimeError("the preview failed")
    assert list(tmp_path.iterdir()) == []


def test_json_is_strict_with_non_finite_numpy_floats_as_null(tmp_path):
    """The benchmarks' figures are numpy floats; a NaN among them must not make the file unreadable."""
    path = tmp_path / "bench.json"
    write_json_atomic(path, {"ms": np.float64(4.5), "strain": np.float64("nan"), "rows": [(1, np.float64("-inf"))]},
                      indent=1)
    text = path.read_text(encoding="utf-8")
    back = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert back == {"ms": 4.5, "strain": None, "rows": [[1, None]]}
    assert text.splitlines()[1].startswith(' "ms"')  # the indent asked for


def test_json_that_cannot_be_written_leaves_nothing(tmp_path):
    path = tmp_path / "bench.json"
    with pytest.raises(TypeError):
        write_json_atomic(path, {"array": np.zeros(2)})  # arrays are not JSON: the caller converts
    assert list(tmp_path.iterdir()) == []


def test_a_staged_folder_moves_its_files_in_on_success_and_keeps_the_others(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "notes.txt").write_text("the user's")
    with staged_folder(out) as stage:
        write_text_atomic(stage / "summary.json", "{}")
        write_text_atomic(stage / "meshes" / "frame_00000.obj", "v 0 0 0")
        assert not (out / "summary.json").exists()  # nothing appears before the end
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()) == [
        "meshes/frame_00000.obj", "notes.txt", "summary.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # the stage is gone
    assert stat.S_IMODE((out / "summary.json").stat().st_mode) == 0o644


def test_a_staged_folder_replaces_an_earlier_runs_files_by_their_names_only(tmp_path):
    """frame_00060.obj of a run before is not left among this run's meshes; the user's files stay."""
    out = tmp_path / "run"
    out.mkdir()
    for name in ("frame_00000.obj", "frame_00060.obj", "notes.txt", "frame_00060.obj.bak"):
        (out / name).write_text("before")
    with staged_folder(out, replaces=("frame_*.obj",)) as stage:
        write_text_atomic(stage / "frame_00000.obj", "v 0 0 0")
    assert sorted(p.name for p in out.iterdir()) == ["frame_00000.obj", "frame_00060.obj.bak", "notes.txt"]
    assert (out / "frame_00000.obj").read_text() == "v 0 0 0"
    with pytest.raises(RuntimeError), staged_folder(out, replaces=("frame_*.obj",)):
        raise RuntimeError("a failed run replaces nothing")
    assert (out / "frame_00000.obj").read_text() == "v 0 0 0"


def test_a_staged_folder_removes_a_subfolder_its_replacing_emptied(tmp_path):
    """demo's tryon/ of a run with photos is not left, empty or not, after a run without."""
    out = tmp_path / "demo"
    (out / "tryon").mkdir(parents=True)
    (out / "tryon" / "messi5.png").write_text("before")
    (out / "keyframes").mkdir()
    (out / "keyframes" / "mine.txt").write_text("the user's")
    (out / "keyframes" / "front_lift_00090.png").write_text("before")
    (out / "keyframes" / "side_spread").mkdir()
    (out / "keyframes" / "side_spread" / "frame_00090.png").write_text("before")
    with staged_folder(out, replaces=("keyframes/*.png", "keyframes/*/frame_*.png", "tryon/*")) as stage:
        write_text_atomic(stage / "report.json", "{}")
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == ["keyframes", "keyframes/mine.txt", "report.json"]
    (out / "keyframes" / "mine.txt").unlink()
    (out / "keyframes" / "side_spread").mkdir()
    (out / "keyframes" / "side_spread" / "frame_00090.png").write_text("before")
    with staged_folder(out, replaces=("keyframes/*/frame_*.png",)):
        pass
    assert [p.name for p in out.iterdir()] == ["report.json"]  # two levels emptied, both gone


def test_a_staged_folder_replaces_nothing_through_a_symlink_out_of_it(tmp_path):
    photos = tmp_path / "photos"
    photos.mkdir()
    (photos / "mine.png").write_text("the user's only copy")
    out = tmp_path / "demo"
    out.mkdir()
    (out / "tryon").symlink_to(photos)
    with staged_folder(out, replaces=("tryon/*.png",)):
        pass
    assert (photos / "mine.png").read_text() == "the user's only copy"


def test_a_staged_folder_that_fails_leaves_nothing_of_the_run(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(RuntimeError), staged_folder(out) as stage:
        write_text_atomic(stage / "vertices.npz", "half of a run")
        raise RuntimeError("the preview failed")
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "preview.png").mkdir()  # a folder where a file will go: refused before any move
    with pytest.raises(KitsukeInputError, match="preview.png: exists and is a folder"), staged_folder(out) as stage:
        write_text_atomic(stage / "vertices.npz", "x")
        write_text_atomic(stage / "preview.png", "x")
    assert not (out / "vertices.npz").exists() and sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_a_staged_folder_behind_a_symlink_stages_inside_it(tmp_path):
    real = tmp_path / "elsewhere"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    with staged_folder(tmp_path / "link") as stage:
        assert stage.parent == tmp_path / "link"  # inside: the renames never cross file systems
        write_text_atomic(stage / "summary.json", "{}")
    assert [p.name for p in real.iterdir()] == ["summary.json"]


_KILLED_MIDWAY = """
import sys, time
from pathlib import Path
from kitsuke.sink.atomic import atomic_path, staged_folder
out = Path(sys.argv[1])
with staged_folder(out / "run") as stage, atomic_path(out / "clip.mp4") as tmp:
    (stage / "vertices.npz").write_bytes(b"half of a run")
    tmp.write_bytes(b"half of a video")
    print("written", flush=True)
    time.sleep(60)
"""


def test_what_a_killed_run_left_is_removed_by_the_next_and_nothing_else(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", _KILLED_MIDWAY, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "written"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    left = [p.name for p in (tmp_path / "run").iterdir()]
    assert len(left) == 1 and left[0].startswith(".kitsuke-stage.")  # SIGKILL: no clean-up ran
    assert len(list(tmp_path.glob(".clip.mp4.*.part"))) == 1
    others = [tmp_path / "run" / ".kitsuke-stage.another-host.1.abc", tmp_path / "run" / ".kitsuke-stage.notes"]
    for p in others:
        p.mkdir()
    mine = tmp_path / "run" / left[0].replace(f".{proc.pid}.", f".{os.getpid()}.")
    mine.mkdir()  # this (live) process's own
    with staged_folder(tmp_path / "run") as stage:
        (stage / "summary.json").write_text("{}")
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == sorted([*(p.name for p in others), mine.name, "summary.json"])
    write_text_atomic(tmp_path / "clip.mp4", "a whole video")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.mp4", "run"]


def test_a_long_legal_name_is_written_and_its_dead_runs_temporaries_removed(tmp_path):
    """A 250-character name is legal, but its temporary (the name, host, pid, a random part and
    .part) went past 255 bytes: "cannot write here (File name too long)"."""
    from kitsuke.sink.atomic import _temp_stem

    name = "a" * 246 + ".bvh"
    stem = _temp_stem(name)
    assert len(stem.encode()) < 100 and stem.startswith("a" * 80) and _temp_stem("clip.bvh") == "clip.bvh"
    assert _temp_stem("b" * 246 + ".bvh") != stem
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True,
                          check=True)
    left = tmp_path / f".{stem}.{socket.gethostname().replace('.', '-')}.{dead.stdout.strip()}.x1.part"
    left.write_text("half")
    write_text_atomic(tmp_path / name, "whole")
    assert [p.name for p in tmp_path.iterdir()] == [name] and (tmp_path / name).read_text() == "whole"


def test_a_full_disk_inside_a_write_names_the_output_not_its_temporary(tmp_path):
    """A buffer flushed to a full disk raises with no file name, or the hidden temporary's,
    which the user never gave; the error is re-raised naming the output, the file in a
    staged folder by its place in the output folder. Other errors pass as they were."""
    target = tmp_path / "out.png"
    with pytest.raises(OSError) as caught, atomic_path(target):
        raise OSError(errno.ENOSPC, "No space left on device")
    assert caught.value.errno == errno.ENOSPC and caught.value.filename == str(target)
    with pytest.raises(OSError) as caught, staged_folder(tmp_path / "plots") as stage:
        raise OSError(errno.EFBIG, "File too large", str(stage / "deep" / "floor.png"))
    assert caught.value.filename == str(tmp_path / "plots" / "deep" / "floor.png")
    other = tmp_path / "elsewhere.bin"
    with pytest.raises(OSError) as caught, atomic_path(target):
        raise OSError(errno.ENOSPC, "No space left on device", str(other))
    assert caught.value.filename == str(other)
    with pytest.raises(PermissionError) as caught, atomic_path(target) as tmp:
        raise PermissionError(errno.EACCES, "Permission denied", str(tmp))
    assert caught.value.filename != str(target)
    assert list(tmp_path.iterdir()) == []


def test_a_writers_own_temporary_inside_another_is_named_by_the_output(tmp_path):
    """``correct`` writes its BVH with ``write_bvh`` onto a temporary of its own: where that
    writer's temporary could not be made (no inode left), the line named the outer hidden
    temporary, ``.b.bvh.<host>.<pid>.<random>.part``."""
    target = tmp_path / "b.bvh"
    with pytest.raises(KitsukeInputError) as caught, atomic_path(target) as tmp, atomic_path(tmp):
        raise KitsukeInputError(str(tmp), "cannot write here (No space left on device)")
    assert caught.value.where == str(target) and caught.value.problem == "cannot write here (No space left on device)"
    with pytest.raises(KitsukeInputError) as caught, staged_folder(tmp_path / "plots") as stage:
        raise KitsukeInputError(str(stage / "heights.png"), "cannot write here (No space left on device)")
    assert caught.value.where == str(tmp_path / "plots" / "heights.png")
    with pytest.raises(KitsukeInputError) as caught, atomic_path(target):
        raise KitsukeInputError("in.bvh:12", "bad number")  # an input's error stays as it was
    assert caught.value.where == "in.bvh:12"
    assert list(tmp_path.iterdir()) == []


def test_a_staged_folder_never_writes_over_or_clears_a_file_the_run_reads(tmp_path):
    """``protect``: the run's own inputs. A file of the run landing on one refuses the whole move
    (nothing of the run lands, the input as it was); a ``replaces`` glob leaves one in place."""
    out = tmp_path / "out"
    out.mkdir()
    profile, old = out / "summary.json", out / "frame_00001.obj"
    profile.write_text("the user's profile")
    old.write_text("an input that looks like an earlier run's mesh")
    said = "is the file given as --profile, which this run would write over"
    with pytest.raises(KitsukeInputError, match=said), staged_folder(out, protect={profile: "--profile"}) as stage:
        (stage / "a.txt").write_text("run")
        (stage / "summary.json").write_text("run")
    assert sorted(p.name for p in out.iterdir()) == ["frame_00001.obj", "summary.json"]
    assert profile.read_text() == "the user's profile"
    with staged_folder(out, replaces=("frame_*.obj",), protect={old: "--garment"}) as stage:
        (stage / "frame_00000.obj").write_text("run")
    assert old.read_text().startswith("an input") and (out / "frame_00000.obj").read_text() == "run"

