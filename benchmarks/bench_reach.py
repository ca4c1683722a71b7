"""What each leg's reach does: every motion corrected with and without it, the cloth simulated whole.

For each of the paper's motions and the shared clips (whole, at 30 fps, the
default komon on body M, corrected with the default profile): the deepest
leg point outside the skirt and the frames over 1 cm and 5 mm (the paper's
claim, issue 4, and the cloth issue's line), skirt strain, the largest step
of the knees and ankles as a ratio to the raw motion's, the share of frames
corrected, and how far a corrected joint ends beyond its reach. One core;
about 2 minutes a method.

    .venv/bin/python -m benchmarks.bench_reach --out out/bench [--methods paper,paper-no-reach]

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

from benchmarks.bench_cloth import motions
from kitsuke.cloth.garment import load_garment
from kitsuke.cloth.run import lifted_pose, simulate_pose
from kitsuke.core.lower_body import lower_body_from_motion
from kitsuke.correction.baselines import make_corrector
from kitsuke.correction.metrics import beyond_reach_m, evaluate
from kitsuke.correction.profile import load_profile
from kitsuke.sink.atomic import write_json_atomic


def measure(name: str, motion, mapping, method: str, garment, profile, body: str = "M",
            jitter_m: float = 0.0, seed: int = 0) -> dict:
    """One motion, one method: the row the README's reach table gives.

    ``jitter_m`` > 0 adds Gaussian noise of that standard deviation (metres,
    seeded by ``seed``) to every keypoint the cloth is driven by: how much the
    cloth's figures move for a change of the input nobody could see.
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
    return {
        "motion": name, "method": method, "frames": len(out),
        "leg_outside_max_m": round(float(out.max()), 4),
        "frames_over_1cm": int((out > 0.01).sum()), "frames_over_5mm": int((out > 0.005).sum()),
        "strain_median": round(float(np.median(strain)), 4), "strain_max": round(float(strain.max()), 4),
        "step_ratio": round(merit.step_ratio, 3),
        "corrected_share": round(merit.corrected_share, 3),
        "reach_excess_m": round(float(beyond_reach_m(result.positions_m, profile).max()), 4),
        "resets": run.summary()["resets"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench")
    ap.add_argument("--methods", default="paper,paper-no-reach")
    ap.add_argument("--garment", default="komon")
    ap.add_argument("--body", default="M", help="body preset the garment is dressed on: S, M or L")
    ap.add_argument("--profile", help="a constraint profile JSON (default: the shipped komon M)")
    ap.add_argument("--clips", help="only these motions, comma-separated (default: all)")
    ap.add_argument("--jitter-m", type=float, default=0.0,
                    help="Gaussian noise (metres, standard deviation) on the keypoints driving the cloth")
    ap.add_argument("--seed", type=int, default=0, help="the noise's seed")
    args = ap.parse_args(argv)
    only = set(args.clips.split(",")) if args.clips else None
    garment, profile = load_garment(args.garment), load_profile(args.profile)
    all_motions = list(motions())
    unknown = sorted(only - {name for name, _, _ in all_motions}) if only else []
    if unknown:
        raise SystemExit(f"bench_reach: no motion named {', '.join(unknown)}; "
                         f"there are {', '.join(name for name, _, _ in all_motions)}")
    rows = []
    print("| motion | method | leg outside cm | frames > 1 cm | > 5 mm | strain median / max | step x | corrected "
          "| beyond reach cm |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, motion, mapping in all_motions:
        if only is not None and name not in only:
            continue
        for method in args.methods.split(","):
            r = measure(name, motion, mapping, method, garment, profile, args.body, args.jitter_m, args.seed)
            rows.append(r)
            print(f"| {name} | {method} | {100 * r['leg_outside_max_m']:.1f} | {r['frames_over_1cm']}/{r['frames']} "
                  f"| {r['frames_over_5mm']}/{r['frames']} | {100 * r['strain_median']:.1f} / "
                  f"{100 * r['strain_max']:.1f} % | {r['step_ratio']:.2f} | {100 * r['corrected_share']:.0f} % "
                  f"| {100 * max(r['reach_excess_m'], 0.0):.1f} |", flush=True)
    out = Path(args.out) / "reach.json"
    write_json_atomic(out, {"profile": profile.name, "garment": args.garment, "body": args.body,
                            "jitter_m": args.jitter_m, "seed": args.seed, "rows": rows})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
