"""Renderer speed: a ~10k-triangle textured cloth whose vertices move every frame.

Per frame: area-weighted normals, buffer writes (VBO.write), draw, colour
read-back, composite over a video frame. Best of N at 640x480 and 1280x720,
with the stages timed apart, and peers in the same run so a noisy machine
still gives a stable ratio: the read-back alone, and the same scene drawn by
matplotlib (Poly3DCollection, Agg) at 640x480. Goal (issue 5): at most 10 ms
a frame at 640x480 on the software driver (Mesa llvmpipe).

    .venv/bin/python benchmarks/bench_render.py --out out/bench
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import cast

if not __package__:  # run as a file (make bench): the repository root, for the shared `benchmarks`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from benchmarks import output_folder, positive_int, write_json
from kitsuke.render.camera import Camera, Intrinsics
from kitsuke.render.composite import composite_over
from kitsuke.render.context import headless_context
from kitsuke.render.mesh import face_incidence, grid_faces, vertex_normals
from kitsuke.render.patterns import asanoha
from kitsuke.render.renderer import Material, MeshLayer, Renderer

SIZES = ((640, 480), (1280, 720))
N_ROWS, N_AROUND = 101, 50  # 100 x 50 quads = 10,000 triangles
N_POSES = 16


def cloth_poses(n_poses: int) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """A kimono-like tube (hem wider than the shoulders) rippling over ``n_poses`` frames.

    Returns (V, 3) float32 vertices per pose, (F, 3) faces, (V, 2) uv in metres.
    """
    s = np.linspace(0.0, 1.0, N_ROWS)[:, None]  # 0 at the shoulders, 1 at the hem
    phi = np.linspace(0.0, 2 * np.pi, N_AROUND, endpoint=False)[None, :]
    poses = []
    for k in range(n_poses):
        t = 2 * np.pi * k / n_poses
        radius = 0.17 + 0.08 * s + 0.015 * s * np.sin(5 * phi + 3 * s + t)
        y = 1.45 - 1.35 * s + 0.01 * np.sin(2 * phi - t)
        x = radius * np.cos(phi) + 0.04 * s * np.sin(t)
        z = radius * np.sin(phi) * 0.75
        poses.append(np.stack([x, y, z], -1).reshape(-1, 3).astype(np.float32))
    uv = np.stack(np.broadcast_arrays(phi * 0.2, s * 1.35), -1).reshape(-1, 2).astype(np.float32)
    return poses, grid_faces(N_ROWS, N_AROUND, wrap_cols=True), uv


def best_ms(fn: Callable[[int], object], repeats: int, per_call: int) -> float:
    """Best over ``repeats`` of the mean time of ``per_call`` calls ``fn(i)``, ms."""
    best = float("inf")
    for r in range(repeats):
        t = time.perf_counter()
        for i in range(per_call):
            fn(r * per_call + i)
        best = min(best, (time.perf_counter() - t) / per_call)
    return best * 1e3


def matplotlib_ms(poses: list[np.ndarray], faces: np.ndarray, repeats: int) -> float:
    """The same mesh, flat-coloured, through matplotlib's 3-D Agg pipeline at 640x480, ms."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from mpl_toolkits.mplot3d import Axes3D
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(6.4, 4.8), dpi=100)
    ax = cast(Axes3D, fig.add_axes((0, 0, 1, 1), projection="3d"))
    canvas = cast(FigureCanvasAgg, fig.canvas)  # Agg, above
    ax.set_axis_off()
    ax.set_xlim(-0.4, 0.4)
    ax.set_ylim(-0.4, 0.4)
    ax.set_zlim(0.0, 1.5)

    def frame(i: int) -> None:
        v = poses[i % len(poses)]
        tris = v[faces][..., [0, 2, 1]]  # matplotlib's z is up
        shade = 0.4 + 0.6 * np.abs(vertex_normals(v, faces)[faces].mean(1)[:, 2:3])
        for c in list(ax.collections):
            c.remove()
        ax.add_collection3d(Poly3DCollection(tris, facecolors=shade * [0.55, 0.2, 0.25]))
        canvas.draw()
        np.asarray(canvas.buffer_rgba())

    ms = best_ms(frame, repeats, 1)
    plt.close(fig)
    return ms


