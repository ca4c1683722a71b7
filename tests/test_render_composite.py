"""Compositing a render over a video frame: exact blend, bounding box, real images."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.render.camera import Camera, Intrinsics
from kitsuke.render.composite import alpha_bbox, composite_over
from kitsuke.render.context import headless_context
from kitsuke.render.mesh import capsule_mesh
from kitsuke.render.patterns import load_pattern, seigaiha
from kitsuke.render.renderer import Material, MeshLayer, Renderer
from tests.paths import IMAGES


def reference(frame: np.ndarray, rgba: np.ndarray) -> np.ndarray:
    a = rgba[..., 3:4].astype(float) / 255
    return np.round(rgba[..., :3] * a + frame * (1 - a)).astype(np.uint8)


def test_blend_is_exactly_rounded_for_every_alpha():
    rng = np.random.default_rng(0)
    frame = rng.integers(0, 256, (64, 256, 3), dtype=np.uint8)
    rgba = rng.integers(0, 256, (64, 256, 4), dtype=np.uint8)
    rgba[0, :, 3] = np.arange(256)  # every alpha value
    rgba[1, :, 3], rgba[2, :, 3] = 0, 255
    out = composite_over(frame, rgba)
    np.testing.assert_array_equal(out, reference(frame, rgba))
    np.testing.assert_array_equal(out[1], frame[1])
    np.testing.assert_array_equal(out[2], rgba[2, :, :3])


def test_only_the_alpha_bounding_box_is_touched():
    rng = np.random.default_rng(1)
    frame = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    original = frame.copy()
    rgba = rng.integers(0, 256, (48, 64, 4), dtype=np.uint8)
    rgba[..., 3] = 0
    assert alpha_bbox(rgba[..., 3]) is None
    same = composite_over(frame, rgba)
    np.testing.assert_array_equal(same, frame)
    assert same is not frame
    rgba[10:20, 30:33, 3] = 200
    rgba[25, 5, 3] = 1
    assert alpha_bbox(rgba[..., 3]) == (10, 26, 5, 33)
    # in place: the frame itself is blended, inside the box only
    out = composite_over(frame, rgba, out=frame)
    assert out is frame
    np.testing.assert_array_equal(frame, reference(original, rgba))
    mask = np.zeros((48, 64), bool)
    mask[10:26, 5:33] = True
    np.testing.assert_array_equal(frame[~mask], original[~mask])


def test_bbox_matches_brute_force_on_random_sparse_alpha():
    rng = np.random.default_rng(2)
    for _ in range(50):
        alpha = (rng.random((30, 40)) > 0.995).astype(np.uint8) * rng.integers(1, 256)
        got = alpha_bbox(alpha)
        rows, cols = np.nonzero(alpha)
        if rows.size == 0:
            assert got is None
        else:
            assert got == (rows.min(), rows.max() + 1, cols.min(), cols.max() + 1)


def test_real_render_over_real_photo():
    photo = load_pattern(IMAGES / "messi5.jpg")[:340, :548]  # even size, as video needs
    h, w = photo.shape[:2]
    ctx = headless_context()
    try:
        r = Renderer(ctx, w, h)
        cam = Camera.look_at(Intrinsics.from_fov(w, h, np.radians(45)), [0, 1.0, 3.0], [0, 1.0, 0])
        v, f = capsule_mesh([0.3, 0.6, 0], [0.3, 1.5, 0], 0.25)
        layer = MeshLayer("kimono", v, f, material=Material(pattern=seigaiha(), uv_scale=4))
        frame = r.render_frame([layer], cam)
    finally:
        r.release()
        ctx.release()
    out = composite_over(photo, frame.colour)
    mask = frame.masks["kimono"]
    assert 0.05 < mask.mean() < 0.5
    np.testing.assert_array_equal(out[mask], frame.colour[..., :3][mask])
    np.testing.assert_array_equal(out[~mask], photo[~mask])
    assert out[mask].std() > 10  # the pattern shows


def test_shape_mismatch_is_refused():
    with pytest.raises(ValueError, match="rgba"):
        composite_over(np.zeros((4, 4, 3), np.uint8), np.zeros((4, 5, 4), np.uint8))
    with pytest.raises(ValueError, match="frame"):
        composite_over(np.zeros((4, 4), np.uint8), np.zeros((4, 4, 4), np.uint8))


def test_an_out_of_its_own_gets_the_frame_outside_the_box():
    """``out`` another array (the caller's buffer, full of an older picture): outside the alpha's
    box it reads as the frame, inside as the blend."""
    rng = np.random.default_rng(2)
    frame = rng.integers(0, 256, (24, 32, 3), dtype=np.uint8)
    rgba = np.zeros((24, 32, 4), np.uint8)
    rgba[5:9, 10:14] = [200, 100, 50, 180]
    out = np.full_like(frame, 7)
    got = composite_over(frame, rgba, out=out)
    assert got is out
    np.testing.assert_array_equal(out, reference(frame, rgba))
