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


def _reads_forward(mesh, positions_m: np.ndarray, name: str) -> float:
    """Share of piece ``name``'s triangles on which, seen from outside, the image's right (u)
    crossed with its down (v: the renderer puts its top row at v = 0) points into the cloth,
    as on a page; triangles across a tube's seam (u wrapping round to 0) left out."""
    faces = mesh.outward_faces(positions_m, name)
    p0, p1, p2 = (positions_m[faces[:, k]] for k in range(3))
    t0, t1, t2 = (mesh.uv_m[faces[:, k]] for k in range(3))  # as the renderer and the mesh files take them
    e1, e2, d1, d2 = p1 - p0, p2 - p0, t1 - t0, t2 - t0
    det = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    keep = (np.abs(det) > 1e-12) & (np.maximum(np.abs(d1[:, 0]), np.abs(d2[:, 0])) < 0.1)
    # the surface's gradients along u and v, per triangle (the usual tangent-space solve)
    right = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2])[keep] / det[keep, None]
    down = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1])[keep] / det[keep, None]
    side = np.einsum("ij,ij->i", np.cross(right, down), np.cross(e1, e2)[keep])
    return float((side < 0).mean())


def test_a_pattern_reads_the_right_way_round_from_outside(mesh):
    """The skirt's u ran round it toward the wearer's right: a pattern's "UP" read "qU" on the
    skirt, and the right way on the sleeves and the upper body."""
    from kitsuke.cloth.simulation import ClothSimulation
    from kitsuke.core.body_pose import body_pose_from_motion
    from kitsuke.core.lower_body import lower_body_from_motion
    from kitsuke.core.mapping import find_mapping
    from kitsuke.experiment.paper_motions import paper_motion

    assert _reads_forward(mesh, mesh.rest_m, "skirt") == 1.0
    assert _reads_forward(mesh, mesh.rest_m, "obi") == 1.0
    assert _reads_forward(mesh, mesh.rest_m, "upper") > 0.95  # a few triangles fold at the collar
    motion = paper_motion("front_lift")  # the sleeves' rest is a layout: read them as worn
    mapping = find_mapping(motion.skeleton, "front_lift")
    pose = body_pose_from_motion(motion, lower_body_from_motion(motion, mapping), mapping)
    sim = ClothSimulation.build(load_garment("komon"), pose)
    for name in ("sleeve_l", "sleeve_r"):  # the left sleeve's layout faces in on this skeleton: mirrored
        assert _reads_forward(sim.mesh, sim.positions_m, name) > 0.9, name
    left, right = sim.mesh.pieces["sleeve_l"], sim.mesh.pieces["sleeve_r"]
    assert not np.array_equal(sim.mesh.uv_m[left.start:left.stop], mesh.uv_m[left.start:left.stop])
    np.testing.assert_array_equal(sim.mesh.uv_m[right.start:right.stop], mesh.uv_m[right.start:right.stop])


def test_the_pattern_stays_on_the_fabric_as_the_sleeves_move():
    """Decided per frame, a sleeve's mirror flipped whenever its panels' sense did in motion (the
    CMU walk's right sleeve on frames 17-21), and its pattern jumped a sleeve's width (33 cm)
    while the cloth moved 5-7 cm. It is decided once, when the kimono is dressed."""
    from kitsuke.cloth.run import corrected_pose, simulate_pose
    from kitsuke.render.scene import Look, kimono_layers
    from kitsuke.source.bvh import read_bvh
    from tests.paths import MOCAP

    clip = read_bvh(MOCAP / "cmu_02_01_walk.bvh")
    garment = load_garment("komon")
    run = simulate_pose(garment, corrected_pose(clip.motion, clip.mapping, "paper"), max_frames=24)
    m = run.sim.mesh
    turned = {bool(m.sleeve_turned(run.positions_m[f], "sleeve_r")) for f in range(24)}
    assert turned == {True, False}  # the panels' sense does flip in this walk
    for f in (0, 17, 23):
        layer = kimono_layers(run.positions_m[f], m, Look.of(garment))[0]
        np.testing.assert_array_equal(layer.uv, m.uv_m[: len(layer.uv)].astype(np.float32))
