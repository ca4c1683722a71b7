"""Measure a kimono's constraint regions E and K from its cloth simulation, then correct with them.

    .venv/bin/python examples/acquire_profile.py                       # komon M, coarse: seconds
    .venv/bin/python examples/acquire_profile.py --fine --step-deg 5   # the shipped setting: minutes

The offline stage of the paper: for each direction the legs are moved apart
until the simulated kimono breaks (a leg out through the cloth, or the cloth
stretched past the fabric's limit). Writes the profile JSON and a polar
picture of E(θ) with K's rest ellipse, then corrects the paper's front lift
with the new profile and with the shipped one.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import kitsuke
from kitsuke.acquisition.acquire import Job, acquire_many
from kitsuke.acquisition.report import plot_regions
from kitsuke.acquisition.sweep import SweepSettings
from kitsuke.sink.atomic import staged_folder, write_json_atomic

COARSE_MESH = (("skirt_rows", 16), ("skirt_cols", 36), ("sleeve_cols", 5), ("sleeve_drop_rows", 5))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--garment", default="komon", help="komon, furisode, yukata or a TOML file")
    parser.add_argument("--body", default="M", help="S, M or L")
    parser.add_argument("--step-deg", type=float, default=30.0, help="θ step; must divide 180")
    parser.add_argument("--fine", action="store_true", help="the default mesh and 7 bisection steps")
    parser.add_argument("-o", "--output", default="out/example_acquire", help="folder for the profile and picture")
    args = parser.parse_args(argv)
    steps = 180.0 / args.step_deg if args.step_deg > 0 else 0.0
    if not (steps >= 2 and math.isclose(steps, round(steps))):
        parser.error(f"--step-deg {args.step_deg:g}: must divide 180 into 2 or more steps")
    try:
        return run(args)
    except kitsuke.KitsukeInputError as exc:  # an unknown body or garment, an unwritable output: one line
        print(f"acquire_profile: {exc}", file=sys.stderr)
        return 2


def run(args: argparse.Namespace) -> int:
    settings = SweepSettings() if args.fine else SweepSettings(bisection_steps=4, mesh=COARSE_MESH)
    out = Path(args.output)
    # the folder refused before the minutes of work if it cannot be written; both files land together or neither
    with staged_folder(out) as stage:
        acq = acquire_many([Job(args.garment, args.body)], step_deg=args.step_deg, settings=settings,
                           progress=True)[0]
        write_json_atomic(stage / "profile.json", acq.profile.to_json(), indent=1)
        plot_regions(acq, stage / "regions.png")
    measured = kitsuke.load_profile(out / "profile.json")  # as the corrector reads it back
    for lv in ("knee", "ankle"):
        e = measured.level(lv).E_m
        print(f"{lv:5s}: E {e.min() * 100:.1f}-{e.max() * 100:.1f} cm over {len(e)} directions, "
              f"K's rest area {measured.level(lv).area_m2 * 1e4:.0f} cm²")

    clip = kitsuke.paper_clip("front_lift")
    lower = kitsuke.lower_body_from_motion(clip.motion, clip.mapping)
    for name, profile in (("measured", measured), ("shipped", kitsuke.load_profile())):
        report = kitsuke.evaluate(lower, kitsuke.make_corrector("paper", profile).correct(lower), profile)
        print(f"front lift, {name} profile: {report.raw_violation_frames} of {lower.n_frames} frames outside K raw, "
              f"{report.violation_frames} corrected; largest correction {report.max_angle_deg:.0f}°")
    print(f"wrote {out / 'profile.json'}, {out / 'regions.png'} ({acq.profile.provenance['time_s']} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
