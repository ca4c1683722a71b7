"""Kimono meshes: resolution, the wrap (under-front right, over-front left), taper, UVs."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.cloth.body import body_measures
from kitsuke.cloth.garment import load_garment
from kitsuke.cloth.mesh import RestBody, build_garment_mesh


@pytest.fixture(scope="module")
def mesh():
    return build_garment_mesh(load_garment("komon"), RestBody.standard(body_measures("M")))


def test_default_skirt_has_at_least_2500_vertices(mesh):
    rows, cols = mesh.skirt_shape
    assert rows * cols >= 2500
    assert mesh.pieces["skirt"].stop == rows * cols
    assert mesh.n_vertices > mesh.n_sim > rows * cols  # sleeves simulated, upper and obi skinned


def test_faces_index_their_own_piece(mesh):
    for piece in mesh.pieces.values():
        assert piece.faces.min() >= piece.start and piece.faces.max() < piece.stop


def test_wrap_under_front_right_panel_over_front_left(mesh):
    rows, cols = mesh.skirt_shape
    grid = mesh.rest_m[: rows * cols].reshape(rows, cols, 3)
    top = grid[0]
    # The sheet starts at the under-front edge, on the wearer's left (+X) front,
    # and ends with the over-front edge on the wearer's right (-X) front.
    assert top[0, 0] > 0.0 and top[0, 2] > 0.0
    assert top[-1, 0] < 0.0 and top[-1, 2] > 0.0
    # Going from the first column it heads rightward (-X) across the front first.
    assert top[1, 0] < top[0, 0]


def test_over_layer_lies_outside_under_layer(mesh):
    over, under = mesh.layer_pairs.T
    r = np.hypot(mesh.rest_m[:, 0], mesh.rest_m[:, 2] + 0.01)
    assert len(over) > 100
    assert (r[over] > r[under]).all()


def test_skirt_narrows_toward_the_hem(mesh):
    rows, cols = mesh.skirt_shape
    grid = mesh.rest_m[: rows * cols].reshape(rows, cols, 3)
    width = lambda ring: np.ptp(ring[:, 0])
    assert width(grid[-1]) < 0.95 * width(grid[0])
    assert grid[-1, :, 1].max() < grid[0, :, 1].min()  # hem below the obi line


def test_uvs_are_metres_of_fabric(mesh):
    rows, cols = mesh.skirt_shape
    uv = mesh.uv_m[: rows * cols]
    g = load_garment("komon")
    assert uv[:, 0].max() == pytest.approx(g.hem_width_m)
    assert mesh.uv_m.shape == (mesh.n_vertices, 2)


def test_edge_rest_lengths_match_rest_shape(mesh):
    e = mesh.edges
    d = np.linalg.norm(mesh.rest_m[e[:, 0]] - mesh.rest_m[e[:, 1]], axis=1)
    np.testing.assert_allclose(d, mesh.edge_rest_m)
    assert (mesh.edge_rest_m > 1e-4).all()
