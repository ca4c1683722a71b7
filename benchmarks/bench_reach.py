"""What each leg's reach does: every motion corrected with and without it, the cloth simulated whole.

For each of the paper's motions and the shared clips (whole, at 30 fps, the
default komon on body M, corrected with the default profile): the deepest
leg point outside the skirt and the frames over 1 cm and 5 mm (the paper's
claim, issue 4, and the cloth issue's line), skirt strain, the largest step
of the knees and ankles as a ratio to the raw motion's, the share of frames
corrected, and how far a corrected joint ends beyond its reach. One core;
about 2 minutes a method.

    .venv/bin/python -m benchmarks.bench_reach --out out/bench [--methods paper,paper-no-reach]

The spread over invisible input noise (the run without, then seeds 1..N of
0.1 mm Gaussian noise on every keypoint driving the cloth; a summary of the
range per motion at the end): which differences between two changes are
the change, and which the cloth's path:

    .venv/bin/python -m benchmarks.bench_reach --out /tmp/r --methods paper --seeds 4 [--jitter-m 1e-4]

Another garment and body with its own profile, some motions only:

    .venv/bin/python -m benchmarks.bench_reach --out /tmp/r --methods paper --garment furisode --body M \
        --profile src/kitsuke/correction/data/furisode-M.json --clips bandai_kick_normal_001
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

if not __package__:  # run as a file: the repository root, for the shared `benchmarks`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import (
    non_negative_float,
    non_negative_int,
    one_line_errors,
    output_folder,
    write_json,
)
from benchmarks.bench_cloth import motion_names, motions
from kitsuke.cloth.body import body_measures
from kitsuke.cloth.garment import load_garment
from kitsuke.cloth.run import lifted_pose, simulate_pose
from kitsuke.core.lower_body import lower_body_from_motion
from kitsuke.correction.baselines import make_corrector
from kitsuke.correction.metrics import beyond_reach_m, evaluate
from kitsuke.correction.profile import load_profile


def _cm_beyond(excess_m: float | None) -> str:
    """The table's cell for how far a joint ends beyond its reach, cm: "-" for a profile without one."""
    return "-" if excess_m is None else f"{100 * max(excess_m, 0.0):.1f}"


