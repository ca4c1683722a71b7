"""Acquisition time at the default settings, and re-acquiring a shipped profile.

Acquires komon on body M with the defaults (5° step, 7 bisection steps, the
default mesh) on every core, prints the time (goal, issue 4: at most
3 minutes on 2 cores) and compares E and each leg's reach with the shipped profile: equal within
the bisection tolerance (the solver is deterministic, so normally exactly).

    .venv/bin/python -m benchmarks.bench_acquisition --out out/bench

On a terminal the acquisition's own progress bar shows each finished
direction; where stderr is not one (``make bench > log``, CI), tqdm is off,
and a line with the time so far is printed every ``HEARTBEAT_S`` seconds
instead (``kitsuke.acquisition.acquire_many`` has no per-direction callback).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

if not __package__:  # run as a file: the repository root, for the shared `benchmarks`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import output_folder, positive_int, write_json
from kitsuke.acquisition.acquire import Job, acquire_many
from kitsuke.acquisition.sweep import DEFAULT_SWEEP
from kitsuke.correction.profile import ConstraintProfile, Reach, load_profile

SHIPPED = Path(__file__).resolve().parents[1] / "src" / "kitsuke" / "correction" / "data" / "komon-M.json"
HEARTBEAT_S = 30.0


@contextlib.contextmanager
def heartbeat(what: str, every_s: float = HEARTBEAT_S) -> Iterator[None]:
    """Print ``WHAT: N s so far`` on stdout every ``every_s`` seconds while the block runs.

    A thread, started before the acquisition's process pool forks its workers (a fork
    context starts all of them at the first task): the first line comes ``every_s`` later,
    so no fork meets it mid-print.
    """
    stop = threading.Event()
    t0 = time.perf_counter()

    def beat() -> None:
        while not stop.wait(every_s):
            print(f"{what}: {time.perf_counter() - t0:.0f} s so far", flush=True)

    thread = threading.Thread(target=beat, name="heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def _reach(profile: ConstraintProfile, level: str) -> Reach:
    """``level``'s reach in ``profile``, which every acquired profile has."""
    reach = profile.level(level).reach
    if reach is None:
        raise ValueError(f"{profile.name}: no reach at the {level}s")
    return reach


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench_acquisition", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench", help="folder for bench_acquisition.json (default out/bench, from where it runs)")
    ap.add_argument("--workers", type=positive_int, default=os.cpu_count())
    args = ap.parse_args(argv)
    out = output_folder(ap.prog, args.out, "bench_acquisition.json") / "bench_acquisition.json"
    quiet = not sys.stderr.isatty()  # tqdm's disable=None: no bar
    print(f"acquiring komon M on {args.workers} workers"
          + (f" (no terminal: the time so far every {HEARTBEAT_S:.0f} s)" if quiet else ""), flush=True)
    t0 = time.perf_counter()
    with heartbeat("acquiring komon M") if quiet else contextlib.nullcontext():
        acq = acquire_many([Job("komon", "M")], settings=DEFAULT_SWEEP, workers=args.workers, progress=True)[0]
    wall = time.perf_counter() - t0
    shipped = load_profile(SHIPPED)
    # bisection tolerance: the search interval's width after the last halving
    # (the first pose tried is half the bone's reach)
    tol = {lv: float(max(2.0 * d.tried[0].distance_m for side in acq.directions[lv].values() for d in side)
                     / 2**DEFAULT_SWEEP.bisection_steps)
           for lv in ("knee", "ankle")}
    diff = {lv: float(np.abs(acq.profile.level(lv).E_m - shipped.level(lv).E_m).max()) for lv in ("knee", "ankle")}
    # each leg's reach, the same bisections' distances: within the same tolerance
    reach_diff = {lv: float(max(np.abs(_reach(acq.profile, lv).R_m[sd] - _reach(shipped, lv).R_m[sd]).max()
                                for sd in "lr")) for lv in ("knee", "ankle")}
    swept = len(acq.directions["knee"]["r"])
    print(f"komon M, {swept} directions x 2 levels x 2 legs ({len(acq.profile.knee.E_m)} θ in the profile), "
          f"{args.workers} workers: {wall:.1f} s "
          f"(goal 180 s); platform {platform.machine()} {os.cpu_count()} cores")
    for lv in ("knee", "ankle"):
        print(f"  {lv}: E {acq.profile.level(lv).E_m.min():.3f}-{acq.profile.level(lv).E_m.max():.3f} m, "
              f"largest difference from the shipped profile {diff[lv] * 1000:.2f} mm, reach "
              f"{reach_diff[lv] * 1000:.2f} mm (tolerance {tol[lv] * 1000:.1f} mm)")
    same = {lv: diff[lv] <= tol[lv] and reach_diff[lv] <= tol[lv] for lv in diff}
    for lv in (lv for lv, ok in same.items() if not ok):  # the exit status alone had said it (make bench stops)
        print(f"  {lv}: differs from the shipped profile by more than the bisection tolerance")
    write_json(ap.prog, out, {"wall_s": wall, "workers": args.workers, "diff_m": diff,
                              "reach_diff_m": reach_diff, "tolerance_m": tol, "same_within_tolerance": same,
                              "directions": swept, "thetas": len(acq.profile.knee.E_m),
                              "E_range_m": {lv: [float(acq.profile.level(lv).E_m.min()),
                                                 float(acq.profile.level(lv).E_m.max())] for lv in ("knee", "ankle")},
                              "machine": platform.platform()})
    print(f"wrote {out}")
    return 0 if all(same.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