def bench_size(ctx, width: int, height: int, poses, faces, uv, repeats: int, per_call: int):
    renderer = Renderer(ctx, width, height)
    cam = Camera.look_at(
        Intrinsics.from_fov(width, height, np.radians(40)), np.array([0.3, 1.0, 2.6]), np.array([0.0, 0.8, 0.0])
    )
    material = Material(pattern=asanoha(tile_px=256), uv_scale=5.0)
    layer = MeshLayer("kimono", poses[0], faces, uv=uv, material=material)
    rng = np.random.default_rng(0)
    video = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    out = np.empty_like(video)
    incidence = face_incidence(faces, len(poses[0]))  # as the renderer keeps it

    def full(i: int) -> None:
        layer.vertices_m = poses[i % len(poses)]
        rgba = renderer.render([layer], cam)
        composite_over(video, rgba, out=out)

    def draw_only(i: int) -> None:
        layer.vertices_m = poses[i % len(poses)]
        renderer.draw([layer], cam)
        renderer.ctx.finish()

    rgba = renderer.render([layer], cam)
    full(0)  # warm-up: buffers, texture, shader compile
    row = {
        "size": f"{width}x{height}",
        "triangles": len(faces),
        "coverage": float((rgba[..., 3] > 0).mean()),
        "frame_ms": best_ms(full, repeats, per_call),
        "normals_ms": best_ms(
            lambda i: vertex_normals(poses[i % len(poses)], faces, incidence), repeats, per_call
        ),
        "draw_ms": best_ms(draw_only, repeats, per_call),
        "readback_ms": best_ms(lambda i: renderer.read_colour(), repeats, per_call),
        "composite_ms": best_ms(lambda i: composite_over(video, rgba, out=out), repeats,
                                per_call),
    }
    renderer.release()
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bench_render", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench", help="folder for bench_render.json (default out/bench, from where it runs)")
    ap.add_argument("--repeats", type=positive_int, default=9, help="timed passes; the best is kept (default 9)")
    ap.add_argument("--frames", type=positive_int, default=12, help="frames per timed repeat")
    args = ap.parse_args(argv)
    path = output_folder(ap.prog, args.out, "bench_render.json") / "bench_render.json"
    poses, faces, uv = cloth_poses(N_POSES)
    ctx = headless_context()
    rows = [bench_size(ctx, w, h, poses, faces, uv, args.repeats, args.frames) for w, h in SIZES]
    mpl = matplotlib_ms(poses, faces, max(2, args.repeats // 2))
    base = rows[0]
    ratios = {
        "matplotlib_over_renderer_640x480": mpl / base["frame_ms"],
        "frame_over_readback_640x480": base["frame_ms"] / base["readback_ms"],
    }
    print(f"{'size':>10} | {'frame ms':>8} | {'normals':>7} | {'upd+draw':>8} | {'readback':>8} | "
          f"{'composite':>9} | coverage")
    for r in rows:
        print(f"{r['size']:>10} | {r['frame_ms']:8.2f} | {r['normals_ms']:7.2f} | "
              f"{r['draw_ms']:8.2f} | {r['readback_ms']:8.2f} | {r['composite_ms']:9.2f} | "
              f"{r['coverage']:.0%}")
    print(f"matplotlib Poly3DCollection/Agg, 640x480, same mesh: {mpl:.0f} ms "
          f"({ratios['matplotlib_over_renderer_640x480']:.0f}x the renderer's frame)")
    print(f"frame / read-back alone at 640x480: {ratios['frame_over_readback_640x480']:.1f}x")
    goal_ok = base["frame_ms"] <= 10.0
    print(f"goal <= 10 ms a frame at 640x480: {'met' if goal_ok else 'NOT met'}")
    doc = {
        "benchmark": "bench_render",
        "renderer": ctx.info["GL_RENDERER"],
        "gl_version": ctx.info["GL_VERSION"],
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "repeats": args.repeats,
        "frames_per_repeat": args.frames,
        "rows": rows,
        "matplotlib_640x480_ms": mpl,
        "ratios": ratios,
        "goal_ms_640x480": 10.0,
        "goal_met": goal_ok,
    }
    write_json(ap.prog, path, doc)
    print(f"wrote {path}")
    ctx.release()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