def measure(name: str, motion, mapping, method: str, garment, profile, body: str = "M",
            jitter_m: float = 0.0, seed: int = 0) -> dict:
    """One motion, one method: the row the README's reach table gives.

    ``jitter_m`` > 0 adds Gaussian noise of that standard deviation (metres,
    seeded by ``seed``) to every keypoint the cloth is driven by: how much the
    cloth's figures move for a change of the input nobody could see. The
    pelvis's up is left as it is (0.1 mm at a hip is 2e-4 rad).
    """
    lower = lower_body_from_motion(motion, mapping)
    result = make_corrector(method, profile).correct(lower)
    merit = evaluate(lower, result, profile)
    pose = lifted_pose(motion, lower, result.positions_m, mapping)  # as kitsuke simulate dresses it
    if jitter_m > 0.0:
        noise = np.random.default_rng(seed).normal(0.0, jitter_m, pose.keypoints_m.shape)
        pose = replace(pose, keypoints_m=pose.keypoints_m + noise)
    run = simulate_pose(garment, pose, body=body, keep_positions=False, tailor=name.endswith("_cc"))
    out = np.array([d.leg_outside_m for d in run.diagnostics])
    strain = np.array([d.max_strain for d in run.diagnostics])
    beyond = beyond_reach_m(result.positions_m, profile)  # None: a profile without reach (the provisional)
    return {
        "motion": name, "method": method, "frames": len(out),
        "leg_outside_max_m": round(float(out.max()), 4),
        "frames_over_1cm": int((out > 0.01).sum()), "frames_over_5mm": int((out > 0.005).sum()),
        "strain_median": round(float(np.median(strain)), 4), "strain_max": round(float(strain.max()), 4),
        "step_ratio": round(merit.step_ratio, 3),
        "corrected_share": round(merit.corrected_share, 3),
        "reach_excess_m": None if beyond is None else round(float(beyond.max()), 4),
        "resets": run.summary()["resets"],
        "redresses": run.summary()["redresses"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench_reach", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench", help="folder for reach.json (default out/bench, from where it runs)")
    ap.add_argument("--methods", default="paper,paper-no-reach",
                    help="correction methods, comma-separated (default paper,paper-no-reach; also paper-literal, "
                         "per-frame, clamp, none)")
    ap.add_argument("--garment", default="komon", help="komon, furisode, yukata or a garment TOML file")
    ap.add_argument("--body", default="M", help="body preset the garment is dressed on: S, M or L")
    ap.add_argument("--profile", help="a constraint profile JSON (default: the shipped komon M)")
    ap.add_argument("--clips", help="only these motions, comma-separated (default: all)")
    ap.add_argument("--jitter-m", type=non_negative_float, default=0.0,
                    help="Gaussian noise (metres, standard deviation) on the keypoints driving the cloth")
    ap.add_argument("--seed", type=non_negative_int, default=0, help="the noise's seed (with --jitter-m)")
    ap.add_argument("--seeds", type=non_negative_int, default=0,
                    help="also seeds 1..N of --jitter-m noise (1e-4 m if not given) after the run without, "
                         "and the range per motion")
    args = ap.parse_args(argv)
    from kitsuke.correction.baselines import METHODS

    unknown_methods = [m for m in args.methods.split(",") if m not in METHODS]
    if unknown_methods:  # refused before the first run, not after it
        ap.error(f"--methods: no method {', '.join(map(repr, unknown_methods))} (methods: {', '.join(METHODS)})")
    if args.seeds and args.seed:
        ap.error("--seeds N runs seeds 1..N itself: give it alone")
    if args.seed and not args.jitter_m:  # it was run without noise, the seed unused
        ap.error(f"--seed {args.seed} seeds the noise: give --jitter-m too")
    only = set(args.clips.split(",")) if args.clips is not None else None
    names = motion_names()
    unknown = sorted(only - set(names)) if only is not None else []
    if unknown:  # before the clips are read
        ap.error(f"--clips: no motion named {', '.join(map(repr, unknown))}; there are {', '.join(names)}")
    out = output_folder(ap.prog, args.out, "reach.json") / "reach.json"
    runs = [(args.jitter_m, args.seed)]
    if args.seeds > 0:
        jitter = args.jitter_m or 1e-4
        runs = [(0.0, 0)] + [(jitter, k) for k in range(1, args.seeds + 1)]
    with one_line_errors(ap.prog):  # an unknown garment or body, a bad profile file
        garment, profile = load_garment(args.garment), load_profile(args.profile)
        body_measures(args.body)
    with one_line_errors(ap.prog):  # a garment too small for a clip's body, noise that breaks a pose
        rows = _table(args.methods.split(","), runs, only, garment, profile, args.body)
    if len(runs) > 1:
        print(f"\nover {len(runs)} runs (no noise, then {len(runs) - 1} seeds):")
        print("| motion | method | leg outside cm | frames > 1 cm | worst strain % |")
        print("|---|---|---|---|---|")
        for (name, method), group in _grouped(rows).items():
            out_cm = [100 * r["leg_outside_max_m"] for r in group]
            over = [r["frames_over_1cm"] for r in group]
            strain = [100 * r["strain_max"] for r in group]
            print(f"| {name} | {method} | {min(out_cm):.1f}-{max(out_cm):.1f} | {min(over)}-{max(over)} "
                  f"| {min(strain):.1f}-{max(strain):.1f} |")
    write_json(ap.prog, out, {"profile": profile.name, "garment": args.garment, "body": args.body,
                              "runs": [{"jitter_m": j, "seed": k} for j, k in runs], "rows": rows})
    print(f"wrote {out}")
    return 0


def _table(methods: list[str], runs: list[tuple[float, int]], only: set[str] | None, garment, profile,
           body: str) -> list[dict]:
    """Each motion (those in ``only``; None: all) by each method and run (noise m, seed): its row,
    printed as it comes."""
    rows = []
    print("| motion | method | noise mm, seed | leg outside cm | frames > 1 cm | > 5 mm | strain median / max "
          "| step x | corrected | beyond reach cm |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, motion, mapping in motions(only):
        for method in methods:
            for jitter_m, seed in runs:
                r = measure(name, motion, mapping, method, garment, profile, body, jitter_m, seed)
                r.update(jitter_m=jitter_m, seed=seed)
                rows.append(r)
                print(f"| {name} | {method} | {1e3 * jitter_m:g}, {seed} | {100 * r['leg_outside_max_m']:.1f} "
                      f"| {r['frames_over_1cm']}/{r['frames']} | {r['frames_over_5mm']}/{r['frames']} "
                      f"| {100 * r['strain_median']:.1f} / {100 * r['strain_max']:.1f} % | {r['step_ratio']:.2f} "
                      f"| {100 * r['corrected_share']:.0f} % | {_cm_beyond(r['reach_excess_m'])} |", flush=True)
    return rows


def _grouped(rows: list[dict]) -> dict[tuple[str, str], list[dict]]:
    """Rows by (motion, method), in order."""
    out: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        out.setdefault((r["motion"], r["method"]), []).append(r)
    return out


if __name__ == "__main__":
    sys.exit(main())
