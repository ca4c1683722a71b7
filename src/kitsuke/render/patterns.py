"""Traditional Japanese fabric patterns as tileable RGB textures, and user images.

Every pattern is a function of continuous tile coordinates (one period = 1 in
x), evaluated at pixel centres and anti-aliased from the distance to its
edges, so a texture tiles seamlessly (texture wrap mode REPEAT). Written here
(vectorised numpy): no packaged library draws these patterns.

Patterns (``PATTERNS``): asanoha 麻の葉 (hemp leaf), seigaiha 青海波 (blue
waves), ichimatsu 市松 (checks), yagasuri 矢絣 (arrow feathers). Each takes a
ground and a figure colour, RGB 0-255 or ``"#rrggbb"``, and returns (H, W, 3)
uint8. ``load_pattern`` reads any image as a pattern.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

import numpy as np

from kitsuke.errors import KitsukeInputError, image_read_error
from kitsuke.source.picture import read_picture

Colour = str | Sequence[float]

SQRT3 = float(np.sqrt(3.0))


def parse_colour(colour: Colour) -> np.ndarray:
    """``"#rrggbb"``, ``"#rgb"`` or three numbers 0-255 -> (3,) uint8.

    Raises
    ------
    ValueError
        For anything else.
    """
    if isinstance(colour, str):
        s = colour.strip().removeprefix("#")
        if len(s) == 3:
            s = "".join(c * 2 for c in s)
        try:
            if len(s) != 6:
                raise ValueError
            return np.array([int(s[i : i + 2], 16) for i in (0, 2, 4)], dtype=np.uint8)
        except ValueError:
            raise ValueError(f"colour {colour!r}: expected '#rrggbb'") from None
    c = np.asarray(colour, dtype=float).reshape(-1)
    if c.shape != (3,) or not np.all((c >= 0) & (c <= 255)):
        raise ValueError(f"colour {colour!r}: expected three numbers 0-255 or '#rrggbb'")
    return np.round(c).astype(np.uint8)


def _grid(tile_px: int, aspect: float, repeats: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Pixel-centre coordinates in tile units: x in [0, repeats), y in [0, aspect * repeats).

    Returns (H, 1) y, (1, W) x and the size of one pixel in tile units.
    """
    if tile_px < 4 or repeats < 1:
        raise ValueError(f"tile_px >= 4 and repeats >= 1 needed, got {tile_px}, {repeats}")
    h_px = round(tile_px * aspect)
    px = 1.0 / tile_px
    x = (np.arange(tile_px * repeats) + 0.5) * px
    y = (np.arange(h_px * repeats) + 0.5) * (aspect / h_px)
    return y[:, None], x[None, :], px


def _coverage(signed_dist: np.ndarray, px: float) -> np.ndarray:
    """Box-filtered coverage of the region ``signed_dist < 0``, one pixel wide ramp."""
    return np.clip(0.5 - signed_dist / px, 0.0, 1.0)


def _mix(ground: Colour, figure: Colour, cover: np.ndarray) -> np.ndarray:
    g = parse_colour(ground).astype(np.float32)
    f = parse_colour(figure).astype(np.float32)
    a = cover.astype(np.float32)[..., None]
    return np.round(g + (f - g) * a).astype(np.uint8)


