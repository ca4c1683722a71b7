"""Run the tube-and-legs scene in the reference cloth peers; print a table, write JSON.

    python -m benchmarks.peers --seconds 3 --out out/bench
    python -m benchmarks.peers --peers mujoco-flex --seconds 1

``--out`` is a folder, as for the other benchmarks (``peers.json`` in it); a path
ending in ``.json`` that is not a folder is the file itself (``--out
out/bench/peers.json``, as the Makefile gives it).

Each peer runs the scene's first ``--seconds`` (per peer with
``--seconds-mujoco-flex 1`` and the like). A peer whose package is missing is
reported and skipped; the exit status is 1 if any requested peer could not run.
The JSON is written to a temporary name and renamed.
"""

from __future__ import annotations

import argparse
import platform
import sys
from dataclasses import asdict
from pathlib import Path

from benchmarks import output_file, output_folder, positive_float, positive_int, write_json
from benchmarks.peers import PEERS, PeerResult, run_peer
from benchmarks.peers.scene import TubeScene

NAME = "peers.json"


def table(results: list[PeerResult]) -> str:
    """Markdown table of the peers' figures, with ratios to the first peer."""
    rows = [
        "| peer | frames | ms/frame | warm-up s | max strain | penetration mm | time x | strain x | pen x |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    if not results:
        return "\n".join(rows)
    base = results[0]

    def ratio(a: float, b: float) -> str:
        return f"{a / b:.2f}" if b else "-"

    for r in results:
        rows.append(
            f"| {r.name} | {r.frames} | {r.ms_per_frame:.1f} | {r.warmup_s:.1f} | {r.max_strain:.4f} | "
            f"{r.penetration_m * 1e3:.2f} | {ratio(r.ms_per_frame, base.ms_per_frame)} | "
            f"{ratio(r.max_strain, base.max_strain)} | {ratio(r.penetration_m, base.penetration_m)} |"
        )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks.peers", description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=positive_float, default=3.0, help="motion time to simulate (default 3, all of it)")
    ap.add_argument("--peers", default=",".join(PEERS), help=f"comma-separated, of {', '.join(PEERS)}")
    for name in PEERS:
        ap.add_argument(f"--seconds-{name}", type=positive_float, default=None, help=f"override --seconds for {name}")
    ap.add_argument("--around", type=positive_int, default=48, help="vertices around each ring (3 or more)")
    ap.add_argument("--rings", type=positive_int, default=40, help="rings, both ends included (2 or more)")
    ap.add_argument("--out", default="out/bench",
                    help=f"folder for {NAME} (default out/bench); a path ending in .json: that file")
    args = ap.parse_args(argv)
    names = [p.strip() for p in args.peers.split(",") if p.strip()]
    unknown = [n for n in names if n not in PEERS]
    if unknown or not names:  # refused before the first peer runs, not reported after the others
        ap.error(f"--peers: no peer {', '.join(map(repr, unknown)) or 'given'} (peers: {', '.join(PEERS)})")
    try:
        scene = TubeScene(around=args.around, rings=args.rings)
    except ValueError as exc:
        ap.error(str(exc))
    seconds_of = {name: getattr(args, f"seconds_{name.replace('-', '_')}", None) or args.seconds for name in names}
    for name, seconds in seconds_of.items():
        if scene.n_frames(seconds) < 1:
            ap.error(f"{name}: {seconds:g} s of motion is not one frame (1/{scene.fps:g} s)")
    out = Path(args.out)
    if out.suffix.lower() == ".json" and not out.is_dir():
        out = output_file(ap.prog, args.out)
    else:
        out = output_folder(ap.prog, args.out, NAME) / NAME

    results: list[PeerResult] = []
    failed: dict[str, str] = {}
    for name, seconds in seconds_of.items():
        print(f"{name}: {seconds:g} s of motion ...", flush=True)
        try:
            results.append(run_peer(name, scene, seconds))
        except ImportError as e:
            failed[name] = f"not installed ({e}); pip install -e '.[peers]'"
        except KeyError as e:
            failed[name] = str(e)
        if name in failed:
            print(f"{name}: skipped: {failed[name]}", file=sys.stderr)
    print(f"\ntube {scene.around} x {scene.rings} = {scene.n_vertices} vertices; ratios to the first peer")
    print(table(results))
    for r in results:
        print(f"- {r.name}: {r.notes}")
    doc = {
        "schema": "kitsuke/bench-cloth-peers",
        "version": 1,
        "machine": platform.processor() or platform.machine(),
        "scene": {
            "around": scene.around,
            "rings": scene.rings,
            "vertices": scene.n_vertices,
            "fps": scene.fps,
            "duration_s": scene.duration_s,
        },
        "peers": [asdict(r) for r in results],
        "failed": failed,
    }
    write_json(ap.prog, out, doc)
    print(f"wrote {out}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
