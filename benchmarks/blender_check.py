"""Does kitsuke's BVH output open in Blender as the motion kitsuke means? Measured with Blender's importer.

For each shared clip, the raw file and ``kitsuke correct``'s output (default
method and profile) are imported with Blender's own BVH importer
(``bpy.ops.import_anim.bvh``, run in a separate bpy interpreter), and every
joint's world position (the pose bone's head) on every frame is compared with
kitsuke's forward kinematics of the same file (``read_bvh``, then
``Motion.positions_m``). Blender is given ``global_scale`` = kitsuke's metres
per file unit, so both sides are in metres; its default axis conversion
(forward -Z, up Y, to Blender's Z up) is undone, back to the file's Y up.
Reported per clip and file: frames kitsuke reads and keyframes Blender
makes, the frame rate of each (Blender's is the scene rate its importer sets
from Frame Time), and the largest and median joint position difference,
metres, with the joint and frame of the largest (and, for scale, how far the
correction moved joints). Where kitsuke reads a
joint's position channels as a displacement from OFFSET (the Character
Creator roots, ``position_channels_add``), the difference is also given
against kitsuke's FK with the channels read as the full translation, the
reading Blender's importer makes for every joint.

Blender goes in its own virtual environment, not the project's (bpy 4.2 wheels
are for CPython 3.11 only, and are ~0.5 GB)::

    python3.11 -m venv /tmp/bpyenv
    /tmp/bpyenv/bin/pip install bpy==4.2.0

Then, from the repository root::

    .venv/bin/python benchmarks/blender_check.py --bpy /tmp/bpyenv/bin/python --out out/bench

Prints a table and writes ``OUT/blender_check.json``; the corrected clips and
Blender's positions go to ``--work`` (default /tmp/blendercheck).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

if not __package__:  # run as a file: the repository root, for the shared `benchmarks`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from benchmarks import output_folder, write_json
from kitsuke.source.bvh import BvhClip, motion_from_values, parse_bvh, read_bvh

MOCAP = Path(__file__).resolve().parents[2] / "shared" / "data" / "mocap"

# Run inside the bpy interpreter: argv[-1] is a JSON job file, a list of
# {"bvh", "scale", "out"}; for each, writes OUT (.npz): names (J,), heads
# (F, J, 3) in the file's axes (Y up) and Blender units (metres here), keys
# (the most keyframes on any curve), fps (the scene rate the import set).
BLENDER_SCRIPT = r'''
import json
import sys

import bpy
import numpy as np
from bpy_extras.io_utils import axis_conversion

jobs = json.load(open(sys.argv[-1]))
for job in jobs:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    res = bpy.ops.import_anim.bvh(
        filepath=job["bvh"], global_scale=job["scale"], rotate_mode="NATIVE",
        axis_forward="-Z", axis_up="Y", frame_start=1,
        update_scene_fps=True, update_scene_duration=True, use_fps_scale=False,
    )
    if res != {"FINISHED"}:
        raise SystemExit(f"import failed: {job['bvh']}: {res}")
    (arm,) = [o for o in scene.objects if o.type == "ARMATURE"]
    action = arm.animation_data.action
    keys = max(len(fc.keyframe_points) for fc in action.fcurves)
    first = min(fc.keyframe_points[0].co[0] for fc in action.fcurves)
    # Blender world -> the file's axes: the inverse of the importer's conversion.
    to_file = axis_conversion(from_forward="-Z", from_up="Y").to_4x4().inverted() @ arm.matrix_world
    m = np.array(to_file, dtype=np.float64)
    bones = arm.pose.bones
    n = len(bones)
    heads = np.empty((keys, n, 3))
    buf = np.empty(n * 3, dtype=np.float32)
    for i in range(keys):
        scene.frame_set(int(round(first)) + i)
        bones.foreach_get("head", buf)
        heads[i] = buf.reshape(n, 3)
    heads = heads @ m[:3, :3].T + m[:3, 3]
    np.savez(job["out"], names=np.array([b.name for b in bones]), heads=heads, keys=keys,
             fps=scene.render.fps / scene.render.fps_base, first=first)
    print("imported", job["bvh"], keys, "keys", flush=True)
'''


def blender_positions(bpy_python: str, jobs: list[dict], work: Path) -> None:
    """Import each job's BVH in one bpy process; the results land in each job's ``out``.

    Parameters
    ----------
    bpy_python
        The interpreter that has ``bpy``.
    jobs
        Each {"bvh": path, "scale": metres per file unit, "out": .npz path}.
    work
        Folder for the job file and the embedded script.
    """
    script = work / "blender_import.py"
    script.write_text(BLENDER_SCRIPT)
    with tempfile.NamedTemporaryFile("w", suffix=".json", dir=work, delete=False) as f:
        json.dump(jobs, f)
    try:
        proc = subprocess.run([bpy_python, str(script), f.name], capture_output=True, text=True, check=False)
    finally:
        os.unlink(f.name)
    if proc.returncode != 0:
        raise RuntimeError(f"bpy failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")


def correct(clip: Path, out: Path, *options: str) -> None:
    """``kitsuke correct CLIP -o OUT [OPTIONS]``, default method and profile, in this interpreter's environment."""
    proc = subprocess.run([sys.executable, "-m", "kitsuke", "correct", str(clip), "-o", str(out), *options],
                          capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"kitsuke correct {clip} failed ({proc.returncode}): {proc.stderr[-2000:]}")