def _segment_dist(px_: np.ndarray, py_: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points (px_, py_) to segments a-b; a, b (..., 2) broadcast with the points."""
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    wx, wy = px_ - a[..., 0], py_ - a[..., 1]
    t = np.clip((wx * dx + wy * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    return np.hypot(wx - t * dx, wy - t * dy)


def asanoha(
    ground: Colour = "#f3e9d2",
    figure: Colour = "#8c2f39",
    tile_px: int = 128,
    repeats: int = 1,
    line_width: float = 0.03,
) -> np.ndarray:
    """Asanoha 麻の葉: a triangle lattice, each triangle's centroid joined to its corners.

    One period is 1 x sqrt(3) (triangle side 1): the texture is ``tile_px`` wide
    and ``round(sqrt(3) tile_px)`` tall per repeat.

    Parameters
    ----------
    line_width
        Line width in triangle sides.

    Returns
    -------
    (H, W, 3) uint8
    """
    y, x, px = _grid(tile_px, SQRT3, repeats)
    # Skew coordinates on the lattice a1 = (1, 0), a2 = (1/2, sqrt(3)/2).
    t = y / (SQRT3 / 2)
    s = x - t / 2
    i, j = np.floor(s), np.broadcast_to(np.floor(t), s.shape)
    up = (s - i) + (t - j) < 1.0
    # Corners of the containing triangle in skew coordinates (up: (0,0),(1,0),(0,1); down:
    # (1,0),(0,1),(1,1)), then to Cartesian.
    corners_skew = np.where(
        up[..., None, None],
        np.array([[0, 0], [1, 0], [0, 1]], float),
        np.array([[1, 0], [0, 1], [1, 1]], float),
    ) + np.stack([i, j], -1)[..., None, :]
    cx = corners_skew[..., 0] + corners_skew[..., 1] / 2
    cy = corners_skew[..., 1] * (SQRT3 / 2)
    corners = np.stack([cx, cy], -1)  # (H, W, 3, 2)
    centroid = corners.mean(axis=-2, keepdims=True)
    d_spokes = _segment_dist(x[..., None], y[..., None], corners, centroid).min(-1)
    # Triangle edges: three families of parallel lines, spacing sqrt(3)/2.
    h = SQRT3 / 2
    d_edges = np.full(np.broadcast_shapes(x.shape, y.shape), np.inf)
    for nx, ny in ((0.0, 1.0), (SQRT3 / 2, 0.5), (-SQRT3 / 2, 0.5)):
        q = (x * nx + y * ny) / h
        d_edges = np.minimum(d_edges, np.abs(q - np.round(q)) * h)
    d = np.minimum(d_spokes, d_edges)
    return _mix(ground, figure, _coverage(d - line_width / 2, px))


def seigaiha(
    ground: Colour = "#f4f1e8",
    figure: Colour = "#1f4e79",
    tile_px: int = 128,
    repeats: int = 1,
    rings: int = 4,
    line_width: float = 0.35,
) -> np.ndarray:
    """Seigaiha 青海波: overlapping fans of concentric rings, row over row.

    Circles of radius 1/2 at (k + (j mod 2)/2, j/4); a later (lower) row covers
    the earlier, so each fan shows its upper half. One period is 1 x 1/2; the
    texture is ``tile_px`` wide and ``tile_px / 2`` tall per repeat.

    Parameters
    ----------
    rings
        Concentric rings per fan.
    line_width
        Ring line width as a fraction of the ring spacing.

    Returns
    -------
    (H, W, 3) uint8
    """
    radius = 0.5
    y, x, px = _grid(tile_px, 0.5, repeats)
    shape = np.broadcast_shapes(x.shape, y.shape)
    row_step = radius / 2
    j0 = np.floor(y / row_step)
    best_j = np.full(shape, -np.inf)
    best_d = np.full(shape, np.inf)
    # Rows whose circle can reach the pixel: centres from 2 rows above to 2 below;
    # the lowest row that contains the pixel is on top.
    for dj in range(-2, 3):
        j = j0 + dj
        shift = np.mod(j, 2) * radius
        k = np.round((x - shift) / (2 * radius))
        for dk in (-1, 0, 1):
            cx = (k + dk) * 2 * radius + shift
            d = np.hypot(x - cx, y - j * row_step)
            take = (d < radius) & (j > best_j)
            best_j = np.where(take, j, best_j)
            best_d = np.where(take, d, best_d)
    spacing = radius / rings
    q = best_d / spacing
    # Rings: lines at multiples of the spacing (the rim of the fan included).
    d_line = np.abs(q - np.round(q)) * spacing
    d_line = np.where(np.round(q) == 0, np.inf, d_line)  # no dot at the fan's centre
    return _mix(ground, figure, _coverage(d_line - line_width * spacing / 2, px))


def ichimatsu(
    ground: Colour = "#1b1b1b",
    figure: Colour = "#2e7d5b",
    tile_px: int = 64,
    repeats: int = 1,
) -> np.ndarray:
    """Ichimatsu 市松: a checkerboard, 2 x 2 squares per period (``tile_px`` square).

    Returns
    -------
    (H, W, 3) uint8
    """
    y, x, px = _grid(tile_px, 1.0, repeats)
    # Inside a square the signed distance to its nearest edge decides the blend.
    fx, fy = np.mod(x * 2, 1.0), np.mod(y * 2, 1.0)
    parity = (np.floor(x * 2) + np.floor(y * 2)) % 2
    edge = np.minimum(np.minimum(fx, 1 - fx), np.minimum(fy, 1 - fy)) / 2
    inside = _coverage(-edge, px)  # 1 in a square, 0.5 on its edge
    cover = np.where(parity == 1, inside, 1 - inside)
    return _mix(ground, figure, cover)


def yagasuri(
    ground: Colour = "#f5efe6",
    figure: Colour = "#5b2a86",
    tile_px: int = 96,
    repeats: int = 1,
    slope: float = 0.8,
) -> np.ndarray:
    """Yagasuri 矢絣: columns of arrow feathers (chevron bands), neighbours offset by one band.

    Two columns of width 1/2 per period, bands of height 1/2 (``tile_px`` square).

    Parameters
    ----------
    slope
        Rise of a chevron per unit of x (0 gives plain bands).

    Returns
    -------
    (H, W, 3) uint8
    """
    y, x, px = _grid(tile_px, 1.0, repeats)
    col_w = band_h = 0.5
    col = np.floor(x / col_w)
    xc = (col + 0.5) * col_w
    # Chevron bands: the band boundary is y = const + slope |x - xc|, pointing up.
    q = (y - slope * np.abs(x - xc)) / band_h + col
    stripe = np.mod(np.floor(q), 2)
    d_band = np.abs(q - np.round(q)) * band_h / np.sqrt(1 + slope**2)
    # Column boundaries are colour edges too (the neighbour is one band off).
    d_col = np.abs(x / col_w - np.round(x / col_w)) * col_w
    edge = np.minimum(d_band, d_col)
    inside = _coverage(-edge, px)
    cover = np.where(stripe == 1, inside, 1 - inside)
    return _mix(ground, figure, cover)


PATTERNS: dict[str, Callable[..., np.ndarray]] = {
    "asanoha": asanoha,
    "seigaiha": seigaiha,
    "ichimatsu": ichimatsu,
    "yagasuri": yagasuri,
}


def make_pattern(name: str, ground: Colour, figure: Colour, **kwargs: float) -> np.ndarray:
    """A pattern of ``PATTERNS`` by name -> (H, W, 3) uint8; ``kwargs`` its own (``tile_px``,
    ``repeats``, ``line_width``, ...)."""
    try:
        fn = PATTERNS[name]
    except KeyError:
        raise KitsukeInputError(f"pattern {name}", f"unknown (known are {', '.join(PATTERNS)})") from None
    return fn(ground=ground, figure=figure, **kwargs)


def load_pattern(path: str | os.PathLike) -> np.ndarray:
    """Any image imageio reads -> (H, W, 3) uint8 pattern.

    Grey images are spread to RGB, alpha is composited over white, 16-bit and
    float images are scaled to 8 bits; a photo is turned as its EXIF says and
    CMYK read as RGB (``source.picture.read_picture``).

    Raises
    ------
    KitsukeInputError
        When the file is missing or not an image.
    """
    try:
        img = read_picture(path)  # a phone's photo of the fabric turned upright, CMYK as RGB
    except Exception as exc:  # noqa: BLE001 - imageio's plugins raise their own types
        raise KitsukeInputError(str(path), image_read_error(exc)) from None
    if img.ndim == 3 and img.shape[-1] not in (1, 2, 3, 4) or img.ndim not in (2, 3):
        raise KitsukeInputError(str(path), f"not a single 2-D image (shape {img.shape})")
    if img.dtype == np.uint16:
        img = img / 257.0
    elif img.dtype.kind == "f":
        img = np.clip(img, 0, 1) * 255.0
    img = img.astype(np.float32)
    if img.ndim == 2:
        img = img[..., None]
    if img.shape[-1] in (2, 4):  # alpha over white
        a = img[..., -1:] / 255.0
        img = img[..., :-1] * a + 255.0 * (1 - a)
    if img.shape[-1] == 1:
        img = np.repeat(img, 3, axis=-1)
    return np.round(img).astype(np.uint8)
