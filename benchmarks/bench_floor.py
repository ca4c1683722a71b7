"""How far the corrected feet would go under the raw clip's own floor, and the lift that keeps them up.

The corrector swings thighs and shanks about their pivots, keeping the
pelvis where it is. A wide, low stance (the kicks' fighting stance, the
Character Creator clips) brought inside K then straightens the knees under
a low pelvis, and the ankles end below the floor the raw ankles stood on
(``correction.ground.stood_floor_m``). For each motion,
corrected by ``paper``: the frames more than 1 cm under it and the deepest,
from the corrector alone; the lift that the clip outputs (BVH, cloth,
renders) are raised by; and, after it, the frames under the floor and the
frames outside K (the lift moves nothing across the floor, so K holds);
the raised pelvis's largest step against the raw pelvis's, with the lift's
rate limit and with the need alone; how far above their floor the feet are
while the lift rises ahead of a frame that needs it.
A second table, the toes (``foot_turn_rotvec_rad``): after the lift, the frames
with a toe more than 1 cm under the floor the raw toes stood on and the
deepest; the frames a foot is turned toe up, the largest turn, and after it
the frames under; the largest frame-to-frame turn of a foot (ankle to toe),
turned, lifted alone and raw, degrees a second, and the most the turn makes it turn
faster than the lifted foot on the same frame; the toe's largest step, turned and lifted
alone, against the raw toe's.
Prints two tables, writes JSON.

    .venv/bin/python -m benchmarks.bench_floor --out out/bench
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

if not __package__:  # run as a file: the repository root, for the shared `benchmarks`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import output_folder, write_json
from benchmarks.bench_cloth import motions
from kitsuke.core.lower_body import ANKLE, PELVIS, TOE, lower_body_from_motion
from kitsuke.correction.floor import ankle_floor_m, floor_fix, floor_lift_m, lower_ankle_y_m, raised
from kitsuke.correction.foot_turn import toe_floor_m
from kitsuke.correction.metrics import VIOLATION_TOL_M, outside_m
from kitsuke.correction.paper import PaperCorrector
from kitsuke.correction.profile import load_profile


def _pelvis_step(pelvis_m: np.ndarray, lift_m: np.ndarray) -> float:
    """The largest one-frame move of the (F, 3) pelvis raised by the (F,) lift, metres."""
    raised = pelvis_m + lift_m[:, None] * np.array([0.0, 1.0, 0.0])
    return float(np.linalg.norm(np.diff(raised, axis=0), axis=1).max())


def _foot_turns_deg_per_s(positions_m: np.ndarray, side: str, frame_time_s: float) -> np.ndarray:
    """(F - 1,) each frame-to-frame turn of one (F, 11, 3) side's ankle-to-toe line, degrees a second."""
    v = positions_m[:, TOE[side]] - positions_m[:, ANKLE[side]]
    u = v / np.linalg.norm(v, axis=1, keepdims=True)
    cos = np.clip(np.einsum("ij,ij->i", u[1:], u[:-1]), -1.0, 1.0)
    return np.degrees(np.arccos(cos)) / frame_time_s


def _foot_turn_deg_per_s(positions_m: np.ndarray, side: str, frame_time_s: float) -> float:
    """The largest frame-to-frame turn of one (F, 11, 3) side's ankle-to-toe line, degrees a second."""
    return float(_foot_turns_deg_per_s(positions_m, side, frame_time_s).max(initial=0.0))


