"""Real rendering through EGL (Mesa llvmpipe here), checked by measurement."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.path import Path as PolyPath

from kitsuke.render.camera import Camera, Intrinsics
from kitsuke.render.mesh import box_mesh, capsule_mesh
from kitsuke.render.patterns import ichimatsu
from kitsuke.render.renderer import Material, MeshLayer, Renderer

W, H = 320, 240
K = Intrinsics(fx_px=300.0, fy_px=300.0, cx_px=161.3, cy_px=118.7, width_px=W, height_px=H)


@pytest.fixture(scope="module")
def renderer(gl_context):
    r = Renderer(gl_context, W, H)
    yield r
    r.release()


def front_camera(distance_m: float = 2.0) -> Camera:
    return Camera.look_at(K, eye_m=[0.0, 0.0, distance_m], target_m=[0.0, 0.0, 0.0])


def quad(half_m: float = 0.5, z_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32) * half_m
    v[:, 2] = z_m
    return v, np.array([[0, 1, 2], [0, 2, 3]], np.int32)


def pixel_centres_inside(polygon_px: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixel centres inside a convex polygon given in pixels (u, v)."""
    vv, uu = np.mgrid[0:H, 0:W]
    pts = np.c_[uu.ravel(), vv.ravel()].astype(float)
    return PolyPath(polygon_px).contains_points(pts).reshape(H, W)


def bbox(mask: np.ndarray) -> tuple[int, int, int, int]:
    rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
    return rows[0], rows[-1], cols[0], cols[-1]


def test_quad_covers_its_projected_box_within_one_pixel(renderer):
    cam = front_camera(2.0)
    v, f = quad(0.5)
    mask = renderer.render_layer_alone(MeshLayer("quad", v, f), cam)
    uv = cam.project(v)
    r0, r1, c0, c1 = bbox(mask)
    assert abs(r0 - uv[:, 1].min()) <= 1 and abs(r1 - uv[:, 1].max()) <= 1
    assert abs(c0 - uv[:, 0].min()) <= 1 and abs(c1 - uv[:, 0].max()) <= 1
    # 0.5 m at 2 m with fx 300 -> 75 px half-width; pixel count = area within a perimeter
    side = uv[:, 0].max() - uv[:, 0].min()
    assert side == pytest.approx(150.0)
    assert abs(mask.sum() - side * side) <= 4 * side


def test_oblique_box_silhouette_matches_projected_corners(renderer):
    cam = Camera.look_at(K, eye_m=[1.3, 1.1, 2.2], target_m=[0.05, 0.1, 0.0])
    v, f, n = box_mesh([0.1, 0.15, -0.1], [0.5, 0.7, 0.4])
    frame = renderer.render_frame([MeshLayer("box", v, f, n)], cam)
    mask = frame.masks["box"]
    uv = cam.project(v)
    from scipy.spatial import ConvexHull

    hull = uv[ConvexHull(uv).vertices]
    expected = pixel_centres_inside(hull)
    r0, r1, c0, c1 = bbox(mask)
    assert abs(r0 - uv[:, 1].min()) <= 1 and abs(r1 - uv[:, 1].max()) <= 1
    assert abs(c0 - uv[:, 0].min()) <= 1 and abs(c1 - uv[:, 0].max()) <= 1
    # disagreements only on the outline (hull perimeter in pixels)
    perimeter = np.linalg.norm(np.diff(np.r_[hull, hull[:1]], axis=0), axis=1).sum()
    assert (mask != expected).sum() <= 0.5 * perimeter
    # alpha is exactly the mask; the image is shaded (faces of different brightness)
    alpha = frame.colour[..., 3]
    np.testing.assert_array_equal(alpha == 255, mask)
    assert np.all(alpha[~mask] == 0)
    grey = frame.colour[..., :3][mask].astype(float).mean(axis=1)
    assert grey.min() > 20 and grey.max() - grey.min() > 30


def test_depth_in_metres_front_quad_and_tilted_plane(renderer):
    cam = front_camera(2.0)
    v, f = quad(0.5, z_m=-0.35)  # 2.35 m along the axis
    depth = renderer.render_depth_m([MeshLayer("q", v, f)], cam)
    mask = np.isfinite(depth)
    assert mask.sum() > 5000
    assert np.abs(depth[mask] - 2.35).max() < 0.01
    assert np.all(np.isinf(depth[~mask]))
    # a plane tilted 50 degrees about the vertical: depth per pixel from the ray
    c, s = np.cos(np.radians(50)), np.sin(np.radians(50))
    vt = (v - [0, 0, -0.35]) @ np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]).T + [0, 0, -0.35]
    depth = renderer.render_depth_m([MeshLayer("q", vt.astype(np.float32), f)], cam)
    mask = np.isfinite(depth)
    vv, uu = np.nonzero(mask)
    rays = np.c_[(uu - K.cx_px) / K.fx_px, (vv - K.cy_px) / K.fy_px, np.ones(len(uu))]
    pc = cam.to_camera(vt[:3])
    normal = np.cross(pc[1] - pc[0], pc[2] - pc[0])
    z = (normal @ pc[0]) / (rays @ normal)
    assert np.ptp(z) > 0.3  # the plane really is tilted in depth
    assert np.abs(depth[mask] - z).max() < 0.01


