"""Corrector speed over the shared clips, the paper's method beside the baselines.

Prints a table and writes JSON. One core: BLAS threads pinned to 1.
Goal (issue #2): the paper's method at >= 20,000 frames/s in batch, and
< 100 µs a pose in the stream. The corrector is mypyc's build (setup.py);
its Python source runs beside it as the peer (``paper (Python)``, the same
outputs to the bit), so the ratio is measured in the same run.

Each repeat runs every method once, in turn (interleaved: a load that comes
and goes falls on all of them alike), timed in wall-clock time
(``perf_counter``) and in this process's CPU time (``process_time``: the
work is single-threaded, so CPU time is the time it took, less what other
processes took of the core). The time ratios are of CPU time: on a loaded
machine wall-clock ratios drifted (paper / per-frame 0.96-1.06 against 1.31
quiet) where CPU-time ratios kept to the quiet machine's within 1-3 %. Both
are printed, and both are in the JSON (``*_time_ratio``: CPU;
``time_ratios_wall``: wall-clock).

    .venv/bin/python benchmarks/bench_correction.py --out out/bench
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import platform
import sys
import time
from pathlib import Path

if not __package__:  # run as a file (make bench): the repository root, for the shared `benchmarks`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from benchmarks import output_folder, positive_int, write_json
from kitsuke.core.lower_body import lower_body_from_motion
from kitsuke.correction import compiled
from kitsuke.correction.baselines import METHODS, make_corrector
from kitsuke.correction.profile import load_profile
from kitsuke.source.bvh import read_bvh

MOCAP = Path(__file__).resolve().parents[2] / "shared" / "data" / "mocap"


BVH03_FRAMES = 200  # the `bvh` package reads a frame's channels by searching the text: a share of the clip


def _bvh03_read(bvh, path: Path, n_frames: int) -> None:
    """Parse ``path`` with the ``bvh`` package (0.3) and read every joint's channels on its first frames."""
    doc = bvh.Bvh(path.read_text())
    names = doc.get_joints_names()
    for f in range(min(n_frames, doc.nframes)):
        for j in names:
            doc.frame_joint_channels(f, j, doc.joint_channels(j))


