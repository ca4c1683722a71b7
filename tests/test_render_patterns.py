"""Fabric patterns: both colours, seamless tiling, periodic; user images as patterns."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.errors import KitsukeInputError
from kitsuke.render.patterns import PATTERNS, load_pattern, make_pattern, parse_colour
from tests.paths import IMAGES

GROUND, FIGURE = "#f0e6d0", (30, 60, 120)
SIZES = {"asanoha": 96, "seigaiha": 96, "ichimatsu": 64, "yagasuri": 64}


@pytest.fixture(scope="module", params=sorted(PATTERNS))
def pattern(request):
    name = request.param
    return name, make_pattern(name, GROUND, FIGURE, tile_px=SIZES[name])


def test_shape_dtype_and_both_colours(pattern):
    name, tex = pattern
    assert tex.dtype == np.uint8 and tex.ndim == 3 and tex.shape[2] == 3
    assert tex.shape[1] == SIZES[name]
    flat = tex.reshape(-1, 3)
    ground = np.all(flat == parse_colour(GROUND), axis=1).mean()
    figure = np.all(flat == parse_colour(FIGURE), axis=1).mean()
    assert ground > 0.05, f"{name}: ground colour on {ground:.1%} of pixels"
    assert figure > 0.05, f"{name}: figure colour on {figure:.1%} of pixels"
    # anti-aliased edges blend only between the two colours: every pixel lies on the segment
    g, f = parse_colour(GROUND).astype(float), parse_colour(FIGURE).astype(float)
    t = ((flat - g) @ (f - g)) / ((f - g) @ (f - g))
    assert np.abs(g + t[:, None] * (f - g) - flat).max() <= 1.0
    assert t.min() >= -0.01 and t.max() <= 1.01


def _seam_vs_interior(tex: np.ndarray, axis: int) -> tuple[float, float]:
    """Mean step across the wrap-around seam, and the largest mean step between neighbours."""
    a = tex.astype(float)
    steps = np.abs(np.diff(a, axis=axis)).mean(axis=(1 - axis, 2))
    seam = np.abs(np.take(a, 0, axis) - np.take(a, -1, axis)).mean()
    return seam, steps.max()


def test_wrap_around_is_as_continuous_as_the_interior(pattern):
    name, tex = pattern
    for axis in (0, 1):
        seam, interior = _seam_vs_interior(tex, axis)
        assert seam <= interior + 1e-9, f"{name}: seam step {seam:.2f} > interior {interior:.2f}"


def test_two_repeats_equal_the_tile_tiled(pattern):
    name, tex = pattern
    twice = make_pattern(name, GROUND, FIGURE, tile_px=SIZES[name], repeats=2)
    tiled = np.tile(tex, (2, 2, 1))
    assert twice.shape == tiled.shape
    diff = np.abs(twice.astype(int) - tiled).max(axis=2)
    assert (diff <= 1).mean() > 0.999, f"{name}: {np.mean(diff > 1):.2%} pixels differ"


def test_parse_colour():
    assert parse_colour("#ff8000").tolist() == [255, 128, 0]
    assert parse_colour("#f80").tolist() == [255, 136, 0]
    assert parse_colour((1, 2, 3.4)).tolist() == [1, 2, 3]
    for bad in ("#12345", "red", (0, 0), (0, 0, 300)):
        with pytest.raises(ValueError):
            parse_colour(bad)
    with pytest.raises(ValueError, match="known are"):
        make_pattern("kikko", GROUND, FIGURE)


def test_load_pattern_real_images_and_conversions(tmp_path):
    import imageio.v3 as iio

    jpg = load_pattern(IMAGES / "messi5.jpg")
    assert jpg.dtype == np.uint8 and jpg.shape == (342, 548, 3) and jpg.std() > 10
    png = load_pattern(IMAGES / "basketball1.png")
    assert png.ndim == 3 and png.shape[2] == 3 and png.dtype == np.uint8
    grey = np.arange(64, dtype=np.uint8).reshape(8, 8)
    iio.imwrite(tmp_path / "g.png", grey)
    np.testing.assert_array_equal(load_pattern(tmp_path / "g.png"), np.repeat(grey[..., None], 3, 2))
    rgba = np.zeros((4, 4, 4), np.uint8)
    rgba[..., 0] = 200
    rgba[:2, ..., 3] = 255  # top half opaque red, bottom transparent -> white
    iio.imwrite(tmp_path / "a.png", rgba)
    out = load_pattern(tmp_path / "a.png")
    assert out[0, 0].tolist() == [200, 0, 0] and out[3, 0].tolist() == [255, 255, 255]


def test_load_pattern_bad_file_is_one_line(tmp_path):
    (tmp_path / "x.png").write_bytes(b"not an image")
    for p in (tmp_path / "x.png", tmp_path / "missing.png"):
        with pytest.raises(KitsukeInputError) as e:
            load_pattern(p)
        assert str(p) in str(e.value) and "\n" not in str(e.value)
        assert "backend" not in str(e.value)  # imageio's inner words ("Could not find a backend") are not quoted
        assert str(e.value).count(str(p)) == 1  # a missing file's own error named the path a second time
    with pytest.raises(KitsukeInputError, match=r"missing.png: cannot read as an image \(no such file\)$"):
        load_pattern(tmp_path / "missing.png")


def test_every_garment_pattern_but_plain_is_drawn():
    from kitsuke.cloth.garment import PATTERNS as GARMENT_PATTERNS

    assert set(GARMENT_PATTERNS) == set(PATTERNS) | {"plain"}
