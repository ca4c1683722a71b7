"""The ``kitsuke`` command.

Bad input ends with one line on stderr naming the file (and line or joint)
and the problem, exit status 2, and no output file left behind.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import fnmatch
import glob
import json
import math
import os
import re
import sys
import time
from dataclasses import asdict
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from tqdm import tqdm

from kitsuke.errors import KitsukeInputError, parse_json, read_text_file
from kitsuke.sink.video import IMAGE_SUFFIXES, h264_size_problem

if TYPE_CHECKING:
    from collections.abc import Iterator

    from kitsuke.core.lower_body import LowerBody
    from kitsuke.correction.metrics import Report
    from kitsuke.correction.profile import ConstraintProfile
    from kitsuke.correction.result import CorrectionResult

EXIT_BAD_INPUT = 2
EXIT_TERMINATED = 128 + 15  # SIGTERM, as signals.py raises it
MAX_SIZE_PX = 4096  # a view's width or height, pixels: llvmpipe refuses frame buffers far past it
MIN_SIZE_PX = 64  # and at least: a 10x10 view shows nothing of the kimono
MAX_BISECTION_STEPS = 30  # acquire: 30 halvings of a 0.4 m bone bring the tolerance under a nanometre
TRYON_TAILOR_HELP = ("cut the garment to the person's height: every measurement times it / 1.60 m (for a person "
                     "the garment as written is too small for)")
TAILOR_HELP = "cut the garment to the clip's body: every measurement times its height / 1.60 m (for a body the garment as written is too small for)"


def _is_file(text: str | os.PathLike) -> bool:
    """Whether ``text`` names a file; False for what cannot be one (a --map's role=Joint text of
    over 255 characters raised "File name too long" from ``Path.is_file``)."""
    try:
        return Path(text).is_file()
    except (OSError, ValueError):
        return False


def _load_common(args):
    from kitsuke.core.mapping import parse_map_argument
    from kitsuke.source.bvh import read_bvh

    joint_map = None
    if getattr(args, "map", None) is not None:
        if _is_file(args.map):
            joint_map = parse_json(read_text_file(args.map, "joint map"), args.map)
            if not isinstance(joint_map, dict) or not joint_map:
                raise KitsukeInputError(args.map, 'a joint map must be a non-empty JSON object {"role": "joint name", ...}')
            for role, name in joint_map.items():
                if not isinstance(name, str):
                    raise KitsukeInputError(args.map, f"{role!r} maps to {json.dumps(name)}, not a joint's name (a string)")
        elif "=" not in args.map and args.map.strip(" ,"):  # neither a file nor role=Joint pairs: a file not there
            what = "a folder, not a joint map file" if Path(args.map).is_dir() else "no such file"
            raise KitsukeInputError(f"--map {args.map}", f"{what}, and not role=JointName pairs")
        else:
            joint_map = parse_map_argument(args.map)
    # inspect says what a file is: one not Y up is read, with a note, where the others refuse it
    clip = read_bvh(args.input, units=args.units, joint_map=joint_map,
                    require_y_up=getattr(args, "command", None) != "inspect")
    for note in clip.notes:
        print(f"kitsuke: note: {args.input}: {note}", file=sys.stderr)
    return clip, _profile(args)


def _profile(args: argparse.Namespace):
    """``--profile``; without it, for a command that dresses a garment, the shipped profile acquired
    for that garment and body where one ships (``--garment furisode``: furisode-M), else komon M."""
    from kitsuke.cloth.garment import load_garment
    from kitsuke.correction.profile import load_profile, profile_for

    given = getattr(args, "profile", None)
    if given is None and getattr(args, "garment", None) is not None:
        return profile_for(load_garment(args.garment), getattr(args, "body", "M"))
    profile = load_profile(given)
    sweep = profile.provenance.get("sweep") if isinstance(profile.provenance, dict) else None
    mesh = sweep.get("mesh") if isinstance(sweep, dict) else None  # provenance is free-form: a file's own words
    if mesh:  # a mesh other than the default's: --coarse
        told = ", ".join(f"{k} {v}" for k, v in mesh.items()) if isinstance(mesh, dict) else str(mesh)
        print(f"kitsuke: note: profile {profile.name} was acquired on another mesh than the default "
              f"({told}; --coarse?): its E is not a default acquisition's (the coarse mesh reads it wider)",
              file=sys.stderr)
    step_deg = math.degrees(profile.knee.step_rad)
    if step_deg > 5.0 + 1e-9:  # METHOD.md: E sampled every 5° or finer
        print(f"kitsuke: note: profile {profile.name} gives E every {step_deg:g}°, coarser than the paper's 5° "
              "(--step-deg): E between its directions is interpolated", file=sys.stderr)
    return profile


def cmd_inspect(args: argparse.Namespace) -> int:
    """``kitsuke inspect``: a clip's frames, frame rate, units found and joint mapping; exit status."""
    from kitsuke.core.body_pose import UPPER_KEYPOINTS, find_upper_joints
    from kitsuke.core.mapping import leg_length_m
    from kitsuke.core.timing import rate_meant

    clip, _ = _load_common(args)
    m = clip.motion
    # the rate the Frame Time's six digits mean (0.008333 s: 120, not 120.005), as the timing reads it
    meant = rate_meant(m.fps)
    rate = f"{meant.numerator}" if meant.denominator == 1 else f"{float(meant):.3f}"
    print(f"file        {args.input}")
    print(f"frames      {m.n_frames} at {rate} fps (Frame Time {m.frame_time_s:.7g} s; "
          f"{m.n_frames * m.frame_time_s:.2f} s)")
    print(f"joints      {m.skeleton.n_joints}")
    print(f"units       {clip.units} ({clip.scale_m:g} m per unit, {'found from the leg length' if clip.units_inferred else 'given'})")
    print(f"leg length  {leg_length_m(m.skeleton, clip.mapping.joints):.3f} m (hip to ankle)")
    added = [m.skeleton.names[j] for j in clip.additive_positions.nonzero()[0]]
    if added:
        print(f"positions   added to OFFSET for {', '.join(added)} (Blender reads them as the full translation: "
              f"correct --positions full writes them so)")
    print(f"mapping     {clip.mapping.family}")
    for role, name in sorted(clip.mapping.names(m.skeleton).items()):
        print(f"  {role:8s} {name}")
    upper = find_upper_joints(m.skeleton)  # the kimono's top and sleeves follow these
    print("upper body")
    for role in UPPER_KEYPOINTS:
        print(f"  {role:10s} {m.skeleton.names[upper[role]] if role in upper else '(none: placed from the hips)'}")
    return 0


def _correct_clip(clip, profile, method: str):
    from kitsuke.core.lower_body import lower_body_from_motion
    from kitsuke.correction.baselines import make_corrector

    lower = lower_body_from_motion(clip.motion, clip.mapping)
    return lower, make_corrector(method, profile).correct(lower)


