"""Atomic writes: a temporary name beside the target, renamed when complete, removed on failure."""

from __future__ import annotations

import stat

import pytest

from kitsuke.sink.atomic import atomic_path, write_text_atomic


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


def test_a_rename_that_fails_removes_the_temporary(tmp_path):
    # The target is a folder: os.replace refuses, after the content was written.
    (tmp_path / "taken").mkdir()
    with pytest.raises(OSError):
        write_text_atomic(tmp_path / "taken", "text")
    assert [p.name for p in tmp_path.iterdir()] == ["taken"] and (tmp_path / "taken").is_dir()


def test_missing_folders_are_made_and_text_is_utf8(tmp_path):
    target = tmp_path / "a" / "b" / "notes.txt"
    text = "着付け: komon, 0.5 m\n"
    write_text_atomic(target, text)
    assert target.read_bytes() == text.encode("utf-8")
    write_text_atomic(target, "second")  # an existing file is replaced whole
    assert target.read_text(encoding="utf-8") == "second"
