"""The cloth benchmark's tube-and-legs scene (benchmarks/peers/scene.py): geometry, motion, metrics.

The peers themselves (Newton Style3D, MuJoCo flex) are an optional extra and
are not exercised here.
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.peers.scene import (
    TubeScene,
    capsule_penetration_m,
    edge_strain,
    metrics,
)


@pytest.fixture(scope="module")
def scene() -> TubeScene:
    return TubeScene()


@pytest.fixture(scope="module")
def coarse() -> TubeScene:
    return TubeScene(around=12, rings=6)


def test_default_sizes(scene):
    assert scene.n_vertices == 1920 == len(scene.rest_vertices_m)
    assert scene.triangles.shape == (2 * 48 * 39, 3)
    assert scene.triangles.dtype == np.int32
    assert scene.edges.dtype == np.int32
    # rings + verticals + one diagonal per quad, each once
    assert scene.edges.shape == (48 * 40 + 2 * 48 * 39, 2)
    assert len(np.unique(np.sort(scene.edges, 1), axis=0)) == len(scene.edges)
    assert scene.n_frames() == 90
    assert scene.frame_dt_s == pytest.approx(1 / 30)


def test_coarse_resolution(coarse):
    assert coarse.n_vertices == 72
    assert coarse.triangles.shape == (2 * 12 * 5, 3)
    assert coarse.triangles.max() == 71


def test_ring_radius_and_heights(scene):
    v = scene.rest_vertices_m
    np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 2]), 0.17, atol=1e-12)
    assert v[:, 1].max() == pytest.approx(0.95)
    assert v[:, 1].min() == pytest.approx(0.15)


def test_rest_lengths_positive_and_match(scene):
    assert np.all(scene.rest_lengths_m > 0)
    np.testing.assert_allclose(edge_strain(scene, scene.rest_vertices_m), 0.0, atol=1e-12)


def test_pinned_ring_is_the_top(scene):
    v = scene.rest_vertices_m
    assert len(scene.top_ring) == 48
    np.testing.assert_allclose(v[scene.top_ring, 1], 0.95)
    assert np.sum(np.isclose(v[:, 1], 0.95)) == 48
    np.testing.assert_allclose(scene.waist_m(1.7), v[scene.top_ring])


def test_normals_point_outward(scene):
    v = scene.rest_vertices_m
    t = scene.triangles
    n = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    centre = v[t].mean(1)
    radial = centre * [1.0, 0.0, 1.0]
    assert np.all(np.einsum("ij,ij->i", n, radial) > 0)


def test_mass_matches_fabric(scene):
    m = scene.vertex_masses_kg()
    assert np.all(m > 0)
    # the polygon's area is a little under the cylinder's 2 pi r h
    area = scene.triangle_areas_m2().sum()
    assert area == pytest.approx(2 * np.pi * 0.17 * 0.8, rel=2e-3)
    assert m.sum() == pytest.approx(0.25 * area)


def test_metrics_zero_on_rest_tube_with_legs_inside(scene):
    for t in (0.0, 0.25, 2.9):
        m = metrics(scene, scene.rest_vertices_m, t)
        assert m["penetration_m"] == 0.0
        assert abs(m["max_strain"]) < 1e-12
    # the legs really are inside: hips within the tube, ankles above its hem
    caps = scene.leg_capsules(0.0)
    assert np.all(np.hypot(caps[..., 0], caps[..., 2]) + scene.leg_radius_m < scene.radius_m)


def test_penetration_detected_through_wall(scene):
    caps = scene.leg_capsules(0.0).copy()
    caps[0, :, 0] = scene.radius_m  # left leg moved onto the +X wall
    m = metrics(scene, scene.rest_vertices_m, capsules_m=caps)
    assert m["penetration_m"] == pytest.approx(scene.leg_radius_m, abs=1e-9)
    caps[0, :, 0] = scene.radius_m + 0.03
    m = metrics(scene, scene.rest_vertices_m, capsules_m=caps)
    assert m["penetration_m"] == pytest.approx(scene.leg_radius_m - 0.03, abs=1e-9)


def test_penetration_uses_the_segment_not_the_line():
    caps = np.array([[[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    p = np.array([[0.0, 1.05, 0.0], [0.0, 1.2, 0.0], [0.02, 0.5, 0.0]])
    np.testing.assert_allclose(capsule_penetration_m(p, caps, 0.1), [0.05, 0.0, 0.08])


def test_strain_of_a_stretched_tube(coarse):
    v = coarse.rest_vertices_m * [1.0, 1.02, 1.0]  # every vertical 2 % longer
    assert metrics(coarse, v)["max_strain"] > 0.015


def test_motion_profile(scene):
    assert scene.swing_rad(0.0) == 0.0 == scene.swing_rad(0.5)
    assert scene.swing_rad(1.5) == pytest.approx(np.deg2rad(35))
    assert scene.swing_rad(1.0) == pytest.approx(np.deg2rad(17.5))
    assert scene.swing_rad(2.5) == pytest.approx(0.0, abs=1e-12)
    assert scene.swing_rad(2.9) == 0.0
    caps = scene.leg_capsules_many(np.arange(scene.n_frames()) * scene.frame_dt_s)
    assert caps.shape == (90, 2, 2, 3)
    # the left leg and both hips never move; the legs keep their length
    np.testing.assert_allclose(caps[:, 0], caps[:1, 0].repeat(90, 0))
    np.testing.assert_allclose(caps[:, 1, 0], caps[:1, 1, 0].repeat(90, 0))
    np.testing.assert_allclose(np.linalg.norm(caps[:, :, 1] - caps[:, :, 0], axis=-1), 0.82)
    # at 1.5 s the right ankle is out forward (+Z) and to the right (-X)
    ankle = scene.leg_capsules(1.5)[1, 1] - scene.leg_capsules(0.0)[1, 1]
    assert ankle[2] > 0.2 and ankle[0] < -0.2
    # smooth: the per-frame ankle step is largest mid-swing and small
    step = np.linalg.norm(np.diff(caps[:, 1, 1], axis=0), axis=1)
    assert step.max() < 0.03


def test_metrics_shape_checked(scene):
    with pytest.raises(ValueError, match="1920"):
        metrics(scene, np.zeros((10, 3)))
