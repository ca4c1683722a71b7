"""Atomic writes: a temporary name beside the target, renamed when complete, removed on failure; strict JSON."""

from __future__ import annotations

import json
import stat

import numpy as np
import pytest

from kitsuke.sink.atomic import atomic_path, write_json_atomic, write_text_atomic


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
