"""Dress the person in a photograph: the kimono over them, uncorrected beside corrected.

    .venv/bin/python examples/dress_photo.py ../shared/data/images/messi5.jpg -o out/example_photo.png

MediaPipe finds the person (its model ships in the wheel, nothing is
downloaded), the legs are corrected into the kimono's reach, the kimono is
simulated on the corrected body and rendered with the photo's camera, and
the raw legs the correction moved are erased from the picture.
"""

from __future__ import annotations

import argparse
import sys

import kitsuke


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("photo", help="a JPEG or PNG with one person in full view")
    parser.add_argument("-o", "--output", default="out/example_photo.png", help="the picture to write, .png or .jpg")
    parser.add_argument("--garment", default="komon", help="komon, furisode, yukata or a TOML file")
    parser.add_argument("--tailor", action="store_true",
                        help="cut the garment to the person's height (for a person it is too small for)")
    args = parser.parse_args(argv)

    options = kitsuke.TryOnOptions(garment=args.garment, compare=True, tailor=args.tailor)
    try:
        frame = kitsuke.dress_image(args.photo, args.output, options)
    except kitsuke.KitsukeInputError as exc:  # no person in view, an unreadable file: one line
        print(f"dress_photo: {exc}", file=sys.stderr)
        return 2
    left, right = frame.legs_outside_m
    raw_left, raw_right = frame.uncorrected_legs_outside_m
    print(f"{args.photo}: legs {'corrected' if frame.needed else 'left as they were'}; "
          f"outside the kimono: left {left * 100:.1f} cm, right {right * 100:.1f} cm "
          f"(uncorrected: left {raw_left * 100:.1f} cm, right {raw_right * 100:.1f} cm); wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
