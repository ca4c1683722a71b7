"""Simulate the kimono on a motion, uncorrected and corrected, and show where the leg comes out.

    .venv/bin/python examples/dress_clip.py                          # the paper's front lift
    .venv/bin/python examples/dress_clip.py IN.bvh --garment furisode --frames 90 -o out/example
    .venv/bin/python examples/dress_clip.py ../shared/data/mocap/cmu_05_03_side_arabesque_cc.bvh --tailor --frames 30

For each variant prints the skirt's worst strain and how far a leg came out
through the cloth, and writes a preview PNG (front and side views of a few
frames, the legs drawn over the cloth).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import kitsuke
from kitsuke.sink.atomic import staged_folder
from kitsuke.sink.cloth_files import write_preview


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("input", nargs="?", help="a BVH file (default: the paper's front lift, generated)")
    parser.add_argument("--garment", default="komon", help="komon, furisode, yukata or a TOML file")
    parser.add_argument("--frames", type=int, default=None, help="simulate at most this many 30 fps frames")
    parser.add_argument("--tailor", action="store_true",
                        help="cut the garment to the clip's body (its height over 1.60 m), as the Character "
                             "Creator clips' 1.9 m rig needs")
    parser.add_argument("-o", "--output", default="out/example_dress", help="folder for the preview PNGs")
    args = parser.parse_args(argv)
    if args.frames is not None and args.frames < 1:
        parser.error(f"--frames {args.frames}: must be at least 1")
    try:
        return run(args)
    except kitsuke.KitsukeInputError as exc:  # an unreadable clip or garment, an unwritable output: one line
        print(f"dress_clip: {exc}", file=sys.stderr)
        return 2


def run(args: argparse.Namespace) -> int:
    clip = kitsuke.read_bvh(args.input) if args.input else kitsuke.paper_clip("front_lift")
    motion, mapping = clip.motion, clip.mapping
    garment = kitsuke.load_garment(args.garment)
    profile = kitsuke.profile_for(garment, "M")  # the one acquired for this garment on body M, else komon M's
    source = Path(args.input).name if args.input else "the paper's front lift"
    out = Path(args.output)
    with staged_folder(out) as stage:  # refused before the simulation if unwritable; both pictures or neither
        print(f"correcting with profile {profile.name}")
        for method in (None, "paper"):
            pose = kitsuke.corrected_pose(motion, mapping, method, profile)  # whole body, the legs corrected
            run = kitsuke.simulate_pose(garment, pose, body="M", max_frames=args.frames, tailor=args.tailor)
            s = run.summary()
            name = method or "uncorrected"
            write_preview(run, stage / f"{name}.png", n=4, keypoints_m=pose.keypoints_m,
                          title=f"{source}, {'uncorrected' if method is None else f'corrected ({method})'}")
            print(f"{name:11s}: {s['frames']} frames, leg outside the cloth at worst "
                  f"{s['max_leg_outside_m'] * 100:.1f} cm ({s['frames_outside_5mm']} frames over 5 mm), skirt strain "
                  f"at worst {s['max_strain']:.1%} (fabric limit {s['strain_limit']:.0%}), "
                  f"{s['ms_per_frame_median']:.1f} ms a frame")
    print(f"wrote {out / 'uncorrected.png'}, {out / 'paper.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