def _toe_row(lower, corrected: np.ndarray) -> dict | None:
    """The toes' figures of one corrected clip (None where the source has no toes)."""
    sides = [s for s in "lr" if lower.present[TOE[s]]]
    if not sides:
        return None
    toes = [TOE[s] for s in sides]
    floor_m = toe_floor_m(lower.positions_m, lower.present, lower.frame_time_s)
    fix = floor_fix(lower, corrected)
    lifted = raised(corrected, fix.lift_m)
    turned = fix.apply(corrected)
    under_m = floor_m - lifted[:, toes, 1].min(axis=1)
    after_m = floor_m - turned[:, toes, 1].min(axis=1)

    def step(p):
        return max(float(np.linalg.norm(np.diff(p[:, t], axis=0), axis=1).max()) for t in toes)

    raw_step = step(lower.positions_m)
    dt = lower.frame_time_s
    return {"frames_toe_over_1cm_below_after_lift": int((under_m > 0.01).sum()),
            "deepest_toe_below_m": round(float(max(0.0, under_m.max())), 4),
            "turned_frames": int(fix.turned.any(axis=1).sum()), "largest_turn_deg": round(fix.largest_turn_deg, 1),
            "frames_toe_below_after_turn": int((after_m > 1e-6).sum()),
            "foot_turn_deg_per_s": round(max(_foot_turn_deg_per_s(turned, s, dt) for s in sides), 0),
            "foot_turn_deg_per_s_lifted_alone": round(max(_foot_turn_deg_per_s(lifted, s, dt) for s in sides), 0),
            "raw_foot_turn_deg_per_s": round(max(_foot_turn_deg_per_s(lower.positions_m, s, dt) for s in sides), 0),
            "foot_turn_beyond_lifted_deg_per_s": round(max(float(
                (_foot_turns_deg_per_s(turned, s, dt) - _foot_turns_deg_per_s(lifted, s, dt)).max(initial=0.0))
                for s in sides), 0),
            "toe_step_ratio": round(step(turned) / raw_step, 2),
            "toe_step_ratio_lifted_alone": round(step(lifted) / raw_step, 2)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench_floor", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench", help="folder for floor.json (default out/bench, from where it runs)")
    args = ap.parse_args(argv)
    out = output_folder(ap.prog, args.out, "floor.json") / "floor.json"
    profile = load_profile()
    rows, toe_rows = [], []
    print("| motion | corrector alone: frames > 1 cm under the floor | deepest cm | lifted frames | "
          "lift max / median cm | after the lift: frames under | frames outside K | pelvis's largest step, "
          "lifted / raw (need alone) | feet above their floor while the lift rises, cm |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, motion, mapping in motions():
        lower = lower_body_from_motion(motion, mapping)
        corrected = PaperCorrector(profile).correct(lower).positions_m
        floor_m = ankle_floor_m(lower.positions_m, lower.frame_time_s)
        below_m = floor_m - lower_ankle_y_m(corrected)
        lift_m = floor_lift_m(lower.positions_m, corrected, lower.frame_time_s)
        need_m = floor_lift_m(lower.positions_m, corrected, lower.frame_time_s, rate_share=None)
        lifted = raised(corrected, lift_m)
        raw_pelvis = lower.positions_m[:, PELVIS]
        raw_step = _pelvis_step(raw_pelvis, np.zeros(len(lift_m)))
        after_m = floor_m - lower_ankle_y_m(lifted)
        on = lift_m > 0
        row = {"motion": name, "frames": len(lift_m),
               "frames_over_1cm_below": int((below_m > 0.01).sum()), "deepest_below_m": round(float(max(0.0, below_m.max())), 4),
               "lifted_frames": int(on.sum()), "lift_max_m": round(float(lift_m.max()), 4),
               "lift_median_m": round(float(np.median(lift_m[on])) if on.any() else 0.0, 4),
               "frames_below_after_lift": int((after_m > 1e-9).sum()),
               "frames_outside_K_after_lift": int((outside_m(lifted, profile) > VIOLATION_TOL_M).sum()),
               "pelvis_step_ratio": round(_pelvis_step(raw_pelvis, lift_m) / raw_step, 3) if raw_step > 0 else 1.0,
               "pelvis_step_ratio_need_alone": round(_pelvis_step(raw_pelvis, need_m) / raw_step, 3) if raw_step > 0 else 1.0,
               "float_above_need_max_m": round(float((lift_m - need_m).max()), 4)}
        rows.append(row)
        toes = _toe_row(lower, corrected)
        if toes is not None:
            toe_rows.append({"motion": name, "frames": len(lift_m), **toes})
            row["toes"] = toes
        print(f"| {name} | {row['frames_over_1cm_below']}/{row['frames']} | {row['deepest_below_m'] * 100:.1f} | "
              f"{row['lifted_frames']} | {row['lift_max_m'] * 100:.1f} / {row['lift_median_m'] * 100:.1f} | "
              f"{row['frames_below_after_lift']} | {row['frames_outside_K_after_lift']} | "
              f"{row['pelvis_step_ratio']:.2f} ({row['pelvis_step_ratio_need_alone']:.2f}) | "
              f"{row['float_above_need_max_m'] * 100:.1f} |")
    print("\n| motion | after the lift: frames with a toe > 1 cm under the raw toes' floor | deepest cm | "
          "turned frames | largest turn deg | after the turn: frames under | foot's fastest turn, turned (lifted alone) / raw deg/s | "
          "the turn's most beyond the lifted foot's, deg/s | toe's largest step / raw's, turned (lifted alone) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for t in toe_rows:
        print(f"| {t['motion']} | {t['frames_toe_over_1cm_below_after_lift']}/{t['frames']} | "
              f"{t['deepest_toe_below_m'] * 100:.1f} | {t['turned_frames']} | {t['largest_turn_deg']:.0f} | "
              f"{t['frames_toe_below_after_turn']} | {t['foot_turn_deg_per_s']:,.0f} ({t['foot_turn_deg_per_s_lifted_alone']:,.0f}) / "
              f"{t['raw_foot_turn_deg_per_s']:,.0f} | {t['foot_turn_beyond_lifted_deg_per_s']:,.0f} | "
              f"{t['toe_step_ratio']:.2f} ({t['toe_step_ratio_lifted_alone']:.2f}) |")
    write_json(ap.prog, out, {"rows": rows})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
