"""The demo's total time: `kitsuke demo` (the paper's two motions, corrected, dressed, rendered to MP4).

Goal (issue 5): at most 2 minutes on 2 cores, no camera, no download.

    .venv/bin/python -m benchmarks.bench_demo --out out/bench
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

from kitsuke.cli import main as kitsuke_main
from kitsuke.sink.atomic import write_json_atomic


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rc = kitsuke_main(["demo", "-o", str(Path(tmp) / "demo")])
        wall = time.perf_counter() - t0
        report = json.loads((Path(tmp) / "demo" / "report.json").read_text())
    render = report.get("cloth_and_render", {})
    print(f"kitsuke demo: {wall:.1f} s in all (goal 120 s); video part {render.get('total_s')} s")
    out = Path(args.out) / "bench_demo.json"
    write_json_atomic(out, {"wall_s": wall, "render": render, "machine": platform.platform()})
    print(f"wrote {out}")
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
