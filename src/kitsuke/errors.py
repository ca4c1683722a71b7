"""The one error type for bad input (the CLI prints it as one line and exits 2), and the
readers of text and JSON files that raise it for any file they cannot take."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any


class KitsukeInputError(ValueError):
    """Bad input: a message naming the file (and line or joint) and the problem.

    Parameters
    ----------
    where
        The file, ``file:line`` or ``file: joint NAME`` the problem is in.
    problem
        What is wrong, in a few words.
    """

    def __init__(self, where: str, problem: str) -> None:
        self.where = where
        self.problem = _one_line(problem)
        super().__init__(f"{_one_line(where)}: {self.problem}")

    def __reduce__(self) -> tuple:
        """Pickled as its two parts: a pool worker's error reaches the parent as itself."""
        return type(self), (self.where, self.problem)


MAX_MESSAGE_CHARS = 240  # a token of a binary file quoted whole made a line of thousands


def _one_line(text: str) -> str:
    """``text`` on one line and at most ``MAX_MESSAGE_CHARS`` long."""
    flat = re.sub(r"\s*[\r\n]+\s*", " ", str(text)).strip()
    return flat if len(flat) <= MAX_MESSAGE_CHARS else flat[: MAX_MESSAGE_CHARS - 1] + "…"


def first_line(exc: BaseException, limit: int = 200) -> str:
    """The first non-empty line of an exception's message, at most ``limit`` characters;
    its type's name when the message is empty (a library's error quoted in one line)."""
    for line in str(exc).splitlines():
        if line.strip():
            line = line.strip()
            return line if len(line) <= limit else line[: limit - 3] + "..."
    return type(exc).__name__


def video_read_error(exc: BaseException) -> str:
    """One line for ffmpeg failing to open a video: its own words, and what they usually mean."""
    why = first_line(exc)
    if "no moov atom" in why:  # imageio-ffmpeg's guess ("probably interrupted") fits a text file too
        return "cannot read as video (no MP4 index, its moov atom: an MP4 cut off before its end, or not an MP4)"
    if "meta information" in why:  # imageio-ffmpeg's words when ffmpeg printed no stream header
        return "cannot read as video (no stream found: a truncated file, or not a video)"
    return f"cannot read as video ({why})"


def image_read_error(exc: BaseException) -> str:
    """One line for imageio failing to read a picture: its own words, or what they mean."""
    why = first_line(exc)
    if "Could not find a backend" in why:  # imageio's words for bytes no plugin knows
        why = "not a picture format imageio knows: PNG, JPEG, ..."
    elif isinstance(exc, FileNotFoundError):  # its words name the path, which the line already names
        why = "no such file"
    elif isinstance(exc, OSError) and exc.strerror:
        why = exc.strerror
    return f"cannot read as an image ({why})"


def read_text_file(path: str | os.PathLike, what: str) -> str:
    """The UTF-8 text of ``path`` (a leading byte-order mark dropped).

    Raises
    ------
    KitsukeInputError
        Naming the file: missing, unreadable, a folder, or not UTF-8 text.
    """
    try:
        return Path(path).read_text(encoding="utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        raise KitsukeInputError(str(path), f"{what} is not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise KitsukeInputError(str(path), f"cannot read {what}: {exc.strerror or exc}") from None


def shown_number(value: object) -> str:
    """``value`` as an error line shows it: as written, a long whole number by its digits (a
    file's 10**400 filled the line), a float to 6 significant digits."""
    if isinstance(value, float):
        return f"{value:.6g}"
    text = repr(value)
    return text if len(text) <= 20 or not isinstance(value, int) else f"a number of {len(text.lstrip('-'))} digits"


def parse_json(text: str, where: str) -> Any:
    """The JSON value of ``text`` read from ``where``.

    Raises
    ------
    KitsukeInputError
        Naming ``where`` and the line of a syntax error, or a nesting too deep to read.
    """
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise KitsukeInputError(f"{where}:{exc.lineno}", f"invalid JSON: {exc.msg}") from None
    except RecursionError:
        raise KitsukeInputError(where, "JSON nested too deep to read") from None
    except ValueError as exc:  # a whole number of over 4,300 digits (Python's limit on reading one)
        raise KitsukeInputError(where, f"invalid JSON: {str(exc).split(':')[0]}") from None
