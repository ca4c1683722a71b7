"""MP4 (ISO base media file format) boxes: whether a file is whole, and its video track's frames.

Read here because imageio-ffmpeg gives neither: it does not look at ffmpeg's exit
status (a video left without its index on a full disk was renamed into place), and
its duration is the container's, the longest stream's (a phone clip whose audio runs
on past the picture read as a video cut short). A box is its 32-bit size (1: a 64-bit
one follows the type; 0: to the end of its parent), its 4-letter type, and its
payload, in which container boxes hold further boxes (ISO/IEC 14496-12, 4.2).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO


class BoxError(ValueError):
    """The boxes do not fill their file or parent: a file cut short, or not an MP4."""


def boxes(f: BinaryIO, start: int, end: int) -> Iterator[tuple[bytes, int, int]]:
    """The boxes from byte ``start`` to ``end`` of ``f``: (type, payload start, box end) each.

    Raises
    ------
    BoxError
        Where a box header or a box runs past ``end``.
    """
    at = start
    while at < end:
        f.seek(at)
        head = f.read(16)
        if len(head) < 8 or at + 8 > end:
            raise BoxError(f"it ends inside a box header at byte {at:,}")
        n, kind, payload = int.from_bytes(head[:4], "big"), head[4:8], at + 8
        if n == 1:
            if len(head) < 16 or at + 16 > end:
                raise BoxError(f"it ends inside a box header at byte {at:,}")
            n, payload = int.from_bytes(head[8:16], "big"), at + 16
        elif n == 0:
            n = end - at
        if n < payload - at or at + n > end:
            raise BoxError(f"its {kind.decode('latin-1')!r} box runs past its end ({at + n:,} of {end:,} bytes)")
        yield kind, payload, at + n
        at += n


def problem(path: str | os.PathLike) -> str | None:
    """What is wrong with an MP4 file as a whole (None: its boxes fill it, with ftyp, moov, mdat)."""
    p = Path(path)
    seen = set()
    try:
        with p.open("rb") as f:
            for kind, _, _ in boxes(f, 0, p.stat().st_size):
                seen.add(kind)
    except BoxError as err:
        return str(err)
    missing = [k.decode() for k in (b"ftyp", b"moov", b"mdat") if k not in seen]
    return f"it has no {' or '.join(missing)} box" if missing else None


def _child(f: BinaryIO, start: int, end: int, kind: bytes) -> tuple[int, int] | None:
    """(payload start, end) of the first ``kind`` box between ``start`` and ``end``."""
    return next(((a, b) for k, a, b in boxes(f, start, end) if k == kind), None)


def _path(f: BinaryIO, span: tuple[int, int] | None, *kinds: bytes) -> tuple[int, int] | None:
    for kind in kinds:
        if span is None:
            return None
        span = _child(f, span[0], span[1], kind)
    return span


@dataclass(frozen=True)
class VideoTrack:
    """What an MP4's index (moov) says of its first video track.

    Attributes
    ----------
    samples
        The frames stored: the sum of the track's ``stts`` sample counts.
    duration_s
        How long the track plays (its ``tkhd`` duration over the movie's
        ``mvhd`` timescale): the edit list's length where it has one (a clip
        trimmed without re-encoding keeps every sample and hides the cut part);
        None when the header gives none.
    """

    samples: int
    duration_s: float | None


def _full_box_field(f: BinaryIO, payload: int, v0: tuple[int, int], v1: tuple[int, int]) -> int:
    """A field of a full box (version and flags first) at byte offset and size ``v0`` in version 0,
    ``v1`` in version 1, counted from the end of the version and flags."""
    f.seek(payload)
    version = f.read(1)[0]
    at, size = v1 if version == 1 else v0
    f.seek(payload + 4 + at)
    return int.from_bytes(f.read(size), "big")


def video_track(path: str | os.PathLike) -> VideoTrack | None:
    """The first video track of an MP4 or MOV, as its index gives it.

    None when the file is not one (no ``ftyp`` first), has no video track or
    sample table there (a fragmented MP4), or its boxes do not read.
    """
    p = Path(path)
    try:
        with p.open("rb") as f:
            size = p.stat().st_size
            first = next(boxes(f, 0, size), None)
            if first is None or first[0] != b"ftyp":
                return None
            moov = _child(f, 0, size, b"moov")
            if moov is None:
                return None
            mvhd = _child(f, *moov, b"mvhd")
            # mvhd: creation, modification times (4 or 8 bytes each), then the timescale (4)
            timescale = _full_box_field(f, mvhd[0], (8, 4), (16, 4)) if mvhd else 0
            for kind, a, b in boxes(f, *moov):
                if kind != b"trak":
                    continue
                hdlr = _path(f, (a, b), b"mdia", b"hdlr")
                if hdlr is None:
                    continue
                f.seek(hdlr[0] + 8)  # version and flags, pre_defined: then the handler type
                if f.read(4) != b"vide":
                    continue
                stts = _path(f, (a, b), b"mdia", b"minf", b"stbl", b"stts")
                if stts is None:
                    return None
                f.seek(stts[0] + 4)  # version and flags
                count = int.from_bytes(f.read(4), "big")
                if stts[0] + 8 + 8 * count > stts[1]:
                    return None
                table = f.read(8 * count)
                samples = sum(int.from_bytes(table[i : i + 4], "big") for i in range(0, len(table), 8))
                if not samples:
                    return None
                tkhd = _child(f, a, b, b"tkhd")
                # tkhd: the two times, track ID, 4 reserved bytes, then the duration (4 or 8)
                ticks = _full_box_field(f, tkhd[0], (16, 4), (24, 8)) if tkhd else 0
                known = timescale > 0 and ticks > 0 and ticks not in ((1 << 32) - 1, (1 << 64) - 1)  # all ones: unknown
                return VideoTrack(samples, ticks / timescale if known else None)
    except (BoxError, OSError, IndexError):
        return None
    return None