def cmd_correct(args: argparse.Namespace) -> int:
    """``kitsuke correct``: one method over a clip, written as BVH on the source's skeleton (plots, report); exit status."""
    from kitsuke.correction.apply import floor_fix_for
    from kitsuke.correction.metrics import evaluate, format_table
    from kitsuke.sink.bvh import (
        can_lift,
        check_exportable,
        corrected_document,
        full_translations,
        write_bvh,
        written_floor_fix,
    )
    from kitsuke.sink.report import report_json, write_report

    steps = ["read", "correct"] + (["plot"] if args.plot else []) + (["report"] if args.report else []) + ["write"]
    bar = tqdm(steps, desc="kitsuke correct", unit="step", disable=None, leave=False)
    clip, profile = _load_common(args)
    check_exportable(clip.document, clip.motion.skeleton.names, clip.mapping)
    bar.update()
    lower, result = _correct_clip(clip, profile, args.method)
    needed = floor_fix_for(clip.motion, clip.mapping, result)
    doc = corrected_document(clip.document, clip.motion, clip.mapping, result, clip.scale_m, needed)
    if args.positions == "full":
        doc = full_translations(doc, clip.motion.skeleton.offsets_m / clip.scale_m, clip.additive_positions)
    fix = written_floor_fix(clip.document, clip.motion, clip.mapping, result, needed)
    report = evaluate(lower, result, profile)
    bar.update()
    with _together(args.output, args.report, args.plot, _files_read(args)) as (bvh, report_file, plots):
        if plots:
            _write_plots(lower, [result], profile, plots, Path(args.input).name, fixes=[fix])
            bar.update()
        if report_file:
            floor = fix.to_dict()
            floor["figures"] = "the methods' figures are of the correction, before this lift and turn"
            if needed.lifted.any() and not fix.lifted.any():  # a root without a Y position channel
                floor["not_raised_largest_m"] = round(float(needed.lift_m.max()), 4)
            write_report(report_file, report_json(str(args.input), profile, [report], extra={"floor": floor}))
            bar.update()
        if bvh is None:
            raise RuntimeError("correct staged no output file")
        write_bvh(bvh, doc)
    bar.close()
    lifted_or_turned = fix.lifted.any() or fix.turned.any()  # the BVH has them; the figures are the corrector's
    print(format_table([report], title=f"{args.input} ({profile.label}{', provisional' if profile.provisional else ''}"
                                       f"{'; figures before the floor lift and foot turn given after the table' if lifted_or_turned else ''})"))
    lift = needed.lift_m
    if lift.any() and can_lift(clip.document, clip.motion):
        print(f"raised on {_frames(int((lift > 0).sum()))}, by up to {lift.max() * 100:.1f} cm, so that the corrected "
              f"ankles stay above the floor the raw ankles stood on")
    elif lift.any():
        print(f"kitsuke: {args.input}: not raised: the root has no Y position channel, so the corrected ankles go up "
              f"to {lift.max() * 100:.1f} cm under the floor on {_frames(int((lift > 0).sum()))}", file=sys.stderr)
    if fix.turned.any():
        print(f"feet turned toe up on {_frames(int(fix.turned.any(axis=1).sum()))}, by up to "
              f"{fix.largest_turn_deg:.0f}°, so that the corrected toes stay above the floor the raw toes stood on")
    return 0


@contextlib.contextmanager
def _together(
    output: str | None, report: str | None, plots: str | None, protect: dict[Path, str]
) -> Iterator[tuple[Path | None, ...]]:
    """Temporary places for a command's output file, report and pictures' folder (None where
    not asked for), moved into place together when the block ends without error; on any error
    none of them is written (``sink.atomic``). ``protect``: the files the command reads
    (``_files_read``), which no picture may replace."""
    from kitsuke.signals import held
    from kitsuke.sink.atomic import atomic_path, staged_folder

    with contextlib.ExitStack() as stack:
        yield (
            stack.enter_context(atomic_path(output)) if output else None,
            stack.enter_context(atomic_path(report)) if report else None,
            stack.enter_context(staged_folder(plots, protect=protect)) if plots else None,
        )
        with held():  # the renames, all of them, before a signal stops the run between two
            stack.close()


def _frames(n: int) -> str:
    """'1 frame', 'n frames'."""
    return f"{n} frame" + ("" if n == 1 else "s")


def _write_plots(lower, results, profile, folder, title: str, fixes=None) -> None:
    """floor.png, heights.png and steps.png in ``folder``: raw, and of ``results`` the paper's and
    clamp's (``compare``'s six paths in one panel hide each other; the API plots any list).
    ``fixes``: one ``FloorFix`` per result, its heights drawn as written (``correct``); None: as
    the corrector left them, before the floor lift (``compare``)."""
    from kitsuke.viz.plots import plot_floor, plot_heights, plot_steps

    if lower.n_frames < 2:  # drawn all the same: the pose on the floor, its heights as dots, no step
        print(f"kitsuke: note: {title}: one frame, so the plots show its pose and no motion", file=sys.stderr)
    keep = [i for i, r in enumerate(results) if r.method in ("paper", "clamp")] or list(range(len(results)))
    shown = [results[i] for i in keep]
    if len(shown) < len(results):  # the pictures said nothing of the methods left out
        title = f"{title}\n(drawn: raw, {' and '.join(r.method for r in shown)}; the table has all {len(results)})"
    plot_floor(lower, shown, profile, Path(folder) / "floor.png", title=title)
    plot_heights(lower, shown, Path(folder) / "heights.png", title=title,
                 fixes=None if fixes is None else [fixes[i] for i in keep])
    plot_steps(lower, shown, Path(folder) / "steps.png", title=title)


def compare_reports(
    lower: LowerBody, profile: ConstraintProfile, methods: tuple[str, ...]
) -> tuple[list[CorrectionResult], list[Report]]:
    """Each method in ``methods`` over ``lower``: its correction and its report, in order."""
    from kitsuke.correction.baselines import make_corrector
    from kitsuke.correction.metrics import evaluate

    results = [make_corrector(m, profile).correct(lower) for m in methods]
    return results, [evaluate(lower, r, profile) for r in results]


def cmd_compare(args: argparse.Namespace) -> int:
    """``kitsuke compare``: every method over a clip, one table (report, plots); exit status."""
    from kitsuke.core.lower_body import lower_body_from_motion
    from kitsuke.correction.baselines import METHODS
    from kitsuke.correction.metrics import format_table
    from kitsuke.sink.report import report_json, write_report

    clip, profile = _load_common(args)
    lower = lower_body_from_motion(clip.motion, clip.mapping)
    reach = profile.knee.reach is not None and profile.ankle.reach is not None
    methods = METHODS if reach else tuple(m for m in METHODS if m != "paper-no-reach")  # else the same as paper
    results, reports = compare_reports(lower, profile, methods)
    # the outputs' staging first: a folder that refuses a file (/proc) said so after the table
    with _together(None, args.report, args.plot, _files_read(args)) as (_, report_file, plots):
        print(format_table(reports, title=f"{Path(args.input).name}: {lower.n_frames} frames, profile {profile.label}"
                                          + ("" if reach else " (no reach: paper-no-reach is paper)")))
        if report_file:
            write_report(report_file, report_json(str(args.input), profile, reports))
        if plots:
            _write_plots(lower, results, profile, plots, Path(args.input).name)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """``kitsuke demo``: the paper's two motions corrected, dressed and rendered (or ``--photos``); exit status."""
    from kitsuke.core.lower_body import lower_body_from_motion
    from kitsuke.correction.baselines import METHODS
    from kitsuke.correction.metrics import format_table
    from kitsuke.experiment.paper_motions import PAPER_MOTIONS, paper_clip
    from kitsuke.sink.atomic import staged_folder
    from kitsuke.sink.bvh import corrected_document, write_bvh
    from kitsuke.sink.report import report_json, write_report

    started_s = time.perf_counter()
    final = Path(args.output)
    profile = _profile(args)
    from kitsuke.cloth.garment import load_garment

    load_garment(args.garment)  # a bad garment is refused before anything is written, even if unused
    if args.photos and not Path(args.photos).is_dir():  # a photo given said "no such folder"
        raise KitsukeInputError(str(args.photos), "is a file, not a folder of photos (--photos takes a folder)"
                                if Path(args.photos).exists() else "no such folder of photos")
    if args.photos and Path(args.photos).resolve().is_relative_to(final.resolve()):
        raise KitsukeInputError(f"--photos {args.photos}", f"is inside the demo's folder {final}, which "
                                "the demo writes over; give photos from elsewhere")
    if args.photos and not _photos_in(Path(args.photos)):
        raise KitsukeInputError(str(args.photos), f"no photos ({', '.join(IMAGE_SUFFIXES)}) in this folder")
    # every file of the run appears at the end, or none; an earlier run's key frames and photos go
    # (and a video a run killed between its folder and its rename left in the folder)
    with staged_folder(final, replaces=("keyframes/*/frame_*.png", "tryon/*.png", _DEMO_VIDEO)) as stage:
        summary = {}
        for name in tqdm(PAPER_MOTIONS, desc="kitsuke demo", unit="motion", disable=None):
            clip = paper_clip(name)
            lower = lower_body_from_motion(clip.motion, clip.mapping)
            results, reports = compare_reports(lower, profile, METHODS)
            paper = results[0]
            write_bvh(stage / name / "raw.bvh", clip.document)
            write_bvh(stage / name / "corrected.bvh", corrected_document(clip.document, clip.motion, clip.mapping, paper, clip.scale_m))
            _write_plots(lower, results, profile, stage / name, f"paper §4: {name}")
            write_report(stage / name / "report.json", report_json(name, profile, reports))
            summary[name] = [r.to_dict() for r in reports]
            tqdm.write(format_table(reports, title=f"\n{name} ({lower.n_frames} frames, {profile.name})"))
        video_note, doc = "", {"profile": profile.name, "motions": summary}
        video_path = final.with_suffix(".mp4")
        if not args.no_video:  # staged with the rest, then put beside the folder once that is in place
            doc["cloth_and_render"] = _demo_video(profile, args.garment, stage / _DEMO_VIDEO, stage)
            video_note = f", {video_path} and key frames in {final}/keyframes/"
        if args.photos:
            doc["tryon"] = _demo_photos(Path(args.photos), stage / "tryon", args.garment, args.profile)
            dressed = sum("not_dressed" not in v for v in doc["tryon"].values())
            video_note += (f", {dressed} of {len(doc['tryon'])} photos dressed in {final}/tryon/" if dressed
                           else f", none of its {len(doc['tryon'])} photos dressed (why: report.json, tryon)")
        write_report(stage / "report.json", doc)
    if not args.no_video:
        _move_beside(final / _DEMO_VIDEO, video_path)
    folders = " and ".join(f"{final}/{name}/" for name in PAPER_MOTIONS)  # "NAME/" was printed as it stands
    print(f"\nwrote {final}/report.json; per motion in {folders}, its BVH raw and corrected, report.json, "
          f"floor.png, heights.png and steps.png{video_note}; {time.perf_counter() - started_s:.0f} s in all")
    return 0


