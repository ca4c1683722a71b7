"""The demo's total time: `kitsuke demo` (the paper's two motions, corrected, dressed, rendered to MP4).

Goal (issue 5): at most 2 minutes on 2 cores, no camera, no download.

    .venv/bin/python -m benchmarks.bench_demo --out out/bench
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

if not __package__:  # run as a file: the repository root, for the shared `benchmarks`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import output_folder, write_json
from kitsuke.cli import main as kitsuke_main

PHOTOS = Path(__file__).resolve().parents[2] / "shared" / "data" / "images"  # as the Makefile's PHOTOS


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench_demo", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench", help="folder for bench_demo.json (default out/bench, from where it runs)")
    ap.add_argument("--photos", default=str(PHOTOS) if PHOTOS.is_dir() else None,
                    help="photos to dress as `make demo` does (default: the shared ones, where present)")
    args = ap.parse_args(argv)
    out = output_folder(ap.prog, args.out, "bench_demo.json") / "bench_demo.json"
    photos = ["--photos", args.photos] if args.photos else []
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rc = kitsuke_main(["demo", "-o", str(Path(tmp) / "demo"), *photos])
        wall = time.perf_counter() - t0
        if rc != 0:  # its one line is on stderr already; no report to read
            print(f"bench_demo: kitsuke demo failed (exit {rc}, its reason above); nothing timed", file=sys.stderr)
            return rc
        report = json.loads((Path(tmp) / "demo" / "report.json").read_text())
    render = report.get("cloth_and_render", {})
    print(f"kitsuke demo: {wall:.1f} s in all (goal 120 s); video part {render.get('total_s')} s "
          "(the files it wrote above were in a temporary folder, removed now; `make demo` keeps them)")
    write_json(ap.prog, out, {"wall_s": wall, "render": render, "photos": args.photos, "machine": platform.platform()})
    print(f"wrote {out}")
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
