"""Kimono meshes generated from a garment's measurements and a body.

Pieces, all in the *waist frame* at rest (origin the pelvis centre; axes
lateral (the wearer's left, +X), up (+Y), forward (+Z); metres):

- ``skirt`` (simulated): the panels below the obi, one sheet of width
  2 (後幅 + 前幅 + 衽幅) wrapped as worn. It starts at the under-front edge
  (下前, the right panel, whose edge lies on the wearer's left), goes round
  the right side, the back, the left side and across the front again as the
  over-front (上前), ending on the wearer's right. It wraps as a slight
  spiral so the over layer lies a fabric thickness outside the under one,
  and narrows toward the hem, where the overlap is largest. Nothing joins
  the two front edges: a leg stepping forward parts them.
- ``sleeve_l``, ``sleeve_r`` (simulated): each a bag hanging from the arm
  between 裄 − 袖幅 and 裄 from the centre back, 袖丈 deep, front and back
  panels joined along the bottom and the outer edge below the cuff opening.
- ``upper`` (skinned): the body above the obi to the shoulders, with the
  collar (衿) crossing left over right.
- ``obi`` (skinned): a stiff band at the waist.

UVs are in metres of fabric (u across, v down), so a pattern keeps its size
on every piece.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TypedDict

import numpy as np

from kitsuke.cloth.body import BodyMeasures
from kitsuke.cloth.garment import Garment
from kitsuke.ellipse import semi_axes_m

THICKNESS_M = 0.008  # spacing of wrapped layers (two silk layers with lining)
SLEEVE_GAP_M = 0.02  # half the opening of a sleeve bag at the arm
HEM_ABOVE_ANKLE_M = 0.03  # the hem ends this far above the ankle joints (the ankle bone bare)


@dataclass(frozen=True)
class RestBody:
    """The standing body the garment is cut for, in the waist frame, metres.

    Attributes
    ----------
    hip_half_width_m
        Hip joint to the pelvis centre.
    leg_length_m
        Hip joint to the ankle.
    chest_m, neck_m, shoulder_l_m
        (3,) keypoints at rest (shoulder_r mirrors shoulder_l).
    hip_girth_m, waist_girth_m
        Circumferences.
    """

    hip_half_width_m: float
    leg_length_m: float
    chest_m: np.ndarray
    neck_m: np.ndarray
    shoulder_l_m: np.ndarray
    hip_girth_m: float
    waist_girth_m: float

    @classmethod
    def standard(cls, measures: BodyMeasures) -> RestBody:
        """The rest body of ``measures``: a 1.6 m adult's trunk proportions scaled by height."""
        s = measures.height_m / 1.6
        return cls(
            0.09 * s, measures.leg_length_m,
            np.array([0.0, 0.32, 0.0]) * s, np.array([0.0, 0.52, 0.0]) * s,
            np.array([0.18, 0.48, 0.0]) * s, measures.hip_m, measures.waist_m,
        )

    @property
    def hem_y_m(self) -> float:
        """Hem height in the waist frame: ``HEM_ABOVE_ANKLE_M`` above the ankle joints (the ankle bone)."""
        return -(self.leg_length_m - HEM_ABOVE_ANKLE_M)


@dataclass
class ClothPiece:
    """One simulated or skinned piece: its slice of the vertex array and its triangles."""

    name: str
    start: int
    stop: int
    faces: np.ndarray  # (T, 3) int32, indices into the whole vertex array
    simulated: bool