_DEMO_VIDEO = ".demo_video.mp4"  # the demo's video while it is staged in its folder


def _move_beside(staged: Path, target: Path) -> None:
    """Rename ``staged`` to ``target``; across file systems (a folder mounted apart from its
    parent), copy it there under a temporary name first, then rename."""
    import shutil

    from kitsuke.sink.atomic import atomic_path

    try:
        os.replace(staged, target)
    except OSError as exc:
        if exc.errno != errno.EXDEV:
            staged.unlink(missing_ok=True)
            raise KitsukeInputError(str(target), f"cannot write here ({exc.strerror or exc})") from None
        with atomic_path(target) as tmp:
            shutil.copyfile(staged, tmp)
        staged.unlink()


def _photos_in(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())


def _demo_photos(folder: Path, out: Path, garment: str, profile: str | None = None) -> dict:
    """Every photo in ``folder`` dressed, uncorrected beside corrected: ``out/NAME.png``; a photo
    that cannot be dressed (no person, legs not in view) is named on stderr and in the report.
    Per photo: whether the legs were corrected, and how far each leg (left, right) is outside
    the kimono, metres, corrected and uncorrected."""
    from kitsuke.live.app import TryOnOptions, dress_image

    figures: dict[str, dict[str, object]] = {}
    photos = _photos_in(folder)
    for photo in tqdm(photos, desc="kitsuke demo: photos", unit="photo", disable=None, leave=False):
        try:
            options = TryOnOptions(garment=garment, compare=True, profile=profile)  # the demo's --profile too
            frame = dress_image(photo, out / f"{photo.stem}.png", options)
        except KitsukeInputError as exc:  # one photo that cannot be dressed ends not the demo: said, reported
            tqdm.write(f"kitsuke demo: photo not dressed: {exc}", file=sys.stderr)
            figures[photo.name] = {"not_dressed": exc.problem}
            continue
        figures[photo.name] = {"corrected": frame.needed, "leg_outside_m": _per_leg(frame.legs_outside_m),
                               "uncorrected_leg_outside_m": _per_leg(frame.uncorrected_legs_outside_m)}
    return figures


def _per_leg(legs_m: tuple[float, float]) -> dict:
    """(left, right) metres as the report writes them, to 0.1 mm."""
    return {"left": round(float(legs_m[0]), 4), "right": round(float(legs_m[1]), 4)}


# the demo video's motions, named at the foot of their frames (the cut between them was a camera jump)
_DEMO_TITLES = {"side_spread": "paper, figure 4: the right leg spread to the side",
                "front_lift": "paper, figure 5: the right leg lifted to the front"}


def _demo_video(profile, garment_name: str, video_path: Path, out: Path) -> dict:
    """The paper's figures 4 and 5 as video: front and side, uncorrected beside corrected."""
    from kitsuke.cloth.garment import load_garment
    from kitsuke.cloth.run import corrected_pose, corrected_run
    from kitsuke.cloth.simulation import ClothSimulation
    from kitsuke.experiment.paper_motions import PAPER_MOTIONS, paper_clip
    from kitsuke.render.clip import Variant, render_clip, tiled_size_px
    from kitsuke.sink.video import VideoWriter

    garment = load_garment(garment_name)
    panel = (360, 450)
    figures: dict[str, object] = {}
    t0 = time.perf_counter()
    with VideoWriter(video_path, 30.0, tiled_size_px(panel, 2, 2, titled=True)) as video:
        for name in PAPER_MOTIONS:
            clip = paper_clip(name)
            motion, mapping = clip.motion, clip.mapping
            raw = corrected_pose(motion, mapping, None)
            cor, result = corrected_run(motion, mapping, "paper", profile)
            needed = result.needed
            variants = [Variant("uncorrected", raw, ClothSimulation.build(garment, raw)),
                        Variant("corrected", cor, ClothSimulation.build(garment, cor), needed, raw)]
            peak = raw.n_frames // 2
            stats = render_clip(variants, garment, video_path, views=("front", "side"), size_px=panel,
                                keyframes=(peak,), keyframe_dir=out / "keyframes" / name, progress=True,
                                video=video, title=_DEMO_TITLES.get(name, name))
            figures[name] = {
                "frames": stats.frames, "ms_per_frame": round(stats.ms_per_frame, 1),
                "leg_outside_m": {k: round(v, 4) for k, v in stats.leg_outside_m.items()},
            }
            tqdm.write(f"{name}: leg outside the kimono at worst {stats.leg_outside_m['uncorrected'] * 100:.1f} cm "
                       f"uncorrected, {stats.leg_outside_m['corrected'] * 100:.1f} cm corrected; "
                       f"{stats.ms_per_frame:.0f} ms a frame (cloth x2 + 4 views)")
    figures["total_s"] = round(time.perf_counter() - t0, 1)
    return figures


