"""errors: the one bad-input error, one line of bounded length; the text and JSON readers."""

from __future__ import annotations

import pytest

from kitsuke.errors import (
    MAX_MESSAGE_CHARS,
    KitsukeInputError,
    first_line,
    parse_json,
    read_text_file,
)


def test_the_message_is_where_then_the_problem_on_one_line():
    e = KitsukeInputError("a  b.bvh:12", "two\nlines\r\n and more")
    assert str(e) == "a  b.bvh:12: two lines and more"  # spaces in a path kept
    assert (e.where, e.problem) == ("a  b.bvh:12", "two lines and more")


def test_a_long_problem_is_cut_to_the_bound():
    e = KitsukeInputError("x.bvh", "unexpected " + "\\x00" * 1000)
    assert len(e.problem) == MAX_MESSAGE_CHARS and e.problem.endswith("…")


def test_read_text_file_drops_a_byte_order_mark_and_names_what_it_cannot_read(tmp_path):
    p = tmp_path / "map.json"
    p.write_bytes(b"\xef\xbb\xbf{}")
    assert read_text_file(p, "joint map") == "{}"
    p.write_bytes(b"{\xff}")
    with pytest.raises(KitsukeInputError, match=r"map.json: joint map is not UTF-8 text \(byte 1\)"):
        read_text_file(p, "joint map")
    with pytest.raises(KitsukeInputError, match=r"cannot read joint map: Is a directory"):
        read_text_file(tmp_path, "joint map")


def test_parse_json_names_the_line_and_a_nesting_too_deep():
    assert parse_json('{"a": [1, 2]}', "f.json") == {"a": [1, 2]}
    with pytest.raises(KitsukeInputError, match=r"^f.json:2: invalid JSON"):
        parse_json('{\n "a": ,\n}', "f.json")
    with pytest.raises(KitsukeInputError, match=r"^f.json: JSON nested too deep"):
        parse_json("[" * 100_000 + "]" * 100_000, "f.json")
    with pytest.raises(KitsukeInputError, match=r"^f.json: invalid JSON: Exceeds the limit \(4300 digits\)"):
        parse_json('{"E": 1' + "0" * 5000 + "}", "f.json")  # a bare ValueError: a traceback


def test_first_line_of_a_library_error():
    """The cause shown is the error's first non-empty line, stripped and bounded; an empty error shows its type."""
    assert first_line(OSError("  libEGL.so.1: cannot open\nsecond line\n")) == "libEGL.so.1: cannot open"
    assert first_line(OSError("\n\n  after blank lines\n")) == "after blank lines"
    assert first_line(ImportError()) == "ImportError"
    assert first_line(Exception("   \n ")) == "Exception"
    long = first_line(ValueError("x" * 500), limit=50)
    assert len(long) == 50 and long.endswith("...")


def test_pickled_it_is_itself():
    """A pool worker's error reaches the parent whole (it had failed to unpickle: a traceback)."""
    import pickle

    e = pickle.loads(pickle.dumps(KitsukeInputError("g/small.toml", "garment too small")))
    assert type(e) is KitsukeInputError and (e.where, e.problem) == ("g/small.toml", "garment too small")
    assert str(e) == "g/small.toml: garment too small"


def test_a_number_is_shown_short():
    """A file's 10**400 filled the line; a long float was counted as digits."""
    from kitsuke.errors import shown_number

    assert shown_number(10**400) == "a number of 401 digits" and shown_number(-(10**30)) == "a number of 31 digits"
    assert shown_number(1.2345678901234567e300) == "1.23457e+300" and shown_number(0.3) == "0.3"
    assert shown_number(5) == "5" and shown_number(float("nan")) == "nan"