def timed(fn) -> tuple[float, float]:
    """Wall-clock and CPU seconds of one call ``fn()``."""
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def best_of_each(fns: dict, repeats: int) -> dict[str, tuple[float, float]]:
    """Name -> (best wall-clock s, best CPU s) of each of ``fns`` (name -> callable), the
    callables run once each per repeat, in turn: interleaved, not one method's repeats together."""
    best = {name: (float("inf"), float("inf")) for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            wall, cpu = timed(fn)
            best[name] = (min(best[name][0], wall), min(best[name][1], cpu))
    return best


def best_of(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def stream_times_us(corrector, lowers, cpu: list | None = None) -> np.ndarray:
    """µs of each ``corrector.step`` over every pose of ``lowers`` ((name, LowerBody) pairs), in order;
    the CPU seconds of all of them appended to ``cpu`` where given (the loop's own included)."""
    times = []
    cpu0 = time.process_time()
    for _, lb in lowers:
        corrector.reset()
        for pose in lb.positions_m:
            t = time.perf_counter()
            corrector.step(pose)
            times.append((time.perf_counter() - t) * 1e6)
    if cpu is not None:
        cpu.append(time.process_time() - cpu0)
    return np.array(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bench_correction", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench", help="folder for bench_correction.json (default out/bench, from where it runs)")
    ap.add_argument("--repeats", type=positive_int, default=5, help="timed passes over the clips; the best is kept (default 5)")
    args = ap.parse_args(argv)
    out = output_folder(ap.prog, args.out, "bench_correction.json") / "bench_correction.json"
    profile = load_profile()
    clips = sorted(MOCAP.glob("*.bvh"))
    if not clips:
        raise SystemExit(f"no clips in {MOCAP}")
    lowers = []
    read_s = {}
    for p in clips:
        read_s[p.name] = best_of(lambda p=p: read_bvh(p), 3)
        clip = read_bvh(p)
        lowers.append((p.name, lower_body_from_motion(clip.motion, clip.mapping)))
    total_frames = sum(lb.n_frames for _, lb in lowers)
    source = compiled.source_paper().PaperCorrector(profile)
    correctors = {m: make_corrector(m, profile) for m in METHODS} | {"paper (Python)": source}
    best = best_of_each({m: lambda c=c: [c.correct(lb) for _, lb in lowers] for m, c in correctors.items()},
                        args.repeats)
    batch = {m: {"seconds": wall, "frames_per_s": total_frames / wall, "cpu_seconds": cpu,
                 "cpu_frames_per_s": total_frames / cpu if cpu > 0 else float("inf")}
             for m, (wall, cpu) in best.items()}
    # Stream: one pose at a time, the paper's method, over every clip.
    stream_cpu: list[float] = []
    stream_us = stream_times_us(make_corrector("paper", profile), lowers, stream_cpu)
    stream_python_us = stream_times_us(source, lowers, stream_cpu)
    big_path = max(clips, key=lambda p: p.stat().st_size)
    bvhio_s = bvh03_s = None
    try:  # the readers kitsuke's parser is measured against: the `peers` extra (`make bench` installs it)
        import bvhio

        bvhio_s = best_of(lambda: bvhio.readAsHierarchy(str(big_path)), 2)
    except ImportError:
        pass
    try:
        import bvh

        bvh03_s = best_of(lambda: _bvh03_read(bvh, big_path, BVH03_FRAMES), 1)
    except ImportError:
        pass
    big = big_path.name

    def ratio(key: str, a: str, b: str) -> float:
        return batch[a][key] / batch[b][key]

    result = {
        "machine": platform.processor() or platform.machine(),
        "frames": total_frames,
        "clips": len(clips),
        "repeats": args.repeats,
        "batch": batch,
        "compiled": compiled.is_compiled(),
        "ratio_clock": "process_time (CPU), methods interleaved in each repeat",
        "paper_python_vs_compiled_time_ratio": ratio("cpu_seconds", "paper (Python)", "paper"),
        "paper_vs_clamp_time_ratio": ratio("cpu_seconds", "paper", "clamp"),
        "paper_vs_per_frame_time_ratio": ratio("cpu_seconds", "paper", "per-frame"),
        "time_ratios_wall": {
            "paper_python_vs_compiled": ratio("seconds", "paper (Python)", "paper"),
            "paper_vs_clamp": ratio("seconds", "paper", "clamp"),
            "paper_vs_per_frame": ratio("seconds", "paper", "per-frame"),
        },
        "stream_us_per_pose": {
            "mean": float(stream_us.mean()),
            "p50": float(np.percentile(stream_us, 50)),
            "p99": float(np.percentile(stream_us, 99)),
            "max": float(stream_us.max()),
        },
        "stream_us_per_pose_python": {
            "mean": float(stream_python_us.mean()),
            "p99": float(np.percentile(stream_python_us, 99)),
        },
        "stream_cpu_us_per_pose_mean": {"paper": stream_cpu[0] / len(stream_us) * 1e6,
                                        "paper (Python)": stream_cpu[1] / len(stream_python_us) * 1e6},
        "read_bvh_s": read_s,
        "largest_clip": big,
        "bvhio_read_largest_s": bvhio_s,
        "bvh03_read_largest_frames": BVH03_FRAMES,
        "bvh03_read_largest_s": bvh03_s,
    }
    print(f"{total_frames} frames in {len(clips)} clips, batch (best of {args.repeats}), one core, "
          f"corrector {'compiled (mypyc)' if result['compiled'] else 'Python (not compiled)'}")
    print("| method | frames/s | µs/frame | CPU frames/s | CPU µs/frame |\n|---|---|---|---|---|")
    for m, b in batch.items():
        print(f"| {m} | {b['frames_per_s']:,.0f} | {1e6 / b['frames_per_s']:.1f} | "
              f"{b['cpu_frames_per_s']:,.0f} | {1e6 / b['cpu_frames_per_s']:.1f} |")
    s = result["stream_us_per_pose"]
    print(f"stream, paper: mean {s['mean']:.1f} µs, p50 {s['p50']:.1f}, p99 {s['p99']:.1f}, max {s['max']:.0f} µs a pose")
    print(f"stream, paper (Python): mean {stream_python_us.mean():.1f} µs, "
          f"p99 {np.percentile(stream_python_us, 99):.1f}")
    c = result["stream_cpu_us_per_pose_mean"]
    print(f"stream, CPU time: paper {c['paper']:.1f} µs a pose, paper (Python) {c['paper (Python)']:.1f}")
    w = result["time_ratios_wall"]
    print(f"time ratio paper (Python) / paper {result['paper_python_vs_compiled_time_ratio']:.2f} "
          f"(CPU time; wall-clock {w['paper_python_vs_compiled']:.2f})")
    print(f"time ratio paper / clamp {result['paper_vs_clamp_time_ratio']:.2f}, "
          f"paper / per-frame {result['paper_vs_per_frame_time_ratio']:.2f} (CPU time; wall-clock "
          f"{w['paper_vs_clamp']:.2f}, {w['paper_vs_per_frame']:.2f})")
    print(f"read_bvh {big}: {read_s[big] * 1e3:.0f} ms"
          + (f"; bvhio {bvhio_s:.2f} s ({bvhio_s / read_s[big]:.0f}x)" if bvhio_s else "")
          + (f"; bvh 0.3 {bvh03_s:.1f} s for {BVH03_FRAMES} of its frames" if bvh03_s else ""))
    write_json(ap.prog, out, result)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
