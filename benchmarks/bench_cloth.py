"""Cloth speed and diagnostics: the default kimono on the shared clips and the paper's motions.

For each motion, raw and corrected (paper method): ms per 1/30 s frame (the
whole kimono: skirt, sleeves, skinned upper body and obi, diagnostics
included), the worst skirt strain, the deepest leg point outside the skirt,
resets and skirt re-dressings (each frame timed in wall-clock and in CPU time,
``process_time``: the solver is single-threaded, so CPU time leaves out what
other processes took of the core). Then a looped soak, and the tube-and-legs scene against the
reference peers when ``kitsuke[peers]`` is installed, and the kimono's time a
frame over the tube scene's in kitsuke's own solver, a peer in the same run
(CPU time and wall-clock). One core.
Goal (issue 3): the skirt at most 8 ms a frame, the whole kimono within
about 12 ms.

    .venv/bin/python -m benchmarks.bench_cloth --out out/bench [--seconds 3] [--soak-minutes 10]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

if not __package__:  # run as a file: the repository root, for the shared `benchmarks`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import (
    non_negative_float,
    one_line_errors,
    output_folder,
    positive_float,
    write_json,
)
from kitsuke.cloth.garment import load_garment
from kitsuke.cloth.run import ClothRun, corrected_pose, solver_frames, solver_stride
from kitsuke.cloth.simulation import ClothSimulation, SolverSettings
from kitsuke.core.mapping import find_mapping
from kitsuke.errors import KitsukeInputError
from kitsuke.experiment.paper_motions import PAPER_MOTIONS, paper_motion
from kitsuke.source.bvh import read_bvh

MOCAP = Path(__file__).resolve().parents[2] / "shared" / "data" / "mocap"


def motion_names() -> list[str]:
    """The names ``motions`` yields, in its order, without reading a clip."""
    return list(PAPER_MOTIONS) + [path.stem for path in sorted(MOCAP.glob("*.bvh"))]


def motions(only: set[str] | None = None):
    """(name, motion, joint mapping) of the paper's two motions, then each shared clip; only those
    named in ``only`` (None: all), the others not read."""
    for name in PAPER_MOTIONS:
        if only is None or name in only:
            m = paper_motion(name)
            yield name, m, find_mapping(m.skeleton, name)
    for path in sorted(MOCAP.glob("*.bvh")):
        if only is None or path.stem in only:
            clip = read_bvh(path)
            yield path.stem, clip.motion, clip.mapping


def simulate_timed(garment, pose, max_frames: int, tailor: bool = False) -> tuple[ClothRun, np.ndarray]:
    """``simulate_pose(garment, pose, max_frames=max_frames, keep_positions=False, tailor=tailor)``
    (its loop, as ``kitsuke.cloth.run`` has it), each frame also timed in CPU time: the run and its
    (F,) CPU ms a frame."""
    frames = solver_frames(pose, max_frames)
    sim = ClothSimulation.build(garment, pose, body="M", settings=SolverSettings(), tailor=tailor)
    dt = pose.frame_time_s * solver_stride(pose)
    diags, wall_ms, cpu_ms = [], np.empty(len(frames)), np.empty(len(frames))
    for i, f in enumerate(frames):
        t0, c0 = time.perf_counter(), time.process_time()
        diags.append(sim.step_frame(pose, f, dt))
        wall_ms[i] = (time.perf_counter() - t0) * 1000.0
        cpu_ms[i] = (time.process_time() - c0) * 1000.0
    return ClothRun(frames, np.empty((0, sim.mesh.n_vertices, 3), np.float32), diags, wall_ms, sim), cpu_ms


def skirt_solver_ms(garment, pose, n_frames: int) -> tuple[float, float]:
    """Median ms a 1/30 s frame of the solver on the lower skirt alone: (wall clock, CPU time).

    The whole kimono is stepped as usual; after each frame, the skirt's own
    state (its vertices, edges, strain edges, tethers, front layers) takes
    the same substeps on a copy, timed on its own: the skirt without the
    sleeves, the skinning and the diagnostics.
    """
    from kitsuke.cloth import xpbd
    from kitsuke.cloth.simulation import LAYER_GAP_M, LAYER_REACH_M, _frame_of

    sim = ClothSimulation.build(garment, pose)
    m, st = sim.mesh, sim.settings
    n = m.pieces["skirt"].stop
    keep = (m.edges[:, 0] < n) & (m.edges[:, 1] < n)
    new_index = np.cumsum(keep) - 1
    edges, rest, comp, pull_only = m.edges[keep], m.edge_rest_m[keep], sim._compliance[keep], sim._pull_only[keep]
    strain = new_index[sim._skirt_edges[keep[sim._skirt_edges]]].astype(np.int64)
    strain_ab, strain_f = xpbd.pack_strain_edges(edges, rest, sim._inv_mass[:n], strain, garment.stretch_limit)
    tk = (m.tethers[:, 0] < n) & (m.tethers[:, 1] < n)
    tethers, tlen = m.tethers[tk], sim._tether_len[tk]
    pins = sim._pins[sim._pins < n]
    stride = solver_stride(pose)
    times, cpu = [], []
    for f in range(0, min(pose.n_frames, n_frames * stride), stride):
        kp, up = pose.keypoints_m[f], pose.up_at(f)
        caps0 = sim._last_pose()[0].copy()
        sim.step(kp, 1 / 30, pelvis_up=up)
        x, v, p = sim._x[:n].copy(), sim._v[:n].copy(), np.empty((n, 3))
        caps1 = sim.body.endpoints_m(kp, up)
        target = sim._targets(kp, _frame_of(kp, up))[: len(pins)]
        axis = np.array([kp[0], [0.0, 1.0, 0.0]])
        h = 1 / 30 / st.substeps
        t0, c0 = time.perf_counter(), time.process_time()
        for k in range(st.substeps):
            cp = caps0 + k / st.substeps * (caps1 - caps0)
            cn = caps0 + (k + 1) / st.substeps * (caps1 - caps0)
            xpbd.substep(x, v, p, sim._inv_mass[:n], pins, target, edges, rest, comp, pull_only, strain_ab, strain_f,
                         cp, cn, sim.body.radii_m, sim._cap_mask, sim._group[:n],
                         garment.friction, m.layer_pairs, tethers, tlen, axis, LAYER_GAP_M, LAYER_REACH_M, h,
                         st.gravity_m_s2, st.damping_per_s, st.margin_m, st.speed_cap_m_s,
                         st.drag_per_m(garment.mass_kg_m2))
        times.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    return float(np.median(times[1:] or times)), float(np.median(cpu[1:] or cpu))  # the first frame compiles


def soak(garment, minutes: float) -> dict:
    """Corrected shared clips looped back and forth for ``minutes`` of simulated time."""
    frames_left = int(minutes * 60 * 30)
    total: dict[str, Any] = {"frames": 0, "resets": 0, "redresses": 0, "unstable": 0, "nan": False, "tailored": []}
    t0 = time.perf_counter()
    for path in sorted(MOCAP.glob("*.bvh")):
        if frames_left <= 0:
            break
        clip = read_bvh(path)
        pose = corrected_pose(clip.motion, clip.mapping, "paper")
        stride = solver_stride(pose)
        order = np.arange(0, pose.n_frames, stride)
        order = np.concatenate([order, order[::-1]])
        try:
            sim = ClothSimulation.build(garment, pose)
        except KitsukeInputError:  # too small for this body: the same kimono cut to it
            sim = ClothSimulation.build(garment, pose, tailor=True)
            total["tailored"].append(path.stem)
        share = min(frames_left, int(minutes * 60 * 30 / 8) + 1)
        for k in range(share):
            d = sim.step_frame(pose, order[k % len(order)], 1 / 30)
            total["unstable"] += not d.stable
        total["frames"] += share
        total["resets"] += sim.resets
        total["redresses"] += sim.redresses
        total["nan"] |= not bool(np.isfinite(sim.positions_m).all())
        frames_left -= share
    total["wall_s"] = time.perf_counter() - t0
    total["simulated_minutes"] = total["frames"] / 1800  # as printed
    return total


def tube_peers(seconds: float) -> list[dict]:
    """The tube-and-legs scene in kitsuke's XPBD and in every installed peer, with time ratios."""
    import importlib.util

    from benchmarks.peers import PEERS, run_peer
    from benchmarks.peers.scene import TubeScene

    scene = TubeScene()
    rows: list[dict[str, Any]] = []
    for name in PEERS:
        if name != "kitsuke-xpbd" and importlib.util.find_spec(name.split("-")[0]) is None:
            print(f"peer {name}: not installed (`make bench` installs kitsuke[peers])")
            continue
        r = run_peer(name, scene, seconds)
        rows.append({"name": name, "ms_per_frame": r.ms_per_frame, "max_strain": r.max_strain,
                     "penetration_m": r.penetration_m, "frames": r.frames,
                     "ms_per_frame_median": r.ms_per_frame_median, "cpu_ms_per_frame": r.cpu_ms_per_frame,
                     "cpu_ms_per_frame_median": r.cpu_ms_per_frame_median})
    base = rows[0]["ms_per_frame"]
    print("| tube-and-legs | ms/frame | time ratio to kitsuke | max strain | penetration mm |")
    print("|---|---|---|---|---|")
    for row in rows:
        print(f"| {row['name']} | {row['ms_per_frame']:.1f} | {row['ms_per_frame'] / base:.1f} | "
              f"{row['max_strain']:.2f} | {row['penetration_m'] * 1000:.1f} |")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench_cloth", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench",
                    help="folder for bench_cloth.json (default out/bench, from where it runs)")
    ap.add_argument("--seconds", type=positive_float, default=3.0, help="seconds of each motion (30 fps; default 3)")
    ap.add_argument("--soak-minutes", type=non_negative_float, default=1.0,
                    help="looped simulated minutes (default 1; the issue's: 10; 0: none)")
    ap.add_argument("--garment", default="komon", help="komon, furisode, yukata or a garment TOML file")
    args = ap.parse_args(argv)
    if int(args.seconds * 30) < 1:  # no frame: a median of nothing, then an IndexError in the tube scene
        ap.error(f"--seconds must be at least one frame (1/30 s), got {args.seconds:g}")
    out = output_folder(ap.prog, args.out, "bench_cloth.json") / "bench_cloth.json"
    with one_line_errors(ap.prog):  # an unknown garment, a bad garment file
        garment = load_garment(args.garment)
    with one_line_errors(ap.prog):  # a garment too small for a clip's body even cut to it
        _measure(ap.prog, args, garment, out)
    return 0


