"""Render meshes: face incidence, vertex normals, grid faces, boxes and capsules, checked by geometry."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from kitsuke.render.mesh import (
    Material,
    MeshLayer,
    box_mesh,
    capsule_mesh,
    face_incidence,
    grid_faces,
    vertex_normals,
)


def face_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(F, 3) cross products of the faces' edges (length twice the area), float64."""
    v = np.asarray(v, dtype=float)
    return np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])


def signed_volume_m3(v: np.ndarray, f: np.ndarray) -> float:
    """Volume enclosed by a closed triangle mesh (divergence theorem); positive when wound outward."""
    v = np.asarray(v, dtype=float)
    return float(np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6.0)


def distance_to_segment_m(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) distance of points p (N, 3) to the segment a-b."""
    ab = b - a
    t = np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def directed_edges(f: np.ndarray) -> np.ndarray:
    """(3F, 2) the directed edges of every face."""
    return np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])


# ---------------------------------------------------------------- face_incidence, vertex_normals

def test_face_incidence_marks_each_corner_once():
    """(V, F) with a 1 per corner: columns sum to 3, rows to the faces a vertex is in."""
    f = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    inc = face_incidence(f, 5)  # vertex 4 is in no face
    assert inc.shape == (5, 2)
    dense = inc.toarray()
    np.testing.assert_array_equal(dense, [[1, 1], [1, 0], [1, 1], [0, 1], [0, 0]])
    np.testing.assert_array_equal(inc @ np.array([10.0, 1.0]), [11.0, 10.0, 11.0, 1.0, 0.0])


def test_vertex_normals_follow_the_winding_and_reuse_the_incidence():
    """A ccw square in the XY plane has +Z normals, cw has -Z; a given incidence gives the same answer."""
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float64)
    f = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    n = vertex_normals(v, f)
    assert n.dtype == np.float32 and n.shape == (4, 3)
    np.testing.assert_allclose(n, np.tile([0, 0, 1], (4, 1)), atol=1e-7)
    np.testing.assert_allclose(vertex_normals(v, f[:, ::-1]), np.tile([0, 0, -1], (4, 1)), atol=1e-7)
    np.testing.assert_array_equal(vertex_normals(v, f, face_incidence(f, 4)), n)


def test_vertex_without_area_gets_the_up_default():
    """A vertex in no face, and the corners of a zero-area face, get (0, 1, 0), not NaN."""
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 1], [5, 5, 5], [2, 0, 0], [3, 0, 0], [4, 0, 0]], np.float32)
    f = np.array([[0, 2, 1], [4, 5, 6]], np.int32)  # the second face is a line: no area
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        n = vertex_normals(v, f)
    np.testing.assert_allclose(n[:3], np.tile([0, 1, 0], (3, 1)), atol=1e-7)  # ccw seen from +Y
    np.testing.assert_array_equal(n[3:], np.tile([0, 1, 0], (4, 1)))


# ---------------------------------------------------------------- grid_faces

def test_grid_faces_by_hand():
    """2 x 3 grid: two triangles per cell in row-major order; wrapping adds the last-to-first cell."""
    np.testing.assert_array_equal(grid_faces(2, 3), [[0, 3, 4], [0, 4, 1], [1, 4, 5], [1, 5, 2]])
    np.testing.assert_array_equal(
        grid_faces(2, 3, wrap_cols=True),
        [[0, 3, 4], [0, 4, 1], [1, 4, 5], [1, 5, 2], [2, 5, 3], [2, 3, 0]],
    )
    assert grid_faces(2, 3).dtype == np.int32


@pytest.mark.parametrize("rows, cols, wrap", [(5, 7, False), (4, 9, True), (2, 2, False)])
def test_grid_faces_count_and_consistent_orientation(rows, cols, wrap):
    """F = 2 (rows - 1) (cols - 1 + wrap); every index in range; each directed edge used once at most."""
    f = grid_faces(rows, cols, wrap_cols=wrap)
    assert f.shape == (2 * (rows - 1) * (cols - 1 + wrap), 3)
    assert f.min() == 0 and f.max() == rows * cols - 1
    e = directed_edges(f)
    assert len(np.unique(e, axis=0)) == len(e)  # consistently wound: no edge twice the same way
    # Laid flat (vertex (r, c) at x = c, y = -r) every triangle has the same winding and area 1/2.
    if not wrap:
        r, c = np.divmod(np.arange(rows * cols), cols)
        flat = np.stack([c, -r, np.zeros_like(r)], 1)
        np.testing.assert_allclose(face_normals(flat, f), np.tile(face_normals(flat, f[:1]), (len(f), 1)))
        assert abs(face_normals(flat, f[:1])[0, 2]) == pytest.approx(1.0)


# ---------------------------------------------------------------- box_mesh

def test_box_has_its_size_area_volume_and_outward_faces():
    """36 vertices (3 a face), 12 faces; corners at centre +- size/2; area 2(xy + yz + zx); volume xyz, wound outward."""
    centre, size = np.array([0.1, -0.2, 0.3]), np.array([0.4, 0.6, 1.0])
    v, f, n = box_mesh(centre, size)
    assert v.shape == (36, 3) and f.shape == (12, 3) and n.shape == (36, 3)
    assert (v.dtype, f.dtype, n.dtype) == (np.float32, np.int32, np.float32)
    np.testing.assert_allclose(v.min(0), centre - size / 2, atol=1e-6)
    np.testing.assert_allclose(v.max(0), centre + size / 2, atol=1e-6)
    np.testing.assert_allclose(np.abs(v - centre), np.broadcast_to(size / 2, v.shape), atol=1e-6)
    fn = face_normals(v, f)
    area = 0.5 * np.linalg.norm(fn, axis=1).sum()
    x, y, z = size
    assert area == pytest.approx(2 * (x * y + y * z + z * x), rel=1e-6)
    assert signed_volume_m3(v, f) == pytest.approx(x * y * z, rel=1e-5)
    # each triangle's winding normal is its vertices' stated normal, which points away from the centre
    unit = fn / np.linalg.norm(fn, axis=1, keepdims=True)
    np.testing.assert_allclose(unit, n[f[:, 0]], atol=1e-6)
    assert np.all(np.einsum("ij,ij->i", n, v - centre) > 0)
    assert sorted(map(tuple, np.unique(n, axis=0).astype(int))) == sorted(
        map(tuple, np.vstack([np.eye(3), -np.eye(3)]).astype(int)))


# ---------------------------------------------------------------- capsule_mesh

@pytest.mark.parametrize("n_around, n_along", [(24, 12), (16, 8), (12, 7)])
def test_capsule_counts_and_every_vertex_at_the_radius(n_around, n_along):
    """V = 2 (n_along // 2 + 1) n_around rings of points, all at the radius from the axis segment."""
    a, b, r = np.array([0.1, 0.2, 0.3]), np.array([0.4, 1.0, -0.2]), 0.07
    v, f = capsule_mesh(a, b, r, n_around=n_around, n_along=n_along)
    rings = 2 * (n_along // 2 + 1)
    assert v.shape == (rings * n_around, 3) and v.dtype == np.float32
    assert f.shape == (2 * (rings - 1) * n_around, 3) and f.dtype == np.int32
    assert f.min() == 0 and f.max() == len(v) - 1
    np.testing.assert_allclose(distance_to_segment_m(v.astype(float), a, b), r, atol=1e-6)
    # the poles: the farthest points along the axis are r beyond each end
    z = (b - a) / np.linalg.norm(b - a)
    along = (v - a) @ z
    assert along.min() == pytest.approx(-r, abs=1e-6)
    assert along.max() == pytest.approx(np.linalg.norm(b - a) + r, abs=1e-6)


@pytest.mark.parametrize("b", [[0.0, 0.8, 0.0], [0.6, 0.0, 0.0], [0.0, 0.0, -0.5], [0.5, 0.01, 0.02]])
def test_capsule_is_wound_outward_and_closed(b):
    """Every face with area faces away from the axis; each directed edge of non-zero length has its
    reverse once (watertight); the volume is a little under pi r^2 L + 4/3 pi r^3 (inscribed)."""
    a, b, r = np.zeros(3), np.asarray(b), 0.1
    v, f = capsule_mesh(a, b, r, n_around=32, n_along=16)
    v64 = v.astype(float)
    fn = face_normals(v64, f)
    big = np.linalg.norm(fn, axis=1) > 1e-12
    centroid = v64[f].mean(1)
    ab = b - a
    t = np.clip((centroid - a) @ ab / (ab @ ab), 0.0, 1.0)
    out = centroid - (a + t[:, None] * ab)
    assert np.all(np.einsum("ij,ij->i", fn[big], out[big]) > 0)
    e = directed_edges(f)
    e = e[np.linalg.norm(v64[e[:, 0]] - v64[e[:, 1]], axis=1) > 1e-9]
    fwd = {tuple(x) for x in e}
    assert len(fwd) == len(e)
    assert fwd == {(j, i) for i, j in e}
    length = np.linalg.norm(ab)
    exact = np.pi * r * r * length + 4.0 / 3.0 * np.pi * r**3
    vol = signed_volume_m3(v, f)
    assert 0.95 * exact < vol < exact


def test_capsule_faces_are_shared_and_read_only():
    """Capsules of the same resolution share one faces array, which cannot be written."""
    _, f1 = capsule_mesh([0, 0, 0], [0, 1, 0], 0.1, 10, 6)
    _, f2 = capsule_mesh([1, 0, 0], [1, 0, 2], 0.3, 10, 6)
    _, f3 = capsule_mesh([1, 0, 0], [1, 0, 2], 0.3, 12, 6)
    assert f1 is f2 and f3.shape != f1.shape
    with pytest.raises(ValueError, match="read-only"):
        f1[0, 0] = 1


def test_zero_length_capsule_is_a_sphere():
    """A capsule from a point to itself (a toe-less pose's ankle-to-toe bone) is a sphere, not NaN.

    Before the fix the axis was 0/0: every vertex NaN, with a RuntimeWarning.
    """
    c, r = np.array([0.2, 0.1, 0.4]), 0.05
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        v, f = capsule_mesh(c, c.copy(), r, n_around=16, n_along=8)
    assert np.isfinite(v).all()
    np.testing.assert_allclose(np.linalg.norm(v - c, axis=1), r, atol=1e-6)
    assert 0.9 * 4.0 / 3.0 * np.pi * r**3 < signed_volume_m3(v, f) < 4.0 / 3.0 * np.pi * r**3


# ---------------------------------------------------------------- MeshLayer, Material

def test_mesh_layer_defaults():
    """A layer without normals or uv leaves them None (the renderer fills them in); each gets its own Material."""
    v, f = capsule_mesh([0, 0, 0], [0, 1, 0], 0.1)
    a, b = MeshLayer("a", v, f), MeshLayer("b", v, f)
    assert a.normals is None and a.uv is None
    assert isinstance(a.material, Material) and a.material is not b.material
    assert a.material.colour == "#d8d0c0" and a.material.pattern is None
    with pytest.raises(AttributeError):
        a.material.wrap = 1.0  # frozen: change a look by replacing it


def test_vertex_normals_area_weighted_and_outward():
    # a vertex shared by a large triangle in the XY plane and a small one in the YZ plane
    v = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 0.1], [0, 0.1, 0]], np.float32)
    f = np.array([[0, 1, 2], [0, 4, 3]], np.int32)
    n = vertex_normals(v, f)
    expected = np.array([0.1 * 0.1 / 2, 0, 2 * 2 / 2])  # area-weighted +X and +Z
    np.testing.assert_allclose(n[0], expected / np.linalg.norm(expected), atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-6)
    # capsule along Y: normals on the cylinder point radially outwards
    cv, cf = capsule_mesh([0, 0, 0], [0, 1, 0], 0.2, n_around=32, n_along=12)
    cn = vertex_normals(cv, cf)
    mid = (cv[:, 1] > -1e-6) & (cv[:, 1] < 1 + 1e-6)  # the rings where the cylinder starts, ends
    radial = cv[mid] * [1, 0, 1]
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", cn[mid], radial).min() > 0.95
    assert grid_faces(3, 4).shape == (12, 3) and grid_faces(3, 4, wrap_cols=True).shape == (16, 3)
