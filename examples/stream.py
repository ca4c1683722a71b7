"""Correct a motion one pose at a time, as the live mirror does, and time each pose.

    .venv/bin/python examples/stream.py                 # the paper's side spread
    .venv/bin/python examples/stream.py IN.bvh

The corrector keeps the previous corrected pose (the paper's K_{τ-1}), so a
stream gives the same poses as correcting the whole clip at once; this
script checks that too.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import kitsuke


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("input", nargs="?", help="a BVH file (default: the paper's side spread, generated)")
    args = parser.parse_args(argv)
    try:
        clip = kitsuke.read_bvh(args.input) if args.input else kitsuke.paper_clip("side_spread")
    except kitsuke.KitsukeInputError as exc:  # an unreadable or malformed file: one line
        print(f"stream: {exc}", file=sys.stderr)
        return 2
    motion, mapping = clip.motion, clip.mapping
    lower = kitsuke.lower_body_from_motion(motion, mapping)
    corrector = kitsuke.make_corrector("paper", kitsuke.load_profile())

    corrector.reset()  # a new stream: no previous frame
    poses, needed, took_us = [], 0, []
    for pose_m in lower.positions_m:  # (11, 3) metres, one camera frame's lower body
        t0 = time.perf_counter()
        frame = corrector.step(pose_m)
        took_us.append((time.perf_counter() - t0) * 1e6)
        poses.append(frame.positions_m)
        needed += frame.needed
    whole = corrector.correct(lower).positions_m  # the same clip at once, from a fresh state
    same = np.array_equal(np.stack(poses), whole)
    print(f"{lower.n_frames} poses, {needed} needed correcting; "
          f"{np.mean(took_us):.0f} µs a pose (p99 {np.percentile(took_us, 99):.0f} µs); "
          f"stream {'equals' if same else 'DIFFERS from'} the whole-clip correction")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