def _note_profile_garment(profile, garment, body: str) -> None:
    """Say on stderr when the profile correcting the motion was acquired for another garment (by
    its ``[garment] name``) or another body than the one dressed: the corrector then keeps the
    legs within that one's regions. By name, and by cut where the profile's garment can be read
    (a preset, or its file still there): a copy with a new pattern or a comment is the same cut,
    one named as a preset but narrower is not (``Garment.cut``; it was taken for the preset)."""
    from kitsuke.cloth.body import BODY_PRESETS, body_measures
    from kitsuke.cloth.garment import PRESETS, load_garment

    prov = profile.provenance if isinstance(profile.provenance, dict) else {}
    garment_of = prov.get("garment")  # the provisional profile's is a bare name, an acquired one's a table
    garment_of = garment_of if isinstance(garment_of, dict) else {}
    made, made_body = garment_of.get("name"), prov.get("body")
    if profile.provisional or not made:
        return
    body_name = next((b for b in BODY_PRESETS if asdict(body_measures(b)) == made_body), "another body")
    source = garment_of.get("source")
    acquired_on = None
    edited = False  # the dressed garment's file is the one acquired on, changed since
    candidates = []  # the garment the profile was acquired on: the preset of its name, its file
    try:
        if made in PRESETS:
            candidates.append((load_garment(made), False))
        if isinstance(source, str) and Path(source).is_file():
            candidates.append((load_garment(source), True))
    except KitsukeInputError:  # the file changed past reading: judged by the rest
        pass
    for candidate, is_file in candidates:  # where it is there as it was (its hash)
        if candidate.sha256 == garment_of.get("sha256"):
            acquired_on = candidate
            break
    else:
        edited = any(is_file and c.sha256 == garment.sha256 for c, is_file in candidates)
    recut = edited or (acquired_on is not None and made == garment.name and acquired_on.cut != garment.cut)
    if made != garment.name or body_name != body or recut:
        dressed = (f"{garment.name} from its file changed since," if edited else
                   f"{garment.name}, cut otherwise," if recut else garment.name)
        print(f"kitsuke: note: the correction keeps to profile {profile.name}, acquired for {made} on body "
              f"{body_name}; this run dresses {dressed} on body {body} (kitsuke acquire measures that "
              "one's own)", file=sys.stderr)


