"""kitsuke's benchmarks: each runnable (``python -m benchmarks.NAME``), printing its figures and
writing JSON. The option types below refuse a value no run can use in argparse's one line,
before any work: a zero or negative count or duration failed only at the end, with a traceback.
``output_folder`` and ``output_file`` do the same for ``--out``, right after the options are read:
a file where the folder goes, a folder where the JSON goes, no permission had been found only when
the JSON was written, after the whole run, with a traceback."""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from collections.abc import Iterator
from pathlib import Path


def positive_int(text: str) -> int:
    """An argparse type: an integer of 1 or more."""
    return _int_at_least(text, 1)


def non_negative_int(text: str) -> int:
    """An argparse type: an integer of 0 or more."""
    return _int_at_least(text, 0)


def _int_at_least(text: str, least: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < least:
        raise argparse.ArgumentTypeError(f"must be {least} or more, got {value}")
    return value


def positive_float(text: str) -> float:
    """An argparse type: a finite number above 0."""
    value = _finite(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be above 0, got {text}")
    return value


def non_negative_float(text: str) -> float:
    """An argparse type: a finite number of 0 or more."""
    value = _finite(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, got {text}")
    return value


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def output_folder(prog: str, folder: str, *names: str) -> Path:
    """The ``--out`` folder, checked before any work, with the files ``names`` to be written in it.

    A path that cannot be written (a file where the folder goes, a folder or a device where one of
    ``names`` goes, no permission: ``kitsuke.sink.atomic.check_output``) is one line on stderr,
    ``PROG: PATH: problem``, and exit status 2. Nothing is created: the folder is made, as
    ``mkdir -p`` would, when the JSON is written.
    """
    from kitsuke.sink.atomic import check_output

    with one_line_errors(prog):
        target = check_output(folder, folder=True)
        for name in names:
            check_output(target / name)
    return target


def output_file(prog: str, path: str) -> Path:
    """``output_folder`` for one file given by its own path."""
    from kitsuke.sink.atomic import check_output

    with one_line_errors(prog):
        target = check_output(path)
    return target


@contextlib.contextmanager
def one_line_errors(prog: str) -> Iterator[None]:
    """A ``KitsukeInputError`` in the block: ``PROG: message`` on stderr, exit status 2."""
    from kitsuke.errors import KitsukeInputError

    try:
        yield
    except KitsukeInputError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def write_json(prog: str, path: str | Path, doc: dict) -> None:
    """``kitsuke.sink.atomic.write_json_atomic``, a write that fails after all (a disk that
    fills, a folder changed meanwhile) said as ``output_folder`` says a refused path."""
    from kitsuke.sink.atomic import write_json_atomic

    with one_line_errors(prog):
        write_json_atomic(path, doc)