@dataclass
class GarmentMesh:
    """All pieces of one kimono on one body.

    Attributes
    ----------
    rest_m
        (N, 3) rest positions in the waist frame, metres; simulated pieces first.
    uv_m
        (N, 2) fabric coordinates, metres.
    pieces
        Name -> ``ClothPiece``.
    n_sim
        Number of simulated vertices (a prefix of ``rest_m``).
    skirt_shape
        (rows, cols) of the skirt grid; skirt vertex (r, c) is r * cols + c.
    edges, edge_rest_m, edge_kind
        (E, 2) simulated edges, their rest lengths, and kind (0 structural,
        1 shear, 2 bending, 3 stitch).
    layer_pairs
        (L, 2) skirt (over, under) vertex pairs: the over-front must stay
        outside the under-front.
    skirt_pins
        Skirt vertices held on the obi line (its top row).
    tethers, tether_rest_m
        (T, 2) (vertex, pinned anchor up its column) and the rest length
        along the cloth between them, metres.
    sleeve_pins
        (P, 4) per pinned sleeve vertex: vertex, side (0 left, 1 right),
        attach column, panel (+1 front, -1 back).
    sleeve_span_m
        (2,) arc length from the neck along shoulder, elbow and wrist where
        the sleeve's attach line starts and ends.
    sleeve_cols
        Columns along each sleeve's attach line.
    skin_weight_chest
        (N,) for skinned vertices, the chest frame's weight (the waist
        frame has the rest).
    piece_of_vertex
        (N,) index into ``PIECE_NAMES``.
    """

    rest_m: np.ndarray
    uv_m: np.ndarray
    pieces: dict[str, ClothPiece]
    n_sim: int
    skirt_shape: tuple[int, int]
    edges: np.ndarray
    edge_rest_m: np.ndarray
    edge_kind: np.ndarray
    layer_pairs: np.ndarray
    skirt_pins: np.ndarray
    tethers: np.ndarray
    tether_rest_m: np.ndarray
    sleeve_pins: np.ndarray
    sleeve_span_m: np.ndarray
    sleeve_cols: int
    skin_weight_chest: np.ndarray
    piece_of_vertex: np.ndarray = field(repr=False)

    @property
    def n_vertices(self) -> int:
        """Number of vertices N over every piece."""
        return int(self.rest_m.shape[0])

    def faces(self, names: tuple[str, ...] | None = None) -> np.ndarray:
        """(T, 3) triangles of the named pieces (all when None)."""
        names = names or tuple(self.pieces)
        return np.concatenate([self.pieces[n].faces for n in names])

    def outward_faces(self, positions_m: np.ndarray, name: str | None = None) -> np.ndarray:
        """(T, 3) triangles of piece ``name`` (all when None) wound to face out of the body at
        ``positions_m`` (N, 3), for what takes the winding as it is (OBJ, PLY, normals).

        The skirt, upper body and obi are built so. A sleeve hangs as a front and a back
        panel from its arm, and which way its layout's winding faces depends on how the
        arm places it (out on the paper's skeleton, the right sleeve in on the Bandai bow):
        it is turned where its front panel's normals point toward its back panel.
        """
        if name is None:
            return np.concatenate([self.outward_faces(positions_m, n) for n in self.pieces])
        piece = self.pieces[name]
        return _turned(piece.faces) if self.sleeve_turned(positions_m, name) else piece.faces

    def outward_uv(self, positions_m: np.ndarray) -> np.ndarray:
        """(N, 2) ``uv_m``, with u mirrored on each sleeve that ``outward_faces`` turns at
        ``positions_m`` (N, 3): a pattern then reads the right way round from outside on both
        sleeves, whichever way the arms place them (one of the two read mirrored, the left on
        the paper's skeleton, the right on the Bandai bow). ``ClothSimulation.build`` takes it
        once, on the dressed first pose: per frame, the pattern would jump with the panels' sense."""
        out = self.uv_m
        for name in ("sleeve_l", "sleeve_r"):
            if self.sleeve_turned(positions_m, name):
                p = self.pieces[name]
                out = out.copy() if out is self.uv_m else out
                u = out[p.start:p.stop, 0]
                out[p.start:p.stop, 0] = u.max() + u.min() - u
        return out

    def sleeve_turned(self, positions_m: np.ndarray, name: str) -> bool:
        """Whether piece ``name``'s layout faces into the body at ``positions_m``: a sleeve whose
        front panel's normals point toward its back panel (never another piece)."""
        if not name.startswith("sleeve"):
            return False
        piece = self.pieces[name]
        cols = self.sleeve_cols
        rows = (piece.stop - piece.start) // cols
        drop = rows // 2  # rows 0..drop the front panel, down to the fold; the back panel after
        x = positions_m[piece.start:piece.stop].reshape(rows, cols, 3)
        toward = x[:drop].reshape(-1, 3).mean(axis=0) - x[drop + 1:].reshape(-1, 3).mean(axis=0)
        front = ((piece.faces - piece.start) // cols <= drop).all(axis=1)
        tri = positions_m[piece.faces[front]]
        facing = np.einsum("ij,j->", np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), toward)
        return bool(facing < 0)


PIECE_NAMES = ("skirt", "sleeve_l", "sleeve_r", "upper", "obi")