def cmd_simulate(args: argparse.Namespace) -> int:
    """``kitsuke simulate``: the kimono's cloth over a (corrected) clip, as npz, meshes and a preview; exit status."""
    from kitsuke import __version__
    from kitsuke.cloth.garment import PATTERNS, load_garment
    from kitsuke.cloth.run import corrected_pose, simulate_pose, solver_frames
    from kitsuke.core.body_pose import pelvis_joint
    from kitsuke.render.scene import Look
    from kitsuke.sink.atomic import refuse_over_input, staged_folder
    from kitsuke.sink.cloth_files import write_mesh, write_npz, write_preview, write_summary

    _at_least_one(args.max_frames, "--max-frames")
    clip, profile = _load_common(args)
    garment = load_garment(args.garment)
    method = None if args.method == "none" else args.method
    pose = corrected_pose(clip.motion, clip.mapping, method, profile)
    joint = pelvis_joint(clip.motion.skeleton, clip.mapping) if pose.pelvis_up is not None else None
    waist_up = "trunk axis, pelvis to neck" if joint is None else f"pelvis joint {clip.motion.skeleton.names[joint]}"
    n = len(solver_frames(pose, args.max_frames))  # both frame lists checked before anything runs
    picks = _frame_list(args.mesh_frames, "--mesh-frames", n)
    picks = [0, n // 2] if picks is None else picks
    preview = _frame_list(args.preview_frames, "--preview-frames", n)
    look = Look.of(garment) if args.mesh_format in ("obj", "glb") else None  # its pattern read before the run
    # all the files, or none of them; an earlier run's meshes in the folder go
    meshes = ("frame_*.obj", "frame_*.mtl", "frame_*.glb", "frame_*.ply", "kimono.png", "obi.png")
    read = _files_read(args)
    if garment.pattern not in PATTERNS:  # an image file: its copy beside the meshes may not replace it
        read[Path(garment.pattern).resolve()] = "the garment's pattern"
    for path in read:  # refused before the run, not after it (staged_folder would)
        if path.parent == Path(args.output).resolve() and any(
                fnmatch.fnmatch(path.name, n) for n in ("vertices.npz", "preview.png", "summary.json", *meshes)):
            refuse_over_input(Path(args.output) / path.name, read)
    run = simulate_pose(garment, pose, body=args.body, max_frames=args.max_frames, progress=True, tailor=args.tailor)
    if method:  # once the garment is known to fit: a garment too small was refused in two lines, this first
        _note_profile_garment(profile, garment, args.body)
    garment = run.sim.garment
    with staged_folder(args.output, replaces=meshes, protect=read) as stage:
        write_npz(run, stage / "vertices.npz")
        for k in picks:
            write_mesh(run, k, stage / f"frame_{k:05d}.{args.mesh_format}", look)
        write_preview(run, stage / "preview.png", picks=preview, keypoints_m=pose.keypoints_m,
                      title=f"{Path(args.input).name}, {args.method}")
        write_summary(run, stage / "summary.json", {
            "input": args.input, "garment": garment.name, "garment_source": garment.source,
            "garment_sha256": garment.sha256, "body": args.body, "tailored": bool(args.tailor),
            "waist_up": waist_up, "method": args.method, "profile": profile.name if method else None,
            "profile_source": profile.source if method else None, "kitsuke_version": __version__,
            "date": datetime.now(UTC).isoformat(timespec="seconds")})
    out = Path(args.output)
    s = run.summary()
    print(
        f"{args.input}: {_frames(s['frames'])}, garment {garment.name}, method {args.method}: "
        f"skirt strain max {s['max_strain'] * 100:.1f} % at simulated frame {s['max_strain_frame']} (the fabric's limit "
        f"{s['strain_limit'] * 100:.1f} %, over it on {_frames(s['frames_over_strain_limit'])}), leg outside max "
        f"{s['max_leg_outside_m'] * 100:.1f} cm at simulated frame {s['max_leg_outside_frame']} "
        f"({_frames(s['frames_outside_5mm'])} over 5 mm), "
        f"resets {s['resets']}, skirt re-dressed {s['redresses']}, {s['ms_per_frame_median']:.1f} ms a frame; "
        f"wrote {out}/"
    )
    return 0


def _frame_list(text: str | None, flag: str, n_frames: int) -> list[int] | None:
    """``0,30,60`` -> [0, 30, 60], each a simulated-frame index in 0..n_frames-1; None when not given."""
    if text is None:
        return None
    try:  # '' is no frame list: it wrote the default meshes, where --view '' is refused
        picks = [int(v) for v in text.split(",")]
    except ValueError:
        raise KitsukeInputError(f"{flag} {text}", "must be frame numbers separated by commas, e.g. 0,30,60") from None
    for k in picks:
        if not 0 <= k < n_frames:
            raise KitsukeInputError(flag, f"frame {k} is outside 0..{n_frames - 1}")
    twice = sorted({k for k in picks if picks.count(k) > 1})
    if twice:  # as --view refuses a view named twice: one mesh file written twice, one preview column drawn twice
        raise KitsukeInputError(f"{flag} {text}", f"names frame {', '.join(map(str, twice))} twice")
    return picks


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise KitsukeInputError(f"--size {text}", "must be WIDTHxHEIGHT, e.g. 640x480") from None
    if w <= 0 or h <= 0 or w % 2 or h % 2:
        raise KitsukeInputError(f"--size {text}", "width and height must be positive and even (H.264 yuv420p)")
    if max(w, h) > MAX_SIZE_PX:
        raise KitsukeInputError(f"--size {text}", f"at most {MAX_SIZE_PX} pixels a side (the renderer's frame buffer)")
    if min(w, h) < MIN_SIZE_PX:
        raise KitsukeInputError(f"--size {text}", f"at least {MIN_SIZE_PX} pixels a side")
    return w, h


def _views(text: str) -> tuple[str, ...]:
    """``front,side`` -> ("front", "side"), each one of render.scene.VIEWS."""
    from kitsuke.render.scene import VIEWS

    views = tuple(v.strip() for v in text.split(","))
    for v in views:
        if v not in VIEWS:
            raise KitsukeInputError(f"--view {text}", f"{v!r} is not a view; use {', '.join(VIEWS)} or several: front,side")
    if len(set(views)) < len(views):
        raise KitsukeInputError(f"--view {text}", "names a view twice")
    return views


def cmd_render(args: argparse.Namespace) -> int:
    """``kitsuke render``: a clip dressed and rendered to MP4 (``--compare``: uncorrected beside corrected); exit status."""
    from kitsuke.cloth.garment import load_garment
    from kitsuke.cloth.run import corrected_pose, corrected_run, stride_for
    from kitsuke.cloth.simulation import ClothSimulation
    from kitsuke.render.clip import Variant, render_clip, tiled_size_px

    size = _size(args.size)
    views = _views(args.view)
    _at_least_one(args.max_frames, "--max-frames")
    if args.compare and args.method == "none":  # it drew the one panel and said nothing of --compare
        raise KitsukeInputError("--compare --method none", "nothing to compare the uncorrected clip with; "
                                "leave one out")
    columns = 2 if args.compare else 1  # the variants render_clip tiles
    why = h264_size_problem(*tiled_size_px(size, columns, len(views)))
    if why:  # libx264 wrote it with exit 0, into a file players refuse
        raise KitsukeInputError(f"--size {args.size}", f"{why}, for {len(views)} view(s) of {columns} panel(s); "
                                "use a smaller --size or fewer views")
    clip, profile = _load_common(args)
    garment = load_garment(args.garment)
    stride = stride_for(clip.motion.frame_time_s)
    n = args.max_frames

    # each cloth cut to the whole clip's body, as simulate's is, and stepped through the frames drawn: cut to
    # the jete's first 60 frames, a third of them bent over, it was refused as too small (--tailor too)
    whole_raw = corrected_pose(clip.motion, clip.mapping, None).every(stride)
    raw = whole_raw.first(n)
    variants = []
    if args.compare or args.method == "none":
        variants.append(Variant("uncorrected", raw, ClothSimulation.build(garment, whole_raw, body=args.body,
                                                                          tailor=args.tailor)))
    if args.method != "none":
        cor, result = corrected_run(clip.motion, clip.mapping, args.method, profile)
        whole_cor = cor.every(stride)
        cor, needed = whole_cor.first(n), result.needed[::stride][:n]
        sim = ClothSimulation.build(garment, whole_cor, body=args.body, tailor=args.tailor)
        variants.append(Variant(f"corrected ({args.method})", cor, sim, needed, raw))
        _note_profile_garment(profile, garment, args.body)  # once the garment is known to fit
    stats = render_clip(variants, garment, args.output, views=views, size_px=size,
                        pattern=args.pattern, feedback=args.feedback,
                        debug_profile=profile if args.debug else None, progress=True,
                        skeleton=args.skeleton)
    outside = ", ".join(f"{k} {v * 100:.1f} cm" for k, v in stats.leg_outside_m.items())
    print(f"{args.output}: {_frames(stats.frames)} {stats.size_px[0]}x{stats.size_px[1]} in {stats.seconds:.1f} s "
          f"({stats.ms_per_frame:.0f} ms a frame); deepest leg point outside the kimono: {outside}")
    return 0


def cmd_acquire(args: argparse.Namespace) -> int:
    """``kitsuke acquire``: E, K and the reach measured from the cloth (one garment, or ``--catalog``); exit status."""
    from kitsuke.acquisition.acquire import Job, acquire_many
    from kitsuke.acquisition.report import plot_limits, plot_reach, plot_regions
    from kitsuke.acquisition.sweep import SweepSettings
    from kitsuke.cloth.body import body_measures
    from kitsuke.correction.profile import profile_from_json
    from kitsuke.sink.atomic import check_output, staged_folder, write_json_atomic

    bodies = [b.strip() for b in args.body.split(",") if b.strip()]
    if not bodies:
        raise KitsukeInputError(f"--body {args.body!r}", "names no body (S, M or L, comma-separated)")
    for b in bodies:
        body_measures(b)  # an unknown preset is one line before the sweep
    if len(set(bodies)) < len(bodies):
        raise KitsukeInputError(f"--body {args.body}", "names a body twice")
    n_steps = 180.0 / args.step_deg if args.step_deg > 0 else 0.0
    if not (args.step_deg >= 0.5 and abs(n_steps - round(n_steps)) < 1e-9 and round(n_steps) >= 2):
        raise KitsukeInputError(f"--step-deg {args.step_deg:g}", "must divide 180° into 2 or more steps of at least 0.5°")
    if not 1 <= args.bisection_steps <= MAX_BISECTION_STEPS:
        raise KitsukeInputError(f"--bisection-steps {args.bisection_steps}",
                                f"must be 1 to {MAX_BISECTION_STEPS} (each halves the tolerance; 7 gives 3 mm)")
    _at_least_one(args.workers, "--workers")
    cores = os.cpu_count() or 1
    if args.workers is not None and args.workers > cores and args.scheduler is None:  # it ran 2, said in the summary only
        print(f"kitsuke: note: --workers {args.workers}: this machine has {cores} cores; {cores} sweep workers run "
              "(one a core at most)", file=sys.stderr)
    if args.scheduler is not None and not re.fullmatch(
            r"(tcp|tls|ws|wss|inproc|ucx)://\S+|[^\s/:\[\]]+:\d+|\[[0-9a-fA-F:.]+\]:\d+", args.scheduler):
        raise KitsukeInputError(f"--scheduler {args.scheduler}",
                                "must be a Dask address such as tcp://host:8786 or host:8786")
    if args.catalog and args.garment:  # the catalogue's garments are its files: --garment was left unused
        raise KitsukeInputError(f"--garment {args.garment}", "not with --catalog, whose garments are its TOML files")
    if args.catalog:
        folder = Path(args.catalog)
        if not folder.is_dir():
            raise KitsukeInputError(str(folder), "is a file, not a catalogue folder (--catalog takes a folder of "
                                    "garment TOML files)" if folder.exists() else "no such catalogue folder")
        files = sorted(folder.glob("*.toml"))
        if not files:
            raise KitsukeInputError(str(folder), "no garment *.toml files in this catalogue folder")
        jobs = [Job(str(f), b) for f in files for b in bodies]
    else:
        jobs = [Job(args.garment or "komon", b) for b in bodies]
    mesh = (("skirt_rows", 16), ("skirt_cols", 36), ("sleeve_cols", 5), ("sleeve_drop_rows", 5)) if args.coarse else ()
    settings = SweepSettings(bisection_steps=args.bisection_steps, mesh=mesh)
    out = Path(args.output)
    many = bool(args.catalog) or len(jobs) > 1  # a folder of profiles, as check_outputs checked it
    if many and out.suffix.lower() == ".json":
        what = "a --catalog run writes a folder of profiles" if args.catalog else f"{len(jobs)} profiles go into a folder"
        raise KitsukeInputError(f"-o {args.output}", f"{what}; give a folder name")
    if not many and out.suffix.lower() != ".json":
        raise KitsukeInputError(f"-o {args.output}", "a profile is written as .json; name it so")
    folder = out if many else out.parent
    pictures = ("regions.png", "reach.png") + (() if args.no_limit_pictures else ("limits.png",))

    def outputs(name: str) -> tuple[Path, Path]:  # a profile's file and its pictures' folder
        target = out / f"{name}.json" if many else out
        if args.report:
            return target, Path(args.report) / name if many else Path(args.report)
        return target, target.parent / f"{target.stem}_report"

    for job in jobs:  # every file the run will write, checked before the sweeps
        target, report = outputs(job.name)
        for path in (target, *(report / f for f in pictures)):
            check_output(path)
    lines = []
    with contextlib.ExitStack() as stack:  # every profile and picture of the run, moved in at the end
        # staged before the sweeps: a folder that takes no file (as root, /proc) fails now, not after them
        read = _files_read(args)
        # an earlier run's limits.png goes where this one writes none (--no-limit-pictures): it stood
        # beside this run's regions as if of the same profile
        old = [outputs(job.name)[1] / f for job in jobs for f in ("regions.png", "reach.png", "limits.png")]
        within = Path(args.report) if args.report else folder
        replaces = tuple(glob.escape(str(p.relative_to(within))) for p in old)
        stage = stack.enter_context(staged_folder(folder, replaces=() if args.report else replaces, protect=read))
        report_stage = (stack.enter_context(staged_folder(args.report, replaces=replaces, protect=read))
                        if args.report else None)
        results = acquire_many(jobs, step_deg=args.step_deg, settings=settings, workers=args.workers,
                               scheduler=args.scheduler, progress=True)
        for acq in results:
            name = acq.profile.name
            target, report = outputs(name)
            profile_from_json(acq.profile.to_json(), str(target))  # what the corrector will read, checked first
            write_json_atomic(stage / target.relative_to(folder), acq.profile.to_json(), indent=1)
            staged = (report_stage / report.relative_to(args.report) if report_stage is not None
                      else stage / report.relative_to(folder))
            plot_regions(acq, staged / "regions.png")
            plot_reach(acq.profile, acq.job.body, staged / "reach.png")
            if not args.no_limit_pictures:
                plot_limits(acq, staged / "limits.png", settings=settings)
            e = {lv: acq.profile.level(lv).E_m for lv in ("knee", "ankle")}
            lines.append(f"{name}: knees E {min(e['knee']) * 100:.1f}-{max(e['knee']) * 100:.1f} cm, "
                         f"ankles E {min(e['ankle']) * 100:.1f}-{max(e['ankle']) * 100:.1f} cm; wrote {target}, {report}/")
    batch = results[0].profile.provenance
    print("\n".join(lines))
    print(f"{len(results)} profile{'s' if len(results) > 1 else ''} in {batch['time_s']} s of sweeps ({batch['executor']})")
    return 0


def _tryon_options(args):
    """The try-on's options from ``image``'s, ``video``'s or ``live``'s flags."""
    from kitsuke.live.app import TryOnOptions

    return TryOnOptions(garment=args.garment, pattern=args.pattern, body=args.body,
                        compare=getattr(args, "compare", False), mirror=args.mirror,
                        fov_y_deg=args.fov_deg, debug=args.debug, erase_raw=not args.no_erase,
                        profile=args.profile, tailor=args.tailor)


def _note_tryon_profile(args) -> None:
    """Say, as ``render`` does, when the try-on's profile was acquired for another garment or body
    than the one dressed: after the work for ``image`` and ``video`` (a garment too small for the
    body was refused in two lines, this note first), before it for ``live``."""
    from kitsuke.cloth.garment import load_garment

    _note_profile_garment(_profile(args), load_garment(args.garment), args.body)


def cmd_image(args: argparse.Namespace) -> int:
    """``kitsuke image``: one photograph dressed; exit status."""
    from kitsuke.live.app import dress_image

    frame = dress_image(args.input, args.output, _tryon_options(args))
    _note_tryon_profile(args)
    left, right = (100 * x for x in frame.legs_outside_m)
    raw = ""
    if args.compare:  # the panel beside it, measured the same way
        raw_left, raw_right = (100 * x for x in frame.uncorrected_legs_outside_m)
        raw = f"; uncorrected: left {raw_left:.1f} cm, right {raw_right:.1f} cm"
    print(f"{args.input}: dressed ({'corrected' if frame.needed else 'no correction needed'}; "
          f"legs outside the kimono: left {left:.1f} cm, right {right:.1f} cm{raw}); wrote {args.output}")
    return 0


def cmd_video(args: argparse.Namespace) -> int:
    """``kitsuke video``: a video file dressed frame by frame, to MP4; exit status."""
    from kitsuke.live.app import dress_video, not_dressed

    stats = dress_video(args.input, args.output, _tryon_options(args), partial=args.partial)
    _note_tryon_profile(args)
    s = stats.summary()
    undressed = stats.frames_out - stats.statuses.get("dressed", 0)
    print(f"{args.input}: {_frames(stats.frames_out)} at {s['fps']:.1f} fps "
          f"(latency median {_ms(s['latency_ms_median'])})"
          + (f", {undressed} not dressed ({not_dressed(stats.statuses)})" if undressed else "")
          + f"; wrote {args.output}")
    if stats.stop_reason != "source ended":
        print(f"kitsuke: {args.input}: {stats.stop_reason}", file=sys.stderr)
    _note_cropped(args.input, args.output, 2 if args.compare else 1)
    return 0


def _note_cropped(source: str, video: str, panels: int) -> None:
    """Say when an odd-sized source was written a pixel smaller (H.264 yuv420p needs even sides)."""
    from kitsuke.sink.video import probe_video
    from kitsuke.source.frames import VideoFileSource

    with VideoFileSource(source, count=False) as src:
        w, h = src.size_px
    out = probe_video(video)
    if (out.width_px // panels, out.height_px) != (w, h):
        print(f"kitsuke: note: {source}: {w}x{h} written as {out.width_px // panels}x{out.height_px}"
              f"{' panels' if panels > 1 else ''} (H.264 needs even sides: an odd last column or row is left out)",
              file=sys.stderr)


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f} ms"


def cmd_live(args: argparse.Namespace) -> int:
    """``kitsuke live``: the mirror, from a camera (or a file played as one); exit status."""
    from kitsuke.live.app import photo_not_video, run_live

    if re.fullmatch(r"-[0-9]+", str(args.camera)):
        raise KitsukeInputError(f"--camera {args.camera}", "a camera index is 0 or more")
    camera = int(args.camera) if re.fullmatch(r"[0-9]+", str(args.camera)) else args.camera
    photo = photo_not_video(camera) if isinstance(camera, str) and _is_file(camera) else None
    if photo is not None:  # a photo played as a camera: one frame, calibrating
        raise KitsukeInputError(f"--camera {camera}", photo)
    _at_least_one(args.max_frames, "--max-frames")
    _note_tryon_profile(args)
    stats = run_live(camera, _tryon_options(args), fullscreen=args.fullscreen, show_stats=args.stats,
                     record=args.record, max_frames=args.max_frames)
    s = stats.summary()
    reason = stats.stop_reason
    if reason == "stopped" and args.max_frames is not None and stats.frames_out >= args.max_frames:
        reason = f"stopped at --max-frames {args.max_frames}"
    print(f"kitsuke live: {_frames(stats.frames_out)}, {s['fps']:.1f} fps, {stats.dropped} dropped, "
          f"{stats.skipped_at_source} skipped by the source for being late, "
          f"latency median {_ms(s['latency_ms_median'])}; {reason}")
    if stats.frames_out and not stats.statuses.get("dressed"):  # a garment too small for the person said so
        # on the picture only, cut at its edge, and the run ended 0 with nothing said
        from kitsuke.live.app import not_dressed

        print(f"kitsuke: live: no frame was dressed ({not_dressed(stats.statuses)})", file=sys.stderr)
    return 0


class OneLineParser(argparse.ArgumentParser):
    """argparse's parser, its usage errors one line on stderr (exit 2) instead of the usage block
    and the message: ``kitsuke correct: argument --method: invalid choice: 'foo' (...)``."""

    def error(self, message: str) -> NoReturn:
        """Exit 2 with ``message`` on one line of stderr (argparse calls this on a usage error)."""
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``kitsuke`` argument parser: one sub-command per job, each bound to its ``cmd_*``."""
    from kitsuke import __version__
    from kitsuke.correction.baselines import METHODS

    p = OneLineParser(prog="kitsuke", description="Kimono virtual try-on: posture correction.")
    p.add_argument("--version", action="version", version=f"kitsuke {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    method_help = ("paper: the paper's §3.2 with kitsuke's refinements and each leg's reach; paper-no-reach: "
                   "without the reach; paper-literal: the text as written; per-frame: into K of the same frame; "
                   "clamp: hip flexion and abduction clamped, as games do; none: left as it is")
    profile_help = "constraint profile: a JSON file, or a shipped one by name (komon-S, komon-L, furisode-M, ...; default: komon-M)"
    dressed_profile_help = ("constraint profile: a JSON file, or a shipped one by name (default: the one shipped for the "
                            "garment and body dressed, such as furisode-M or komon-L, where there is one, else komon-M)")
    body_help = "body size the kimono is dressed on"
    clip_body_help = ("body size the kimono is dressed on, scaled to the clip's own leg length: S, M and L are "
                      "proportioned alike, so on a clip they differ little (the profile shipped for it is used)")

    def clip_args(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("input", help="BVH file")
        sp.add_argument("--units", help="force units: m dm cm mm in cmu ft (default: from the leg length)")
        sp.add_argument("--map", help="joint map: role=Joint,... or a JSON file {role: joint}")

    sp = sub.add_parser("inspect", help="frames, frame rate, units found, joint mapping")
    clip_args(sp)
    sp.set_defaults(func=cmd_inspect)

    sp = sub.add_parser("correct", help="correct a BVH clip into the kimono's region")
    clip_args(sp)
    sp.add_argument("-o", "--output", required=True, help="corrected BVH")
    sp.add_argument("--profile", help=profile_help)
    sp.add_argument("--report", help="write figures of merit as JSON")
    sp.add_argument("--plot", help="write floor.png, heights.png and steps.png into this folder")
    sp.add_argument("--method", default="paper", choices=METHODS, help=method_help)
    sp.add_argument("--positions", default="as-read", choices=("as-read", "full"),
                    help="position channels as the source wrote them (Character Creator's roots: a displacement "
                         "from OFFSET), or as full translations, the way Blender and most tools read them")
    sp.set_defaults(func=cmd_correct)

    sp = sub.add_parser("compare", help="all methods side by side in one table")
    clip_args(sp)
    sp.add_argument("--profile", help=profile_help)
    sp.add_argument("--report", help="write every method's figures of merit as JSON")
    sp.add_argument("--plot", help="write floor.png, heights.png and steps.png (raw, paper and clamp; six paths "
                    "in one panel hide each other) into this folder")
    sp.set_defaults(func=cmd_compare)

    sp = sub.add_parser("simulate", help="dress a clip in the kimono; vertices per frame, meshes, preview")
    clip_args(sp)
    sp.add_argument("-o", "--output", required=True, help="output folder")
    sp.add_argument("--garment", default="komon", help="komon, furisode, yukata or a garment TOML file")
    sp.add_argument("--body", default="M", choices=("S", "M", "L"), help=clip_body_help)
    sp.add_argument("--tailor", action="store_true", help=TAILOR_HELP)
    sp.add_argument("--method", default="paper", choices=METHODS, help="correction before dressing (none: raw)")
    sp.add_argument("--profile", help=dressed_profile_help)
    sp.add_argument("--max-frames", type=int, help="simulate only the first N frames (at 30 fps)")
    sp.add_argument("--mesh-frames", help="frames (30 fps indices) to write as meshes, e.g. 0,30,60")
    sp.add_argument("--mesh-format", default="obj", choices=("obj", "glb", "ply"), help="mesh file format (trimesh)")
    sp.add_argument("--preview-frames", help="frames (30 fps indices) for preview.png, e.g. 218,220,222 (default: four spread over the clip)")
    sp.set_defaults(func=cmd_simulate)

    sp = sub.add_parser("render", help="the dressed clip as MP4: kimono simulated on the (corrected) body")
    clip_args(sp)
    sp.add_argument("-o", "--output", required=True, help="MP4 file")
    sp.add_argument("--compare", action="store_true", help="uncorrected beside corrected")
    sp.add_argument("--method", default="paper", choices=METHODS, help="correction before dressing (none: raw)")
    sp.add_argument("--profile", help=dressed_profile_help)
    sp.add_argument("--garment", default="komon", help="komon, furisode, yukata or a garment TOML file")
    sp.add_argument("--body", default="M", choices=("S", "M", "L"), help=clip_body_help)
    sp.add_argument("--tailor", action="store_true", help=TAILOR_HELP)
    sp.add_argument("--pattern", help="asanoha, seigaiha, ichimatsu, yagasuri, plain, or an image file")
    sp.add_argument("--view", default="front", help="front, side, orbit, or several: front,side")
    sp.add_argument("--size", default="480x640", help="each panel, WIDTHxHEIGHT (default 480x640)")
    sp.add_argument("--feedback", default="ghost", choices=("ghost", "tint", "none"),
                    help="show the restriction: the raw leg as a ghost, a tint, or nothing")
    sp.add_argument("--debug", action="store_true", help="draw K and E(θ) at knee and ankle level on the floor")
    sp.add_argument("--skeleton", action="store_true", help="draw the body's keypoints and bones over the picture")
    sp.add_argument("--max-frames", type=int, help="render only the first N frames (at 30 fps)")
    sp.set_defaults(func=cmd_render)

    sp = sub.add_parser("acquire", help="measure E and K from the cloth simulation (offline)")
    sp.add_argument("--garment", help="komon (default), furisode, yukata or a garment TOML file; not with --catalog")
    sp.add_argument("--body", default="M", help="body preset(s): S, M, L, or a list such as S,M,L")
    sp.add_argument("--catalog", help="a folder of garment TOML files: one profile per garment and body")
    sp.add_argument("-o", "--output", required=True, help="profile JSON (a folder with --catalog or several bodies)")
    sp.add_argument("--report", help="folder for the report pictures (one subfolder per profile when several; default: PROFILE_report/ beside the profile, or NAME_report/ beside each in a folder of profiles)")
    sp.add_argument("--step-deg", type=float, default=5.0, help="θ step over [0°, 180°)")
    sp.add_argument("--bisection-steps", type=int, default=7, help="halvings of each search interval")
    sp.add_argument("--workers", type=int, help="local processes (default and at most: one a core)")
    sp.add_argument("--scheduler", help="Dask distributed scheduler address (tcp://host:8786)")
    sp.add_argument("--coarse", action="store_true", help="a coarse mesh (quick checks, tests)")
    sp.add_argument("--no-limit-pictures", action="store_true", help="skip re-simulating the limit poses for pictures")
    sp.set_defaults(func=cmd_acquire)

    sp = sub.add_parser("demo", help="the paper's experiment: two generated motions, all methods")
    sp.add_argument("-o", "--output", default="out/demo", help="folder; the video goes beside it (out/demo.mp4)")
    sp.add_argument("--profile", help=dressed_profile_help)
    sp.add_argument("--garment", default="komon", help="komon, furisode, yukata or a garment TOML file")
    sp.add_argument("--no-video", action="store_true", help="the correction and its figures only")
    sp.add_argument("--photos", help="also dress every photo (PNG, JPEG) in this folder: OUTPUT/tryon/")
    sp.set_defaults(func=cmd_demo)

    def tryon_args(sp: argparse.ArgumentParser, mirror: bool) -> None:
        sp.add_argument("--garment", default="komon", help="komon, furisode, yukata or a garment TOML file")
        sp.add_argument("--pattern", help="asanoha, seigaiha, ichimatsu, yagasuri, plain, or an image file")
        sp.add_argument("--body", default="M", choices=("S", "M", "L"), help=body_help)
        sp.add_argument("--profile", help=dressed_profile_help)
        sp.add_argument("--fov-deg", type=float, default=55.0, help="the camera's vertical field of view, degrees (default 55)")
        sp.add_argument("--debug", action="store_true", help="draw the raw (red) and corrected (green) skeletons")
        sp.add_argument("--no-erase", action="store_true", help="keep the raw legs the correction moved")
        sp.add_argument("--compare", action="store_true", help="uncorrected beside corrected")
        sp.add_argument("--tailor", action="store_true", help=TRYON_TAILOR_HELP)
        if mirror:
            sp.add_argument("--no-mirror", dest="mirror", action="store_false", help="show the camera's view unflipped")
        else:
            sp.add_argument("--mirror", action="store_true", help="flip left-right, as a mirror")

    sp = sub.add_parser("image", help="dress the person in a photo (PNG or JPEG out)")
    sp.add_argument("input", help="JPEG or PNG")
    sp.add_argument("-o", "--output", required=True, help="the picture: .png or .jpg")
    tryon_args(sp, mirror=False)
    sp.set_defaults(func=cmd_image)

    sp = sub.add_parser("video", help="dress the person in a video file (MP4 out, every frame)")
    sp.add_argument("input", help="a video file ffmpeg reads")
    sp.add_argument("-o", "--output", required=True, help="MP4 file")
    sp.add_argument("--partial", action="store_true",
                    help="a video that ends early (truncated): write the frames before it (default: refuse, write nothing)")
    tryon_args(sp, mirror=False)
    sp.set_defaults(func=cmd_video)

    sp = sub.add_parser("live", help="the mirror: camera in, dressed and corrected, in a window")
    sp.add_argument("--camera", default="0", help="camera index, or a video file (played at its own rate) / URL standing in for one")
    sp.add_argument("--fullscreen", action="store_true", help="fill the screen with the mirror")
    sp.add_argument("--stats", action="store_true", help="show frames per second and latency (key f)")
    sp.add_argument("--record", help="also write what the window shows to this MP4")
    sp.add_argument("--max-frames", type=int, help="stop after N frames")
    tryon_args(sp, mirror=True)
    sp.set_defaults(func=cmd_live)
    return p


#: Per command, its output arguments: (attribute, a folder?, the suffixes a file may have: what is
#: written in it, as an MP4 named .avi misleads players). Checked before any work.
OUTPUTS = {
    "correct": (("output", False, (".bvh",)), ("report", False, (".json",)), ("plot", True, ())),
    "compare": (("report", False, (".json",)), ("plot", True, ())),
    "demo": (("output", True, ()),),
    "simulate": (("output", True, ()),),
    "render": (("output", False, (".mp4",)),),
    "acquire": (("report", True, ()),),  # -o: a file, or a folder for several profiles (below)
    "image": (("output", False, IMAGE_SUFFIXES),),
    "video": (("output", False, (".mp4",)),),
    "live": (("record", False, (".mp4",)),),
}


#: Options that name a file the command reads (where given as one): no output may be written over it.
_FILE_INPUTS = ("profile", "map", "garment", "pattern")


def _a_preset(flag: str, value: str | os.PathLike) -> bool:
    """Whether ``value`` of ``flag`` is read as a preset by its name, not as the file of that name
    (``--garment komon`` beside a file called komon; a --profile's file wins over a shipped name)."""
    from kitsuke.cloth.garment import PATTERNS, PRESETS

    return str(value) in {"--garment": PRESETS, "--pattern": PATTERNS}.get(flag, ())


def _files_read(args: argparse.Namespace) -> dict[Path, str]:
    """The files the command reads by name (its input, --profile, --map, --garment, --pattern):
    real path -> what it is ("the input", "--profile"), for the outputs to keep off."""
    source = args.camera if args.command == "live" else getattr(args, "input", None)  # a file played as the camera
    inputs = {"the input": source, **{f"--{a}": getattr(args, a, None) for a in _FILE_INPUTS}}
    return {Path(v).resolve(): what for what, v in inputs.items()
            if isinstance(v, str | os.PathLike) and _is_file(v) and not _a_preset(what, v)}


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse an output that cannot be written (a device, a folder for a file, a file in the
    way, no permission) before the command reads or computes anything.

    Raises
    ------
    KitsukeInputError
        Naming the output and what is wrong with it.
    """
    from kitsuke.sink.atomic import check_output

    read = _files_read(args)
    given: dict[Path, tuple[str, bool]] = {}  # each output's real path: its flag, and whether a folder
    outputs, several = list(OUTPUTS.get(args.command, ())), False
    if args.command == "acquire":  # -o: a file, or a folder for several profiles
        several = bool(args.catalog) or len([b for b in args.body.split(",") if b.strip()]) > 1
        outputs.insert(0, ("output", several, ()))
    for attr, folder, want in outputs:
        value = getattr(args, attr, None)
        if value is not None:
            flag = "-o" if attr == "output" else f"--{attr}"
            if not folder and str(value).endswith(("/", os.sep)):  # written as a file all the same
                raise KitsukeInputError(str(value), f"ends in '/', but {flag} is a file; give its name without it")
            real = Path(os.path.realpath(value))  # not Path.resolve: a symlink loop raises there
            for other, (other_flag, other_folder) in given.items():
                if real == other:  # the run would write one over the other, or a file where its folder goes
                    raise KitsukeInputError(str(value), f"is given as both {other_flag} and {flag}; give each its "
                                                        "own name")
                if (real.is_relative_to(other) and not other_folder) or (other.is_relative_to(real) and not folder):
                    # a file that would have to be a folder for the other output
                    raise KitsukeInputError(str(value), f"{flag} and {other_flag} are one inside the other; give "
                                                        "each its own place")
            given[real] = (flag, folder)
            check_output(value, folder=folder)
            what = read.get(Path(value).resolve()) if Path(value).exists() else None
            if what == "the input":
                raise KitsukeInputError(str(value), "is the input itself; give the output another name")
            if what is not None:  # a profile, joint map or pattern was replaced by the output, exit 0
                raise KitsukeInputError(str(value), f"is the file given as {what}; give the output another name")
            if want and Path(value).suffix.lower() not in want:
                raise KitsukeInputError(str(value), f"this output is written as {' or '.join(want)}; name it so")
    if args.command == "demo":
        if Path(args.output).name in ("", ".", ".."):
            raise KitsukeInputError(f"-o {args.output}", "give the demo a folder name (its video goes beside it, NAME.mp4)")
        if not args.no_video:
            if Path(args.output).suffix.lower() == ".mp4":  # the folder and its video would be one path
                raise KitsukeInputError(f"-o {args.output}", "give the demo a folder name, not NAME.mp4 "
                                        "(its video goes beside the folder, as NAME.mp4)")
            check_output(Path(args.output).with_suffix(".mp4"))
    if args.command == "acquire" and not several and not args.report:  # the pictures' default folder
        target = Path(args.output)
        check_output(target.parent / f"{target.stem}_report", folder=True)


def _at_least_one(value: int | None, flag: str) -> None:
    """Refuse a count option given as 0 or less (None: not given), in one line naming it."""
    if value is not None and value < 1:
        raise KitsukeInputError(f"{flag} {value}", "must be at least 1")


def _terminated(code: int) -> int:
    """The exit status for a run ended by a signal's ``SystemExit(code)``; SIGTERM says so as Ctrl-C does."""
    if code == EXIT_TERMINATED:
        print("kitsuke: terminated; nothing half-written was kept", file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    """Run ``kitsuke`` with ``argv`` (default: the process's); exit status, 2 for bad input, one line on stderr."""
    from kitsuke.signals import exceptions_on_signals

    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # named by the sub-command they came after, as its other errors are
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        sub.choices[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        with exceptions_on_signals():  # SIGTERM unwinds like an error: temporary files are removed
            check_outputs(args)
            return int(args.func(args) or 0)
    except KitsukeInputError as exc:
        print(f"kitsuke: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        print("kitsuke: interrupted; nothing half-written was kept", file=sys.stderr)
        return 130
    except SystemError as exc:  # a signal's exception raised inside a compiled call (numba) comes wrapped
        cause = exc.__cause__ or exc.__context__
        if isinstance(cause, KeyboardInterrupt):
            print("kitsuke: interrupted; nothing half-written was kept", file=sys.stderr)
            return 130
        if isinstance(cause, SystemExit) and isinstance(cause.code, int):
            return _terminated(cause.code)
        raise
    except SystemExit as exc:  # SIGTERM (signals.py: 143); any other exit passes on
        if exc.code == EXIT_TERMINATED:
            return _terminated(exc.code)
        raise
    except OSError as exc:  # reading or writing a file the checks above could not foresee
        where = exc.filename or _outputs_named(args, exc)
        print(f"kitsuke: {f'{where}: ' if where else ''}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _outputs_named(args: argparse.Namespace, exc: OSError) -> str:
    """The command's outputs, for a write that failed without naming its file (a full disk
    while an encoder flushes its buffers); empty for any other error."""
    if exc.errno not in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
        return ""
    named = [str(getattr(args, attr)) for attr, _, _ in OUTPUTS.get(args.command, ()) if getattr(args, attr, None)]
    return ", ".join(named)