def full_translation_positions_m(clip: BvhClip) -> np.ndarray:
    """(F, J, 3) kitsuke FK with every position channel read as the full translation (Blender's reading), metres."""
    doc, skel_file_units = parse_bvh(clip.document.path)
    motion = motion_from_values(skel_file_units, doc.channels, doc.values, clip.motion.frame_time_s,
                                clip.scale_m, None)
    return motion.positions_m()


def compare(kitsuke_m: np.ndarray, names: tuple[str, ...], blender: dict) -> dict:
    """Joint position differences, kitsuke's FK against Blender's pose bone heads.

    Parameters
    ----------
    kitsuke_m
        (F, J, 3) kitsuke joint positions, metres, Y up.
    names
        The J joint names.
    blender
        The bpy side's .npz contents (names, heads (F', J', 3) metres, Y up).

    Returns
    -------
    dict
        max_m, median_m (over every joint and frame both have), worst joint and
        frame (0-based), and the joints Blender lacks.
    """
    bnames = [str(n) for n in blender["names"]]
    index = {n: i for i, n in enumerate(bnames)}
    have = [j for j, n in enumerate(names) if n in index]
    f = min(kitsuke_m.shape[0], blender["heads"].shape[0])
    b = blender["heads"][:f][:, [index[names[j]] for j in have]]
    d = np.linalg.norm(kitsuke_m[:f][:, have] - b, axis=2)
    fi, ji = np.unravel_index(int(np.argmax(d)), d.shape)
    return {"max_m": float(d.max()), "median_m": float(np.median(d)),
            "worst_joint": names[have[ji]], "worst_frame": int(fi),
            "missing_in_blender": [n for n in names if n not in index]}