def _turned(faces: np.ndarray) -> np.ndarray:
    """The same (T, 3) triangles wound the other way: (a, b, c) -> (a, c, b).

    Each normal is exactly the negative of the other winding's (a cross product's
    operands swapped), and each area the same to the bit, so the masses and the
    simulation do not change with it.
    """
    return np.ascontiguousarray(faces[:, [0, 2, 1]])


def _grid_faces(rows: int, cols: int, offset: int) -> np.ndarray:
    """Triangles of a rows x cols grid, diagonals alternating for isotropy."""
    r, c = np.meshgrid(np.arange(rows - 1), np.arange(cols - 1), indexing="ij")
    a = offset + r * cols + c
    b, d, e = a + 1, a + cols, a + cols + 1
    flip = ((r + c) % 2).ravel().astype(bool)
    a, b, d, e = a.ravel(), b.ravel(), d.ravel(), e.ravel()
    t1 = np.where(flip[:, None], np.stack([a, d, b], 1), np.stack([a, d, e], 1))
    t2 = np.where(flip[:, None], np.stack([b, d, e], 1), np.stack([a, e, b], 1))
    return np.concatenate([t1, t2]).astype(np.int32)


def _grid_edges(rows: int, cols: int, offset: int) -> tuple[np.ndarray, np.ndarray]:
    """Grid edges (E, 2) and kinds: structural, shear (both diagonals), bending (skip one)."""
    idx = offset + np.arange(rows * cols).reshape(rows, cols)
    groups = [
        (np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], 1), 0),
        (np.stack([idx[:-1, :].ravel(), idx[1:, :].ravel()], 1), 0),
        (np.stack([idx[:-1, :-1].ravel(), idx[1:, 1:].ravel()], 1), 1),
        (np.stack([idx[:-1, 1:].ravel(), idx[1:, :-1].ravel()], 1), 1),
        (np.stack([idx[:, :-2].ravel(), idx[:, 2:].ravel()], 1), 2),
        (np.stack([idx[:-2, :].ravel(), idx[2:, :].ravel()], 1), 2),
    ]
    edges = np.concatenate([g for g, _ in groups])
    kinds = np.concatenate([np.full(len(g), k) for g, k in groups])
    return edges.astype(np.int32), kinds.astype(np.int8)


def _ellipse_arc_table(a: float, b: float, n: int = 720) -> tuple[np.ndarray, np.ndarray]:
    """Parametric angles (n+1,) and cumulative arc length of the ellipse (a sin t, b cos t)."""
    t = np.linspace(0.0, 2.0 * math.pi, n + 1)
    pts = np.stack([a * np.sin(t), b * np.cos(t)], 1)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    return t, s


