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
