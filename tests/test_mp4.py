"""MP4 boxes on hand-made bytes: sizes of 32 and 64 bits, to the end, cut short."""

from __future__ import annotations

import io

import pytest

from kitsuke import mp4


def box(kind: bytes, payload: bytes = b"", size64: bool = False) -> bytes:
    if size64:
        return (1).to_bytes(4, "big") + kind + (16 + len(payload)).to_bytes(8, "big") + payload
    return (8 + len(payload)).to_bytes(4, "big") + kind + payload


def walk(data: bytes) -> list[tuple[bytes, int, int]]:
    return list(mp4.boxes(io.BytesIO(data), 0, len(data)))


def test_boxes_of_32_and_64_bit_sizes_and_one_to_the_end():
    data = box(b"ftyp", b"isom") + box(b"mdat", b"x" * 5, size64=True) + (0).to_bytes(4, "big") + b"free" + b"yy"
    assert walk(data) == [(b"ftyp", 8, 12), (b"mdat", 28, 33), (b"free", 41, 43)]


FTYP = box(b"ftyp", b"isom")  # 12 bytes


@pytest.mark.parametrize(("data", "expect"), [
    (FTYP[:3], "it ends inside a box header at byte 0"),
    ((FTYP + box(b"mdat", b"x" * 13))[:22], "its 'mdat' box runs past its end (33 of 22 bytes)"),
    ((FTYP + box(b"mdat", b"x" * 5, size64=True))[:24], "it ends inside a box header at byte 12"),  # in its 64-bit size
])
def test_a_cut_file_is_named_where_it_breaks(data, expect):
    with pytest.raises(mp4.BoxError) as err:
        walk(data)
    assert str(err.value) == expect


def test_problem_names_a_missing_index(tmp_path):
    path = tmp_path / "no_index.mp4"
    path.write_bytes(box(b"ftyp", b"isom") + box(b"mdat", b"x" * 100))
    assert mp4.problem(path) == "it has no moov box"
    assert mp4.video_track(path) is None


def test_a_box_smaller_than_its_header_or_a_header_past_its_parent_is_refused():
    """A 4-byte box cannot hold its own 8-byte header; a child whose header would run past the
    end of its parent (here 4 bytes in) is cut, though the file goes on."""
    with pytest.raises(mp4.BoxError, match="its 'free' box runs past its end"):
        walk(FTYP + (4).to_bytes(4, "big") + b"free")
    data = FTYP + FTYP
    with pytest.raises(mp4.BoxError, match="it ends inside a box header at byte 0"):
        list(mp4.boxes(io.BytesIO(data), 0, 4))
    wide = box(b"mdat", b"x" * 5, size64=True)
    with pytest.raises(mp4.BoxError, match="it ends inside a box header at byte 0"):
        list(mp4.boxes(io.BytesIO(wide), 0, 12))  # its 64-bit size past the parent's end


def _movie(samples=(30, 20), tkhd_version=0, ticks=2500, timescale=1000, ftyp_first=True, stts_count=None):
    """A hand-made MP4: ftyp, moov (mvhd, one video trak: tkhd, mdia/hdlr 'vide', minf/stbl/stts),
    mdat. ``samples``: the stts entries' sample counts; ``ticks``: tkhd's duration."""
    mvhd = box(b"mvhd", bytes(4) + bytes(8) + timescale.to_bytes(4, "big") + bytes(4))
    if tkhd_version == 1:
        tkhd = box(b"tkhd", b"\x01\0\0\0" + bytes(16) + bytes(8) + ticks.to_bytes(8, "big"))
    else:
        tkhd = box(b"tkhd", bytes(4) + bytes(16) + ticks.to_bytes(4, "big"))
    hdlr = box(b"hdlr", bytes(8) + b"vide" + bytes(12))
    count = len(samples) if stts_count is None else stts_count
    stts = box(b"stts", bytes(4) + count.to_bytes(4, "big")
               + b"".join(n.to_bytes(4, "big") + (512).to_bytes(4, "big") for n in samples))
    trak = box(b"trak", tkhd + box(b"mdia", hdlr + box(b"minf", box(b"stbl", stts))))
    moov = box(b"moov", mvhd + trak)
    return (FTYP + moov if ftyp_first else moov + FTYP) + box(b"mdat", b"x" * 10)


@pytest.mark.parametrize(("kwargs", "expect"), [
    ({}, mp4.VideoTrack(50, 2.5)),
    ({"tkhd_version": 1, "ticks": 5 * 10**9, "timescale": 10**9}, mp4.VideoTrack(50, 5.0)),  # 8-byte duration
    ({"ticks": (1 << 32) - 1}, mp4.VideoTrack(50, None)),  # all ones: unknown
    ({"stts_count": 3}, None),  # a table longer than its box
    ({"ftyp_first": False}, None),  # no ftyp first: not an MP4
])
def test_the_video_track_is_read_from_its_boxes(tmp_path, kwargs, expect):
    path = tmp_path / "m.mp4"
    path.write_bytes(_movie(**kwargs))
    assert mp4.video_track(path) == expect


def test_problem_names_a_missing_mdat(tmp_path):
    path = tmp_path / "no_data.mp4"
    path.write_bytes(FTYP + box(b"moov", b""))
    assert mp4.problem(path) == "it has no mdat box"
    path.write_bytes(_movie())
    assert mp4.problem(path) is None
