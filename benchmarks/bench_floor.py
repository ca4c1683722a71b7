"""How far the corrected feet go under the raw clip's own floor: each clip corrected by ``paper``.

The corrector swings thighs and shanks about their pivots, keeping the
pelvis where it is. A wide, low stance (the kicks' fighting stance, the
Character Creator clips) brought inside K then straightens the knees under
a low pelvis, and the ankles end below the lowest the raw ankles ever are.
For each motion: that lowest raw ankle height, the lowest corrected one,
and the frames more than 1 cm below it. Seconds; prints a table, writes JSON.

    .venv/bin/python -m benchmarks.bench_floor --out out/bench
"""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks.bench_cloth import motions
from kitsuke.core.lower_body import ANKLE, lower_body_from_motion
from kitsuke.correction.paper import PaperCorrector
from kitsuke.correction.profile import load_profile
from kitsuke.sink.atomic import write_json_atomic


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench")
    args = ap.parse_args(argv)
    profile = load_profile()
    rows = []
    print("| motion | raw lowest ankle cm | corrected lowest cm | frames > 1 cm below | deepest below cm |")
    print("|---|---|---|---|---|")
    for name, motion, mapping in motions():
        lower = lower_body_from_motion(motion, mapping)
        corrected = PaperCorrector(profile).correct(lower).positions_m
        ankles = [ANKLE["l"], ANKLE["r"]]
        floor_m = float(lower.positions_m[:, ankles, 1].min())
        lowest_m = corrected[:, ankles, 1].min(axis=1)
        below_m = floor_m - lowest_m
        row = {"motion": name, "frames": len(lowest_m), "raw_lowest_ankle_m": round(floor_m, 4),
               "corrected_lowest_ankle_m": round(float(lowest_m.min()), 4),
               "frames_over_1cm_below": int((below_m > 0.01).sum()), "deepest_below_m": round(float(below_m.max()), 4)}
        rows.append(row)
        print(f"| {name} | {floor_m * 100:.1f} | {lowest_m.min() * 100:.1f} | "
              f"{row['frames_over_1cm_below']}/{row['frames']} | {max(0.0, below_m.max()) * 100:.1f} |")
    out = Path(args.out) / "floor.json"
    write_json_atomic(out, {"rows": rows})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