def _measure(prog: str, args: argparse.Namespace, garment, out: Path) -> None:
    """The whole benchmark, its tables printed and its JSON written to ``out``."""
    rows = []
    print(f"garment {garment.name}, first {args.seconds:g} s of each motion, one core")
    print("| motion | method | ms/frame | CPU ms/frame | skirt strain | sleeve strain | leg outside cm | frames > 5 mm "
          "| resets | re-dressed |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, motion, mapping in motions():
        for method in (None, "paper"):
            pose = corrected_pose(motion, mapping, method)
            shown = name
            try:
                run, cpu_ms = simulate_timed(garment, pose, int(args.seconds * 30))
            except KitsukeInputError:  # a body scaled past the garment's size: cut one to it
                run, cpu_ms = simulate_timed(garment, pose, int(args.seconds * 30), tailor=True)
                shown = f"{name} ({run.sim.garment.name})"
            s = run.summary()
            s["cpu_ms_per_frame_median"] = float(np.median(cpu_ms)) if len(cpu_ms) else 0.0
            s.update(motion=shown, method=method or "none", vertices=run.sim.mesh.n_vertices,
                     simulated=run.sim.mesh.n_sim, skirt=int(np.prod(run.sim.mesh.skirt_shape)))
            rows.append(s)
            print(f"| {shown} | {s['method']} | {s['ms_per_frame_median']:.1f} | {s['cpu_ms_per_frame_median']:.1f} | "
                  f"{s['max_strain']:.3f} | "
                  f"{s['sleeve_strain']:.3f} | {s['max_leg_outside_m'] * 100:.1f} | {s['frames_outside_5mm']}/{s['frames']} | {s['resets']} "
                  f"| {s['redresses']} |")
            sys.stdout.flush()
    done = [r for r in rows if "tailored" not in r["motion"]]  # the median over the default cut
    ms = np.array([r["ms_per_frame_median"] for r in done])
    cpu = np.array([r["cpu_ms_per_frame_median"] for r in done])
    print(f"median over motions: {np.median(ms):.1f} ms a frame, CPU {np.median(cpu):.1f} ms ({done[0]['vertices']} vertices, "
          f"{done[0]['simulated']} simulated, skirt {done[0]['skirt']})")
    skirt, skirt_cpu = {}, {}
    for name, motion, mapping in motions():
        if name in ("front_lift", "cmu_02_01_walk", "bandai_kick_normal_001"):
            skirt[name], skirt_cpu[name] = skirt_solver_ms(garment, corrected_pose(motion, mapping, "paper"),
                                                           int(args.seconds * 30))
    print("lower skirt alone (the solver's substeps on the skirt's own state, corrected): "
          + ", ".join(f"{k} {skirt[k]:.1f} ms (CPU {skirt_cpu[k]:.1f})" for k in skirt) + " a frame (goal 8 ms)")
    soaked = soak(garment, args.soak_minutes) if args.soak_minutes > 0 else None
    if soaked:
        print(f"soak: {soaked['frames']} frames ({soaked['frames'] / 1800:.1f} simulated minutes), "
              f"resets {soaked['resets']}, skirt re-dressed {soaked['redresses']}, unstable {soaked['unstable']}, "
              f"NaN {soaked['nan']}, {soaked['wall_s']:.0f} s"
              + (f"; tailored for {', '.join(soaked['tailored'])}" if soaked["tailored"] else ""))
    peers = tube_peers(args.seconds)
    tube = next(r for r in peers if r["name"] == "kitsuke-xpbd")
    kimono_over_tube = {  # the medians over motions (default cut) over the tube's median frame
        "kimono_ms_per_frame_median": float(np.median(ms)),
        "kimono_cpu_ms_per_frame_median": float(np.median(cpu)),
        "tube_ms_per_frame_median": tube["ms_per_frame_median"],
        "tube_cpu_ms_per_frame_median": tube["cpu_ms_per_frame_median"],
        "time_ratio_cpu": float(np.median(cpu)) / tube["cpu_ms_per_frame_median"],
        "time_ratio_wall": float(np.median(ms)) / tube["ms_per_frame_median"],
        "skirt_cpu_over_tube_cpu": {k: v / tube["cpu_ms_per_frame_median"] for k, v in skirt_cpu.items()},
    }
    k = kimono_over_tube
    print(f"kimono / tube scene (kitsuke XPBD, {tube['frames']} frames, this run): {k['time_ratio_cpu']:.2f}x in CPU "
          f"time ({k['kimono_cpu_ms_per_frame_median']:.1f} / {k['tube_cpu_ms_per_frame_median']:.1f} ms a frame), "
          f"{k['time_ratio_wall']:.2f}x wall-clock ({k['kimono_ms_per_frame_median']:.1f} / "
          f"{k['tube_ms_per_frame_median']:.1f} ms); the lower skirt alone / tube scene in CPU time: "
          + ", ".join(f"{name} {r:.2f}x" for name, r in k["skirt_cpu_over_tube_cpu"].items()))
    write_json(prog, out, {
        "machine": platform.platform(), "python": platform.python_version(), "garment": garment.name,
        "seconds": args.seconds, "soak_minutes": args.soak_minutes,
        "median_over_motions": {"ms_per_frame": float(np.median(ms)), "cpu_ms_per_frame": float(np.median(cpu)),
                                "motions": len(done), "vertices": done[0]["vertices"],
                                "simulated": done[0]["simulated"], "skirt": done[0]["skirt"]},
        "motions": rows, "skirt_solver_ms": skirt, "skirt_solver_cpu_ms": skirt_cpu, "soak": soaked, "peers": peers,
        "kimono_over_tube": kimono_over_tube,
    })
    print(f"wrote {out}")


if __name__ == "__main__":
    raise SystemExit(main())
