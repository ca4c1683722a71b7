"""Correct a motion into the kimono's reach, compare it with the uncorrected one, save it as BVH.

    .venv/bin/python examples/correct_bvh.py                      # the paper's front lift
    .venv/bin/python examples/correct_bvh.py IN.bvh -o out/example

Writes ``corrected.bvh`` (the source's own skeleton: the hips' and knees'
rotations the correction changed, and where the corrected feet would go under
the floor the raw feet stood on, the root raised and the feet turned toe up)
and prints the figures of merit of the paper's corrector beside no correction.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import kitsuke
from kitsuke.sink.atomic import check_output


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("input", nargs="?", help="a BVH file (default: the paper's front lift, generated)")
    parser.add_argument("-o", "--output", default="out/example_correct", help="folder for corrected.bvh")
    args = parser.parse_args(argv)
    try:
        return run(args)
    except kitsuke.KitsukeInputError as exc:  # an unreadable or malformed file, an unwritable output: one line
        print(f"correct_bvh: {exc}", file=sys.stderr)
        return 2


def run(args: argparse.Namespace) -> int:
    out = check_output(Path(args.output) / "corrected.bvh")  # refused before the work, one line
    # A file read (units found from the leg length, metres out), or the paper's motion as a clip.
    clip = kitsuke.read_bvh(args.input) if args.input else kitsuke.paper_clip("front_lift")
    motion, mapping = clip.motion, clip.mapping
    lower = kitsuke.lower_body_from_motion(motion, mapping)  # (F, 11, 3) hips, knees, ankles, ...
    profile = kitsuke.load_profile()  # the acquired komon M

    for method in ("none", "paper"):
        result = kitsuke.make_corrector(method, profile).correct(lower)
        report = kitsuke.evaluate(lower, result, profile)
        print(f"{method:5s}: {report.violation_frames} of {lower.n_frames} frames outside K by more than 1 cm, "
              f"worst {report.max_outside_m * 100:.1f} cm; corrected {report.corrected_share:.0%} of frames, "
              f"largest step {report.step_ratio:.2f}x the raw motion's")

    kitsuke.write_bvh(out, kitsuke.corrected_document(clip.document, motion, mapping, result, clip.scale_m))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