def test_capsule_behind_another_gives_depth_ordered_masks(renderer):
    cam = Camera.look_at(K, eye_m=[0.2, 0.9, 3.0], target_m=[0.0, 0.6, 0.0])
    lv, lf = capsule_mesh([0.2, 0.05, -0.25], [0.2, 0.9, -0.25], 0.07)  # a leg, behind
    kv, kf = capsule_mesh([0.0, 0.45, 0.1], [0.0, 1.1, 0.1], 0.22)  # the kimono, in front
    leg = MeshLayer("leg", lv, lf, material=Material(colour="#c08060"))
    kimono = MeshLayer("kimono", kv, kf, material=Material(colour="#203060"))
    masks = renderer.render_masks([leg, kimono], cam)
    depth = renderer.read_depth_m()
    leg_alone = renderer.render_layer_alone(leg, cam)
    kimono_alone = renderer.render_layer_alone(kimono, cam)
    hidden = leg_alone & kimono_alone
    assert hidden.sum() > 400 and (leg_alone & ~kimono_alone).sum() > 400
    assert not (masks["leg"] & masks["kimono"]).any()
    np.testing.assert_array_equal(masks["kimono"], kimono_alone)
    np.testing.assert_array_equal(masks["leg"], leg_alone & ~kimono_alone)
    # "leg pixels outside the kimono mask": what the correction must drive to zero
    assert masks["leg"].sum() == (leg_alone & ~masks["kimono"]).sum()
    # depth-tested, not painter's: the order of the layers does not matter
    swapped = renderer.render_masks([kimono, leg], cam)
    for name in ("leg", "kimono"):
        np.testing.assert_array_equal(swapped[name], masks[name])
    # where both overlap the depth is the kimono's, nearer than the leg's axis
    leg_axis_depth = cam.depth_m([[0.2, 0.7, -0.25]])[0]
    assert np.all(depth[hidden] < leg_axis_depth - 0.2)


def test_pattern_texture_shows_both_colours(renderer):
    cam = front_camera(2.0)
    v, f = quad(0.5)
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
    tex = ichimatsu("#000000", "#ffffff", tile_px=64)
    layer = MeshLayer("cloth", v, f, uv=uv, material=Material(pattern=tex, uv_scale=2.0,
                                                                rim=0.0))
    rgba = renderer.render([layer], cam)
    mask = rgba[..., 3] == 255
    grey = rgba[..., :3][mask].astype(float).mean(1)
    dark, light = (grey < 60).mean(), (grey > 150).mean()
    assert dark > 0.35 and light > 0.35, (dark, light)
    # 2 tiles of 2x2 squares across 150 px: the top-left quarter holds 4 squares' corners
    uvp = cam.project(v)
    c0, r0 = int(np.ceil(uvp[:, 0].min())), int(np.ceil(uvp[:, 1].min()))
    a = rgba[r0 + 10, c0 + 10, :3].mean()
    b = rgba[r0 + 10, c0 + 10 + 37, :3].mean()  # one square (37.5 px) to the right
    assert abs(a - b) > 80


def test_two_sided_back_face_is_lit(renderer):
    v, f = quad(0.5)
    layer = MeshLayer("q", v, f)
    front = renderer.render([layer], front_camera(2.0))
    back = renderer.render([layer], Camera.look_at(K, [0, 0, -2.0], [0, 0, 0]))
    fm, bm = front[..., 3] == 255, back[..., 3] == 255
    assert abs(int(fm.sum()) - int(bm.sum())) <= 2 * 150
    assert back[..., :3][bm].mean() > 0.3 * front[..., :3][fm].mean() > 10


def test_vertices_update_in_place_each_frame(renderer):
    cam = front_camera(2.0)
    v, f = quad(0.3)
    layer = MeshLayer("moving", v, f)
    m0 = renderer.render_layer_alone(layer, cam)
    buffers = renderer._buffers["moving"]
    program = renderer.program
    layer.vertices_m = v + np.float32([0.2, 0.0, 0.0])
    m1 = renderer.render_layer_alone(layer, cam)
    assert renderer._buffers["moving"] is buffers and renderer.program is program
    shift = bbox(m1)[2] - bbox(m0)[2]
    assert abs(shift - 300 * 0.2 / 2) <= 1
    # a different vertex count rebuilds that layer's buffers
    vb, fb, nb = box_mesh([0, 0, 0], [0.2, 0.2, 0.2])
    renderer.render_layer_alone(MeshLayer("moving", vb, fb, nb), cam)
    assert renderer._buffers["moving"] is not buffers


def test_bad_input_is_refused(renderer):
    v, f = quad(0.5)
    small = Camera.look_at(Intrinsics.from_fov(100, 80, 1.0), [0, 0, 2], [0, 0, 0])
    with pytest.raises(ValueError, match="camera is 100x80"):
        renderer.render([MeshLayer("a", v, f)], small)
    with pytest.raises(ValueError, match="unique"):
        renderer.render([MeshLayer("a", v, f), MeshLayer("a", v, f)], front_camera())
    with pytest.raises(ValueError, match="face indices"):
        renderer.render([MeshLayer("bad", v, f + 3)], front_camera())


def test_read_back_of_a_box_equals_the_full_frame_crop(gl_context):
    """``read_depth_m(box)`` and ``read_colour(box)`` read only those pixels, as the full reads have them."""
    r = Renderer(gl_context, 160, 120)
    cam = Camera.look_at(Intrinsics.from_fov(160, 120, np.radians(50.0)), [0.3, 0.4, 2.0], [0.0, 0.0, 0.0])
    v, f, n = box_mesh([0.0, 0.0, 0.0], [0.6, 0.4, 0.5])
    r.draw([MeshLayer("box", v, f, normals=n)], cam)
    full = r.read_depth_m()
    box = (20, 90, 35, 130)
    part = r.read_depth_m(box)
    assert part.shape == (70, 95)
    np.testing.assert_array_equal(part, full[20:90, 35:130])
    assert np.isfinite(part).any() and np.isinf(part).any()
    np.testing.assert_array_equal(r.read_colour(box), r.read_colour()[20:90, 35:130])
    r.release()
