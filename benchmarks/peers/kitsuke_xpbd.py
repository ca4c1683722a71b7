"""The tube-and-legs scene in kitsuke's own XPBD kernel (``kitsuke.cloth.xpbd``), as a peer row.

Same settings as the kimono: 10 substeps a frame, one iteration each,
tethers from every vertex to the top of its column, strain limiting at the
scene's limit, capsule friction. No layer pairs (a tube has no overlap).
"""

from __future__ import annotations

import time

import numpy as np

from benchmarks.peers.scene import TubeScene, metrics
from kitsuke.cloth import xpbd


def run(scene: TubeScene, seconds: float, substeps: int = 10) -> dict:
    """Simulate the first ``seconds`` of ``scene``; per-frame time and metrics like the other peers."""
    n_frames = scene.n_frames(seconds)
    x = scene.rest_vertices_m.astype(np.float64).copy()
    v = np.zeros_like(x)
    p = np.zeros_like(x)
    inv_mass = 1.0 / scene.vertex_masses_kg()
    pins = scene.top_ring.astype(np.int64)
    inv_mass[pins] = 0.0
    edges = scene.edges.astype(np.int64)
    rest = scene.rest_lengths_m.astype(np.float64)
    compliance = np.zeros(len(edges))
    pull_only = np.zeros(len(edges), dtype=np.bool_)  # the triangle edges, all hard, as the peers get them
    strain_edges = np.arange(len(edges), dtype=np.int64)
    strain_ab, strain_f = xpbd.pack_strain_edges(edges, rest, inv_mass, strain_edges, scene.stretch_limit)
    around = len(pins)
    ring = np.arange(len(x)) // around
    tether = np.stack([np.arange(len(x)), np.arange(len(x)) % around], 1)[ring > 0].astype(np.int64)
    tether_len = (scene.top_y_m - x[ring > 0, 1]) * (1.0 + 0.5 * scene.stretch_limit)
    radius = np.full(2, scene.leg_radius_m)
    mask = np.array([0b11], dtype=np.int64)
    group = np.zeros(len(x), dtype=np.int64)
    no_pairs = np.zeros((0, 2), dtype=np.int64)
    axis = np.array([scene.pelvis_m(0.0), [0.0, 1.0, 0.0]])
    dt = scene.frame_dt_s
    h = dt / substeps
    per_frame = []
    t_s = 0.0
    caps_prev = scene.leg_capsules(0.0)
    for _ in range(n_frames):
        t0, c0 = time.perf_counter(), time.process_time()
        for k in range(substeps):
            caps_now = scene.leg_capsules(t_s + h)
            target = scene.waist_m(t_s + h)
            xpbd.substep(
                x, v, p, inv_mass, pins, target, edges, rest, compliance, pull_only, strain_ab, strain_f,
                caps_prev, caps_now, radius, mask, group, scene.friction,
                no_pairs, tether, tether_len, axis, 0.0, 0.0, h, float(scene.gravity_m_s2[1]), 0.5, 0.0,
                1e30, 0.0,  # no speed cap, no air drag: the scene as the peers run it
            )
            caps_prev = caps_now
            t_s += h
        ms, cpu_ms = (time.perf_counter() - t0) * 1e3, (time.process_time() - c0) * 1e3
        per_frame.append({"ms": ms, "cpu_ms": cpu_ms, **metrics(scene, x, t_s)})
    timed = [f["ms"] for f in per_frame[1:]] or [per_frame[0]["ms"]]
    timed_cpu = [f["cpu_ms"] for f in per_frame[1:]] or [per_frame[0]["cpu_ms"]]
    return {
        "ms_per_frame": float(np.mean(timed)),
        # single-threaded (NUMBA_NUM_THREADS=1 where the caller pins it): CPU time, what other
        # processes took of the core left out, for ratios that hold on a loaded machine
        "cpu_ms_per_frame": float(np.mean(timed_cpu)),
        "cpu_ms_per_frame_median": float(np.median(timed_cpu)),
        "ms_per_frame_median": float(np.median(timed)),
        "warmup_s": per_frame[0]["ms"] / 1e3,  # numba kernels load from the on-disk cache
        "max_strain": max(f["max_strain"] for f in per_frame),
        "penetration_m": max(f["penetration_m"] for f in per_frame),
        "frames": n_frames,
        "per_frame": per_frame,
        "final_vertices_m": x,
        "notes": f"kitsuke numba XPBD, {substeps} substeps x 1 iteration, tethers, strain limiting, margin 0",
        "versions": {"numba": __import__("numba").__version__},
        "settings": {"substeps": substeps},
    }