def skirt_grid(
    garment: Garment, body: RestBody, rows: int, cols: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Skirt rest positions (rows*cols, 3) metres, UVs (rows*cols, 2) metres of fabric and layer
    pairs (L, 2).

    Ring circumference: 1.12 x the hip girth at the obi line, narrowing
    linearly to 0.88 of that at the hem; cross-sections are ellipses 1.3
    times wider than deep, centred 1 cm behind the pelvis.
    """
    width = garment.hem_width_m
    y_top = garment.obi_height_m
    y_hem = body.hem_y_m
    if y_top - y_hem < 0.3:
        raise ValueError("skirt shorter than 30 cm")
    c_top = 1.12 * body.hip_girth_m
    pos = np.empty((rows, cols, 3))
    under_turn = np.empty((rows, cols))
    u = np.linspace(0.0, width, cols)
    for r in range(rows):
        h = r / (rows - 1)
        circ = c_top * (1.0 - 0.12 * h)
        a, b = semi_axes_m(circ, 1.3)
        t_tab, s_tab = _ellipse_arc_table(a, b)
        perim = s_tab[-1]
        # Arc from the under-front edge; the overlap centred on the front.
        overlap = width - perim
        s0 = 0.5 * overlap  # under edge lies this far left of centre front
        s_front = s0 - u  # arc position measured leftward from centre front
        turns = u / perim
        s_wrapped = np.mod(-s_front, perim)  # arc going rightward from the front
        t = np.interp(s_wrapped, s_tab, t_tab)
        # rightward = toward -X: x = -a sin t, z = b cos t
        grow = 1.0 + THICKNESS_M * turns / max(a, b)
        pos[r, :, 0] = -a * np.sin(t) * grow
        pos[r, :, 2] = b * np.cos(t) * grow - 0.01
        pos[r, :, 1] = y_top + h * (y_hem - y_top)
        under_turn[r] = turns
    # u runs the other way from the columns, which go round toward the wearer's right: seen from
    # outside, a pattern's right is then the viewer's right ("UP" on the fabric read "qU")
    uv = np.stack(np.meshgrid(width - u, np.linspace(0.0, y_top - y_hem, rows)), -1).reshape(-1, 2)
    # Layer pairs: every over-layer vertex (second turn) with the under-layer
    # vertex of the same row closest in angle one turn earlier.
    pairs = []
    for r in range(rows):
        ang = np.arctan2(pos[r, :, 0], pos[r, :, 2])
        first = np.flatnonzero(under_turn[r] < 1.0)
        for c in np.flatnonzero(under_turn[r] >= 1.0):
            d = np.abs(np.angle(np.exp(1j * (ang[first] - ang[c]))))
            k = first[np.argmin(d)]
            if d.min() < 2.0 * math.pi / cols * 2:
                pairs.append((r * cols + c, r * cols + k))
    return pos.reshape(-1, 3), uv, np.array(pairs, dtype=np.int32).reshape(-1, 2)


def sleeve_grid(garment: Garment, cols: int, drop_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """A sleeve bag laid flat: rest (cols*(2 drop_rows+1), 3) metres in a sleeve frame, UVs.

    The layout gives the edges' rest lengths and the masses, and its y and z say how far below
    the attach line and how far in front or behind each vertex hangs at rest
    (``ClothSimulation``'s rest shape); it is never placed in the world as it is. Sleeve frame,
    Y up as everywhere: x along the arm from the attach line's start, y up (0 at the attach
    line, the fold below it), z toward the back panel (right-handed as the right sleeve hangs;
    the left sleeve's x runs the other way about the body, so its faces are turned per pose,
    ``GarmentMesh.outward_faces``). Row 0 is the front panel's top, row ``drop_rows`` the bottom
    fold, the last row the back panel's top.
    """
    rows = 2 * drop_rows + 1
    x = np.linspace(0.0, garment.sode_haba_m, cols)
    k = np.arange(rows)
    depth = garment.sode_take_m * (1.0 - np.abs(k - drop_rows) / drop_rows)
    side = np.sign(drop_rows - k)  # +1 front, -1 back, 0 fold
    z = side * SLEEVE_GAP_M * (np.abs(drop_rows - k) / drop_rows) ** 0.5
    pos = np.zeros((rows, cols, 3))
    pos[:, :, 0] = x[None, :]
    pos[:, :, 1] = -depth[:, None]
    pos[:, :, 2] = -z[:, None]
    v = garment.sode_take_m * k / drop_rows
    uv = np.stack(np.meshgrid(x, v), -1).reshape(-1, 2)
    return pos.reshape(-1, 3), uv


def _tube(
    radii: list[tuple[float, float, float, float]], n_around: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A closed-around tube of elliptic rings (y, a, b, z centre): vertices, faces, UVs."""
    rows = len(radii)
    t = np.linspace(0.0, 2.0 * math.pi, n_around + 1)[:-1]
    pos = np.array([[(a * np.sin(tt), y, zc + b * np.cos(tt)) for tt in t] for y, a, b, zc in radii])
    pos = pos.reshape(-1, 3)
    faces = []
    for r in range(rows - 1):
        for c in range(n_around):
            a0 = r * n_around + c
            a1 = r * n_around + (c + 1) % n_around
            faces += [(a0, a0 + n_around, a1), (a1, a0 + n_around, a1 + n_around)]
    perim = np.array([2 * math.pi * math.sqrt(0.5 * (a * a + b * b)) for _, a, b, _ in radii])
    uv = np.stack([np.tile(t / (2 * math.pi), rows) * np.repeat(perim, n_around), -np.repeat([r[0] for r in radii], n_around)], 1)
    return pos, np.array(faces, dtype=np.int32), uv


def upper_and_obi(
    garment: Garment, body: RestBody, n_around: int = 48
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Skinned pieces: the upper body with its collar, and the obi.

    Returns (upper vertices (U, 3) m, faces (F, 3), uv (U, 2), chest weights (U,)), and
    (obi vertices (B, 3) m, faces (G, 3), uv (B, 2)), in the rest body's frame.
    """
    y0 = garment.obi_height_m + garment.obi_width_m
    y_sh = float(body.shoulder_l_m[1])
    y_neck = float(body.neck_m[1])
    wa, wb = semi_axes_m(1.02 * body.waist_girth_m, 1.35)
    ca, cb = semi_axes_m(1.08 * body.hip_girth_m, 1.35)
    sh = float(body.shoulder_l_m[0]) + 0.03
    rings = []
    for y in np.linspace(y0 - 0.02, y_sh, 8):
        h = (y - y0) / max(y_sh - y0, 1e-6)
        rings.append((y, wa + (ca - wa) * min(1.0, 1.5 * h), wb + (cb - wb) * min(1.0, 1.5 * h), -0.01))
    rings.append((y_sh + 0.03, sh, cb * 0.8, -0.01))
    rings.append((y_neck - 0.04, 0.075, 0.06, -0.015))
    upper, faces, uv = _tube(rings, n_around)
    # The collar: the neck ring's front dips into a V crossing to the obi.
    front = np.cos(np.linspace(0.0, 2.0 * math.pi, n_around + 1)[:-1])
    v_depth = np.clip(front, 0.0, 1.0) ** 2
    last = slice(len(upper) - n_around, len(upper))
    prev = slice(len(upper) - 2 * n_around, len(upper) - n_around)
    upper[last, 1] -= v_depth * 0.16
    upper[prev, 1] -= v_depth * 0.10
    weight = np.clip((upper[:, 1] - y0) / max(y_sh - y0, 1e-6), 0.0, 1.0)
    oa, ob = semi_axes_m(1.10 * body.waist_girth_m + 0.05, 1.35)
    obi_rings = [(y, oa, ob, -0.01) for y in (garment.obi_height_m - 0.005, garment.obi_height_m + garment.obi_width_m + 0.005)]
    obi, obi_faces, obi_uv = _tube(obi_rings, n_around)
    return (upper, faces, uv, weight), (obi, obi_faces, obi_uv)


def _column_tethers(
    rest: np.ndarray, rows: int, cols: int, offset: int, top_only: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Tether every vertex of a grid to the pinned top of its column (and, for a
    sleeve bag pinned at both ends, to the nearer end), with the rest length
    along the column between them."""
    idx = offset + np.arange(rows * cols).reshape(rows, cols)
    seg = np.linalg.norm(rest[idx[1:]] - rest[idx[:-1]], axis=2)  # (rows-1, cols)
    down = np.vstack([np.zeros((1, cols)), np.cumsum(seg, axis=0)])
    pairs, lengths = [], []
    for r in range(1, rows if top_only else rows - 1):
        if top_only or r <= (rows - 1) // 2:
            pairs.append(np.stack([idx[r], idx[0]], 1))
            lengths.append(down[r])
        else:
            pairs.append(np.stack([idx[r], idx[-1]], 1))
            lengths.append(down[-1] - down[r])
    return np.concatenate(pairs).astype(np.int32), np.concatenate(lengths)


class MeshResolution(TypedDict, total=False):
    """``build_garment_mesh``'s resolution, as keyword arguments passed through
    ``ClothSimulation.build`` and ``simulate_pose`` (the acquisition's coarse settings)."""

    skirt_rows: int
    skirt_cols: int
    sleeve_cols: int
    sleeve_drop_rows: int | None


def build_garment_mesh(
    garment: Garment,
    body: RestBody,
    skirt_rows: int = 40,
    skirt_cols: int = 72,
    sleeve_cols: int = 10,
    sleeve_drop_rows: int | None = None,
) -> GarmentMesh:
    """All pieces of ``garment`` on ``body``. Default skirt: 40 x 72 = 2,880 vertices.

    Parameters
    ----------
    skirt_rows, skirt_cols
        Skirt grid resolution (obi line to hem, edge to edge).
    sleeve_cols, sleeve_drop_rows
        Sleeve grid: columns along the arm, rows from the arm to the bottom
        fold (default about one per 4 cm of 袖丈).
    """
    if skirt_rows < 4 or skirt_cols < 8:
        raise ValueError("skirt grid needs at least 4 rows and 8 columns")
    drop = sleeve_drop_rows or max(4, round(garment.sode_take_m / 0.04))
    skirt, skirt_uv, layer_pairs = skirt_grid(garment, body, skirt_rows, skirt_cols)
    n_skirt = len(skirt)
    parts_v, parts_uv, pieces = [skirt], [skirt_uv], {}
    # The skirt, upper body and obi are wound so that their right-hand normals point out
    # of the body, which OBJ and PLY viewers and ClothSimulation.normals take as they are
    # (the renderer shades both sides); as laid out they ran inward. A sleeve's way out
    # depends on how the arm places it: GarmentMesh.outward_faces turns it per pose.
    pieces["skirt"] = ClothPiece("skirt", 0, n_skirt, _turned(_grid_faces(skirt_rows, skirt_cols, 0)), True)
    e, k = _grid_edges(skirt_rows, skirt_cols, 0)
    edges, kinds = [e], [k]
    sleeve_pins = []
    start = n_skirt
    rows = 2 * drop + 1
    for side_i, name in enumerate(("sleeve_l", "sleeve_r")):
        sv, suv = sleeve_grid(garment, sleeve_cols, drop)
        n = len(sv)
        pieces[name] = ClothPiece(name, start, start + n, _grid_faces(rows, sleeve_cols, start), True)
        e, k = _grid_edges(rows, sleeve_cols, start)
        # Stitch front and back along the outer edge below the cuff opening
        # (the opening is the top 40 % of the drop, at most 23 cm).
        opening = min(0.4 * garment.sode_take_m, 0.23)
        first = max(1, math.ceil(opening / garment.sode_take_m * drop))
        outer = sleeve_cols - 1
        stitch = np.array([(start + r * sleeve_cols + outer, start + (rows - 1 - r) * sleeve_cols + outer)
                           for r in range(first, drop)], dtype=np.int32).reshape(-1, 2)
        edges += [e, stitch]
        kinds += [k, np.full(len(stitch), 3, dtype=np.int8)]
        for c in range(sleeve_cols):
            sleeve_pins.append((start + c, side_i, c, 1))
            sleeve_pins.append((start + (rows - 1) * sleeve_cols + c, side_i, c, -1))
        parts_v.append(sv)
        parts_uv.append(suv)
        start += n
    n_sim = start
    (upper, ufaces, uuv, uweight), (obi, ofaces, ouv) = upper_and_obi(garment, body)
    pieces["upper"] = ClothPiece("upper", start, start + len(upper), _turned(ufaces + start), False)
    start += len(upper)
    pieces["obi"] = ClothPiece("obi", start, start + len(obi), _turned(ofaces + start), False)
    start += len(obi)
    rest = np.concatenate(parts_v + [upper, obi])
    uv = np.concatenate(parts_uv + [uuv, ouv])
    weight = np.concatenate([np.zeros(n_sim), uweight, np.zeros(len(obi))])
    edges_a = np.concatenate(edges)
    # Sleeve rest lengths come from the flat layout; the skirt's from its wrap.
    edge_rest = np.linalg.norm(rest[edges_a[:, 0]] - rest[edges_a[:, 1]], axis=1)
    tethers, tether_rest = _column_tethers(rest, skirt_rows, skirt_cols, 0, top_only=True)
    for name in ("sleeve_l", "sleeve_r"):
        pc = pieces[name]
        t, tr = _column_tethers(rest, rows, sleeve_cols, pc.start, top_only=False)
        tethers, tether_rest = np.concatenate([tethers, t]), np.concatenate([tether_rest, tr])
    piece_idx = np.concatenate([np.full(p.stop - p.start, PIECE_NAMES.index(n)) for n, p in pieces.items()])
    span = np.array([garment.yuki_m - garment.sode_haba_m, garment.yuki_m])
    return GarmentMesh(
        rest_m=rest,
        uv_m=uv,
        pieces=pieces,
        n_sim=n_sim,
        skirt_shape=(skirt_rows, skirt_cols),
        edges=edges_a,
        edge_rest_m=edge_rest,
        edge_kind=np.concatenate(kinds),
        layer_pairs=layer_pairs,
        skirt_pins=np.arange(skirt_cols, dtype=np.int32),
        tethers=tethers,
        tether_rest_m=tether_rest,
        sleeve_pins=np.array(sleeve_pins, dtype=np.int32),
        sleeve_span_m=span,
        sleeve_cols=sleeve_cols,
        skin_weight_chest=weight,
        piece_of_vertex=piece_idx.astype(np.int8),
    )