def _no_bpy(bpy_python: str) -> str | None:
    """Why ``bpy_python`` cannot import bpy, in a few words, or None when it can."""
    try:
        proc = subprocess.run([bpy_python, "-c", "import bpy"], capture_output=True, text=True, timeout=120,
                              check=False)
    except OSError as exc:  # not there, not executable
        return f"cannot run it ({exc.strerror or exc})"
    except subprocess.TimeoutExpired:
        return "'import bpy' did not finish in 120 s"
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
        return f"cannot import bpy ({last})"
    return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="blender_check", description=__doc__.splitlines()[0])
    ap.add_argument("--bpy", required=True, help="python interpreter with bpy (its own venv)")
    ap.add_argument("--out", default="out/bench",
                    help="folder for blender_check.json (default out/bench, from where it runs)")
    ap.add_argument("--data", default=str(MOCAP), help="folder of .bvh clips")
    ap.add_argument("--work", default="/tmp/blendercheck", help="corrected clips and Blender's positions")
    args = ap.parse_args(argv)
    out = output_folder(ap.prog, args.out, "blender_check.json") / "blender_check.json"
    work = output_folder(ap.prog, args.work)
    data = Path(args.data)
    clips = sorted(data.glob("*.bvh")) if data.is_dir() else []
    if not clips:  # before the work folder is made: it was left empty, exit 1
        why = "no .bvh clips in it" if data.is_dir() else ("is a file, not a folder" if data.exists() else
                                                          "no such folder")
        print(f"{ap.prog}: --data {data}: {why}", file=sys.stderr)
        return 2
    no_bpy = _no_bpy(args.bpy)
    if no_bpy:  # before the clips are corrected: a traceback came after them, the corrected files left
        print(f"{ap.prog}: --bpy {args.bpy}: {no_bpy}", file=sys.stderr)
        return 2
    try:
        work.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"{ap.prog}: {work}: cannot make the folder ({exc.strerror or exc})", file=sys.stderr)
        return 2

    files = []  # (clip name, kind, path, BvhClip), raw then corrected
    full_rows = []  # the same for the clips also written with --positions full
    for clip in clips:
        raw = read_bvh(clip)
        corrected_path = work / f"{clip.stem}.corrected.bvh"
        correct(clip, corrected_path)
        files.append((clip.stem, "raw", clip, raw))
        files.append((clip.stem, "corrected", corrected_path, read_bvh(corrected_path, units=raw.units)))
        if raw.additive_positions.any():  # also written the way Blender reads position channels
            full_path = work / f"{clip.stem}.corrected-full.bvh"
            correct(clip, full_path, "--positions", "full")
            full_rows.append((clip.stem, "corrected --positions full", full_path, read_bvh(full_path, units=raw.units)))
    jobs: list[dict[str, Any]] = [
        {"bvh": str(p.resolve()), "scale": c.scale_m, "out": str(work / f"{p.stem}.{kind.split()[0]}.blender.npz")}
        for name, kind, p, c in files + full_rows]
    blender_positions(args.bpy, jobs, work)

    rows: list[dict[str, Any]] = []
    raw_m = np.empty(0)  # the raw file's joint positions, read before its corrected file's row
    for (name, kind, path, c), job in zip(files + full_rows, jobs):
        with np.load(job["out"]) as z:
            blender = {k: z[k] for k in z.files}
        m = c.motion
        row = {"clip": name, "file": kind, "path": str(path), "units": c.units, "scale_m": c.scale_m,
               "frames_kitsuke": m.n_frames, "frames_blender": int(blender["keys"]),
               "fps_kitsuke": m.fps, "fps_blender": float(blender["fps"]),
               **compare(m.positions_m(), m.skeleton.names, blender)}
        if c.additive_positions.any():
            added = [m.skeleton.names[j] for j in np.flatnonzero(c.additive_positions)]
            as_full = compare(full_translation_positions_m(c), m.skeleton.names, blender)
            row["additive_joints"] = added
            row["as_full_translation"] = {k: as_full[k] for k in ("max_m", "median_m", "worst_joint", "worst_frame")}
        if kind == "raw":
            raw_m = m.positions_m()
        elif kind == "corrected":  # how far the correction moved joints (kitsuke's FK), for scale
            row["corrected_moved_max_m"] = float(np.linalg.norm(m.positions_m() - raw_m, axis=2).max())
        rows.append(row)
    full_rows_out = rows[2 * len(clips):]
    rows = rows[: 2 * len(clips)]

    print("| clip | frames kitsuke / Blender | fps kitsuke / Blender | correction moved joints by, m "
          "| raw: max / median m (worst joint, frame) | corrected: max / median m (worst joint, frame) |")
    print("|---|---|---|---|---|---|")
    for raw_row, cor in zip(rows[0::2], rows[1::2]):
        cells = []
        for r in (raw_row, cor):
            cell = f"{r['max_m']:.2e} / {r['median_m']:.2e} ({r['worst_joint']}, {r['worst_frame']})"
            if "as_full_translation" in r:
                a = r["as_full_translation"]
                cell += f"; positions as full translation: {a['max_m']:.2e} / {a['median_m']:.2e}"
            cells.append(cell)
        frames = f"{raw_row['frames_kitsuke']} / {raw_row['frames_blender']}"
        if (cor["frames_kitsuke"], cor["frames_blender"]) != (raw_row["frames_kitsuke"], raw_row["frames_blender"]):
            frames += f" (corrected {cor['frames_kitsuke']} / {cor['frames_blender']})"
        print(f"| {raw_row['clip']} | {frames} | {raw_row['fps_kitsuke']:.6f} / {raw_row['fps_blender']:.6f} | "
              f"{cor['corrected_moved_max_m']:.3f} | {cells[0]} | {cells[1]} |")
    for r in full_rows_out:
        print(f"{r['clip']}, corrected --positions full: {r['frames_kitsuke']} / {r['frames_blender']} frames, "
              f"{r['max_m']:.2e} / {r['median_m']:.2e} m ({r['worst_joint']}, {r['worst_frame']})")
    bpy_version = subprocess.run([args.bpy, "-c", "import bpy; print(bpy.app.version_string)"],
                                 capture_output=True, text=True, check=False).stdout.strip().splitlines()
    write_json(ap.prog, out, {"blender": bpy_version[-1] if bpy_version else None, "rows": rows,
                              "positions_full": full_rows_out})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
