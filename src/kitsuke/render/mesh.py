"""Meshes the renderer draws: layers, materials, vertex normals, test shapes.

A layer is one mesh with one material (the body, the kimono, the obi); its
vertices may change every frame (cloth), its faces and uv normally do not.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from kitsuke.render.patterns import Colour


@dataclass(frozen=True, eq=False)
class Material:
    """How a layer looks: a colour or a pattern, lit as cloth.

    Attributes
    ----------
    colour
        Base colour (RGB 0-255 or ``"#rrggbb"``) where there is no pattern.
    pattern
        (H, W, 3) uint8 tileable texture, or None. Uploaded once per array
        object: to change it, pass a new array.
    uv_scale
        Texture widths per uv unit (one number, or one per u and v); v is scaled
        by the texture's width / height so its pixels stay square.
    wrap
        Wrap lighting, 0 (plain Lambert) to 1 (light reaches round to the back):
        soft cloth has no hard terminator.
    ambient
        Strength of the hemisphere ambient (sky above, ground below).
    rim
        Strength of the grazing-angle rim light (cloth sheen, outline), 0 off.
    tint
        Multiplies the colour or the pattern.
    """

    colour: Colour = "#d8d0c0"
    pattern: np.ndarray | None = None
    uv_scale: float | tuple[float, float] = 1.0
    wrap: float = 0.5
    ambient: float = 0.45
    rim: float = 0.2
    tint: Colour = "#ffffff"


@dataclass(eq=False)
class MeshLayer:
    """One mesh and its material.

    Attributes
    ----------
    name
        Unique among the layers drawn together; keys the masks.
    vertices_m
        (V, 3) float32 world positions, metres.
    faces
        (F, 3) int32 vertex indices, either winding (shading is two-sided).
    normals
        (V, 3) unit normals, or None: computed each frame, area-weighted.
    uv
        (V, 2) texture coordinates, or None: planar (x, -y) of the first frame
        drawn, in metres, kept from then on so the pattern sticks to the cloth.
    material
        See :class:`Material`.
    """

    name: str
    vertices_m: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    uv: np.ndarray | None = None
    material: Material = field(default_factory=Material)


def face_incidence(faces: np.ndarray, n_vertices: int) -> sparse.csr_matrix:
    """(V, F) sparse matrix, 1 where vertex v is a corner of face f.

    ``incidence @ per_face`` sums a per-face quantity onto the vertices; kept
    while the faces stay the same (a cloth's faces do, its vertices move).
    """
    f = np.asarray(faces)
    rows = f.reshape(-1)
    cols = np.repeat(np.arange(len(f)), 3)
    data = np.ones(len(rows), np.float32)
    return sparse.csr_matrix((data, (rows, cols)), shape=(n_vertices, len(f)))


def vertex_normals(
    vertices_m: np.ndarray, faces: np.ndarray, incidence: sparse.csr_matrix | None = None
) -> np.ndarray:
    """Area-weighted unit vertex normals.

    Parameters
    ----------
    vertices_m
        (V, 3) positions.
    faces
        (F, 3) indices; the normal follows the counter-clockwise winding.
    incidence
        :func:`face_incidence` of these faces, to reuse across frames.

    Returns
    -------
    (V, 3) float32; (0, 1, 0) where a vertex has no face of non-zero area.
    """
    v = np.asarray(vertices_m, dtype=np.float32)
    f = np.asarray(faces)
    if incidence is None:
        incidence = face_incidence(f, len(v))
    a = v[f[:, 0]]
    face_n = np.cross(v[f[:, 1]] - a, v[f[:, 2]] - a)  # length = twice the area: the weighting
    n = np.asarray(incidence @ face_n, dtype=np.float32)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    ok = length[:, 0] > 1e-20
    n[ok] /= length[ok]
    n[~ok] = (0.0, 1.0, 0.0)
    return n


def grid_faces(n_rows: int, n_cols: int, wrap_cols: bool = False) -> np.ndarray:
    """Two triangles per cell of an ``n_rows`` x ``n_cols`` vertex grid (row-major).

    Parameters
    ----------
    wrap_cols
        Join the last column to the first (a tube).

    Returns
    -------
    (F, 3) int32, F = 2 (n_rows - 1) (n_cols - 1 + wrap_cols).
    """
    r, c = np.meshgrid(np.arange(n_rows - 1), np.arange(n_cols - (0 if wrap_cols else 1)),
                       indexing="ij")
    c1 = (c + 1) % n_cols
    v00, v01 = r * n_cols + c, r * n_cols + c1
    v10, v11 = (r + 1) * n_cols + c, (r + 1) * n_cols + c1
    tris = np.stack([np.stack([v00, v10, v11], -1), np.stack([v00, v11, v01], -1)], -2)
    return tris.reshape(-1, 3).astype(np.int32)


def box_mesh(
    centre_m: np.ndarray, size_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An axis-aligned box with flat faces (trimesh's box, each triangle its own three vertices).

    Parameters
    ----------
    centre_m, size_m
        (3,) the box's centre and its extents along X, Y, Z, metres.

    Returns
    -------
    vertices_m (36, 3) float32, faces (12, 3) int32 counter-clockwise seen from
    outside, normals (36, 3) float32 (each vertex its face's).
    """
    import trimesh

    box = trimesh.creation.box(extents=np.asarray(size_m, dtype=float),
                               transform=trimesh.transformations.translation_matrix(np.asarray(centre_m, dtype=float)))
    box.unmerge_vertices()  # flat shading: no vertex shared between faces
    normals = np.repeat(box.face_normals, 3, axis=0)[np.argsort(box.faces.ravel())]
    return box.vertices.astype(np.float32), box.faces.astype(np.int32), normals.astype(np.float32)


@functools.lru_cache(maxsize=64)
def _capsule_template(n_around: int, n_along: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit tables of a capsule: half-circle angles (n_along//2 + 1,), ring (n_around, 2), faces.

    Cached (read-only arrays): the avatar's ten capsules are rebuilt every
    live frame, and these tables were half of the 0.12 ms each took.
    """
    t = np.linspace(-np.pi / 2, 0.0, n_along // 2 + 1)
    phi = np.linspace(0.0, 2 * np.pi, n_around, endpoint=False)
    ring = np.stack([np.cos(phi), np.sin(phi)], 1)
    faces = np.ascontiguousarray(grid_faces(2 * len(t), n_around, True)[:, ::-1])  # ccw from outside
    for a in (t, ring, faces):
        a.flags.writeable = False
    return t, ring, faces


def capsule_mesh(
    a_m: np.ndarray, b_m: np.ndarray, radius_m: float, n_around: int = 24, n_along: int = 12
) -> tuple[np.ndarray, np.ndarray]:
    """A capsule (a limb): a cylinder from ``a_m`` to ``b_m`` with hemispherical ends.

    Returns
    -------
    vertices_m (V, 3) float32, faces (F, 3) int32 counter-clockwise seen from outside
    (the faces array is shared between calls: read-only).
    """
    a = np.asarray(a_m, dtype=float)
    b = np.asarray(b_m, dtype=float)
    axis = b - a
    length = np.linalg.norm(axis)
    z = axis / length if length > 0.0 else np.array([0.0, 1.0, 0.0])  # a point to itself: a sphere
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    t, ring, faces = _capsule_template(n_around, n_along)
    # Profile: a half circle at each end, joined; (along-axis offset, radius) per ring.
    lower = np.stack([radius_m * np.sin(t), radius_m * np.cos(t)], 1)
    upper = np.stack([length - lower[::-1, 0], lower[::-1, 1]], 1)
    profile = np.concatenate([lower, upper])
    pts = (
        a
        + profile[:, None, 0:1] * z
        + profile[:, None, 1:2] * (ring[None, :, 0:1] * x + ring[None, :, 1:2] * y)
    )
    return pts.reshape(-1, 3).astype(np.float32), faces
