"""Figures of what a correction did, written as PNG (matplotlib's Figure, drawn by Agg; no pyplot)."""

from __future__ import annotations

import io
import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from matplotlib import font_manager, rc_context
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from kitsuke.core.lower_body import ANKLE, KNEE, PELVIS, TOE, LowerBody, heading_frames
from kitsuke.correction.floor import FloorFix, ankle_floor_m
from kitsuke.correction.foot_turn import toe_floor_m
from kitsuke.correction.metrics import TRACKED, largest_steps_m, local_budget_m, local_step_ratio
from kitsuke.correction.profile import ConstraintProfile
from kitsuke.correction.result import CorrectionResult
from kitsuke.sink.atomic import write_bytes_atomic

_LEVELS = (("knee", KNEE), ("ankle", ANKLE))
COLOURS = {"paper": "tab:red", "paper-literal": "tab:orange", "per-frame": "tab:green", "clamp": "tab:purple"}
# The paper's method is drawn last, widest, solid; each baseline in a line style of its own, so
# that one lying on the paper's path (clamp often does) does not hide it.
DASHES = {"paper-literal": (0, (6, 2)), "per-frame": (0, (2, 1.5)), "clamp": (0, (6, 2, 1.5, 2)),
          "paper-no-reach": (0, (3, 2))}


def _one_frame_marks(n_frames: int) -> dict:
    """Line keywords that draw a one-frame clip's single point, which a line alone leaves out
    (its heights and trajectories were empty axes)."""
    return {"marker": "o", "ms": 5} if n_frames == 1 else {}


def _method_style(method: str) -> dict:
    """Matplotlib line keywords for a method's corrected path."""
    if method == "paper":
        return {"color": COLOURS["paper"], "lw": 2.0, "ls": "-", "zorder": 4}
    return {"color": COLOURS.get(method, "tab:blue"), "lw": 1.2, "ls": DASHES.get(method, "-"), "zorder": 3}


def _paper_last(results: list[CorrectionResult]) -> list[CorrectionResult]:
    return sorted(results, key=lambda r: r.method == "paper")


def _body(positions_m: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """(F, 3) world vectors -> (F, 2) body-frame (lateral, forward) components."""
    lat, fwd = heading_frames(positions_m)
    return np.stack([np.einsum("fi,fi->f", vec, lat), np.einsum("fi,fi->f", vec, fwd)], axis=1)


# A Japanese font for what DejaVu Sans (matplotlib's own) has no glyph for: a file named in kanji
# in a title. The Makefile installs IPA P Gothic; matplotlib's font cache may predate it.
JP_FONT_FAMILIES = ("IPAPGothic", "IPAGothic", "Noto Sans CJK JP")
JP_FONT_FILES = ("/usr/share/fonts/opentype/ipafont-gothic/ipagp.ttf",)


def font_families() -> list[str]:
    """The families a figure's text is drawn in, in order of preference: DejaVu Sans, then the
    first Japanese one the system has (for the glyphs DejaVu lacks), if any."""
    known = {f.name for f in font_manager.fontManager.ttflist}
    if not known.intersection(JP_FONT_FAMILIES):
        for path in JP_FONT_FILES:
            if os.path.isfile(path):
                font_manager.fontManager.addfont(path)
        known = {f.name for f in font_manager.fontManager.ttflist}
    return ["DejaVu Sans", *[f for f in JP_FONT_FAMILIES if f in known][:1]]


@contextmanager
def new_figure(*args: Any, **kwargs: Any) -> Iterator[tuple[Figure, Any]]:
    """A figure and its axes, as ``pyplot.subplots(*args, **kwargs)`` gives them, but made
    without pyplot: no backend is chosen for the process and no figure is kept open (a
    notebook's inline plots stay as they were). ``figsize`` and ``dpi`` go to the figure.
    Text made, laid out and saved within is in ``font_families()`` (matplotlib's settings are
    as they were after), so a Japanese title is not drawn as empty boxes."""
    with rc_context({"font.family": font_families()}):
        fig = Figure(**{k: kwargs.pop(k) for k in ("figsize", "dpi") if k in kwargs})
        yield fig, fig.subplots(*args, **kwargs)


def suptitle(fig: Figure, text: str) -> None:
    """``fig.suptitle`` taking ``text`` as it is: a file name's ``$`` is not maths markup."""
    fig.suptitle(text, parse_math=False)


LEG_JOINTS = {"l": ("hip_l", "knee_l", "ankle_l", "toe_l"), "r": ("hip_r", "knee_r", "ankle_r", "toe_r")}
LEG_COLOURS = {"l": "#27ae60", "r": "#c0392b"}  # green and red: apart from the cloth's blues


def cloth_panel(ax: Axes, horizontal_m: np.ndarray, height_m: np.ndarray, colour: Any, title: str,
                half_width_m: float, top_m: float, fontsize: float, xlabel: str = "", floor_m: float = 0.0) -> None:
    """One view of a garment's vertices (N,) across and (N,) up, metres: dots, equal axes from
    ``-half_width_m`` to ``half_width_m`` and from just under the floor (at height ``floor_m``)
    to ``top_m`` above it; ``xlabel`` names the horizontal axis (the vertical is Y, m)."""
    ax.scatter(horizontal_m, height_m, s=0.3, c=colour)
    ax.set_aspect("equal")
    ax.set_xlim(-half_width_m, half_width_m)
    ax.set_ylim(floor_m - 0.05, floor_m + top_m)
    ax.set_title(title, fontsize=fontsize)
    ax.tick_params(labelsize=6)
    if xlabel:
        ax.set_xlabel(xlabel, fontsize=6)
    ax.set_ylabel("height (m)", fontsize=6)


def draw_legs(ax: Axes, keypoints_m: np.ndarray, axis: int, centre_m: float, legend: bool = False) -> None:
    """Each leg of one pose (17, 3) drawn hip to toe over a ``cloth_panel``: world ``axis`` (0 X,
    2 Z) across, less ``centre_m``; left green, right red (labelled when ``legend``)."""
    from kitsuke.core.body_pose import KP

    for side, names in LEG_JOINTS.items():
        leg = keypoints_m[[KP[nm] for nm in names]]
        ax.plot(leg[:, axis] - centre_m, leg[:, 1], "-o", color=LEG_COLOURS[side], lw=1.5, ms=2,
                label=f"{'left' if side == 'l' else 'right'} leg" if legend else None)
    if legend:
        ax.legend(fontsize=6, loc="upper left")  # the corner the sleeves leave free; at the right, over the collar


def save_png(fig: Figure, path: str | os.PathLike, dpi: int = 110) -> None:
    """``fig`` as a PNG at ``path``, encoded in memory, written to a temporary name and renamed
    (``write_bytes_atomic``)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    write_bytes_atomic(path, buf.getvalue())


def plot_floor(
    raw: LowerBody,
    results: list[CorrectionResult],
    profile: ConstraintProfile,
    path: str | os.PathLike,
    title: str = "",
) -> None:
    """Floor-plane picture in the body frame (lateral: + toward the wearer's left; forward up).

    Top: the left-minus-right separation of knees and ankles per frame, raw
    and corrected, with the allowed region r <= E(θ) (the limit the figures of merit test).
    Bottom: each joint's trajectory relative to the pelvis, its first frame marked (a joint
    that does not move is that mark alone), with K's rest ellipse for scale. One legend for
    all four, under them (in the panels it covered the raw paths).
    """
    with new_figure(2, 2, figsize=(10, 9.5)) as (fig, axes):
        _draw_floor(fig, axes, raw, results, profile, title)
        save_png(fig, path)


LATERAL_LABEL = "lateral (m, + toward the wearer's left)"


def _draw_floor(fig, axes, raw: LowerBody, results: list[CorrectionResult], profile: ConstraintProfile,
                title: str) -> None:
    theta = np.linspace(0, 2 * np.pi, 361)
    dots = _one_frame_marks(raw.n_frames)
    for col, (level, slots) in enumerate(_LEVELS):
        region = profile.level(level)
        e = region.E(theta)
        ax = axes[0, col]
        ax.fill(e * np.cos(theta), e * np.sin(theta), color="0.92", zorder=0, label="E(θ): allowed")
        ax.plot(e * np.cos(theta), e * np.sin(theta), color="0.3", lw=1)
        for res in [None, *_paper_last(results)]:
            pos = raw.positions_m if res is None else res.positions_m
            sep = _body(pos, pos[:, slots["l"]] - pos[:, slots["r"]])
            if res is None:
                ax.plot(sep[:, 0], sep[:, 1], color="0.55", lw=1, ls="--", label="raw", **dots)
            else:
                ax.plot(sep[:, 0], sep[:, 1], label=res.method, **_method_style(res.method), **dots)
        ax.set_title(f"{level}s: left − right, body frame\n(inside E: allowed)")
        ax.set_xlabel(LATERAL_LABEL)
        ax.set_ylabel("forward (m)")
        ax.set_aspect("equal")
        ax = axes[1, col]
        a, b = region.rest_semi_axes_m
        ax.fill(a * np.cos(theta), b * np.sin(theta), color="0.92", zorder=0, label="K at rest")
        for side in "lr":
            for res in [None, *_paper_last(results)]:
                pos = raw.positions_m if res is None else res.positions_m
                rel = _body(pos, pos[:, slots[side]] - pos[:, PELVIS])
                lab = None if side == "r" else ("raw" if res is None else res.method)
                style = {"color": "0.55", "lw": 1, "ls": "--"} if res is None else _method_style(res.method)
                ax.plot(rel[:, 0], rel[:, 1], label=lab, **style, **dots)
                if res is None:  # where each joint starts: one standing still is this mark alone
                    ax.plot(rel[0, 0], rel[0, 1], "o", color="0.3", ms=4, zorder=5,
                            label="first frame" if side == "l" else None)
        ax.set_title(f"{level} trajectories about the pelvis\n(grey: K at rest, for scale)")
        ax.set_xlabel(LATERAL_LABEL)
        ax.set_ylabel("forward (m)")
        ax.set_aspect("equal")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    for h, lab in zip(*axes[1, 0].get_legend_handles_labels()):
        if lab not in labels:
            handles.append(h)
            labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=9, frameon=False)
    if title:
        suptitle(fig, title)
    fig.tight_layout(rect=(0.0, 0.04, 1.0, 1.0))


def plot_heights(
    raw: LowerBody, results: list[CorrectionResult], path: str | os.PathLike, title: str = "",
    fixes: list[FloorFix] | None = None,
) -> None:
    """Knee, ankle and (where the source has them) toe heights over time, raw (grey, dashed)
    and corrected, with the floor each is kept above (black: where the raw ankles, and toes,
    stood; ``correction.ground.stood_floor_m``).

    Parameters
    ----------
    fixes
        None: each result as the corrector left it (before the floor lift). Else one
        ``FloorFix`` per result: drawn as written (``kitsuke correct``'s BVH), the body raised
        and the feet turned toe up.
    """
    if fixes is not None and len(fixes) != len(results):
        raise ValueError(f"{len(fixes)} floor fixes for {len(results)} results")
    panels = len(_height_levels(raw))
    with new_figure(panels, 1, figsize=(10, 3 * panels), sharex=True) as (fig, axes):
        _draw_heights(fig, axes, raw, results, title, fixes)
        save_png(fig, path)


def plot_steps(raw: LowerBody, results: list[CorrectionResult], path: str | os.PathLike, title: str = "") -> None:
    """The knees' and ankles' fastest move per frame, raw (grey, dashed) and corrected, over the
    band the corrected one is held against (``metrics.local_budget_m``: the raw's fastest within
    0.5 s either side), in m/s; each result's worst frame by ``metrics.local_step_ratio`` marked
    and named. A corrected line above the band is a jump the raw motion does not make there."""
    with new_figure(1, 1, figsize=(10, 3.6)) as (fig, ax):
        _draw_steps(ax, raw, results)
        if title:
            suptitle(fig, title)
        fig.tight_layout()
        save_png(fig, path)


def _draw_steps(ax: Axes, raw: LowerBody, results: list[CorrectionResult]) -> None:
    dt = raw.frame_time_s
    if raw.n_frames >= 2:
        t = np.arange(1, raw.n_frames) * dt
        steps = largest_steps_m(raw.positions_m[:, TRACKED])
        ax.fill_between(t, 0.0, local_budget_m(steps, dt) / dt, color="0.85", lw=0, label="raw's fastest within 0.5 s")
        ax.plot(t, steps / dt, color="0.55", ls="--", lw=1, label="raw")
        for res in _paper_last(results):
            speed = largest_steps_m(res.positions_m[:, TRACKED]) / dt
            ax.plot(t, speed, label=res.method, **_method_style(res.method))
            ratio, at = local_step_ratio(raw.positions_m[:, TRACKED], res.positions_m[:, TRACKED], dt)
            if ratio > 1.0:
                colour = _method_style(res.method)["color"]
                ax.plot([at * dt], [speed[at - 1]], "o", color=colour, ms=6, zorder=5)
                late = at > 0.75 * raw.n_frames  # the name to the left of a mark near the right edge
                ax.annotate(f"{res.method}: frame {at}, {ratio:.2f}x", (at * dt, speed[at - 1]),
                            xytext=(-8 if late else 8, 6), textcoords="offset points", fontsize=8,
                            ha="right" if late else "left", zorder=6,
                            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.85})
    ax.set_xlabel("time (s)")
    ax.set_ylabel("fastest knee or ankle (m/s)")
    if ax.get_legend_handles_labels()[0]:  # a 1-frame clip has no step to draw (matplotlib warned)
        # beside the plot: inside it hid a kick's third peak and the worst frame's name
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8)


def _height_levels(raw: LowerBody) -> tuple[tuple[str, dict[str, int]], ...]:
    """The heights panels' joints: knee, ankle, and toe where the source has toes."""
    return _LEVELS + ((("toe", TOE),) if raw.present[TOE["l"]] or raw.present[TOE["r"]] else ())


def _draw_heights(fig, axes, raw: LowerBody, results: list[CorrectionResult], title: str,
                  fixes: list[FloorFix] | None) -> None:
    t = np.arange(raw.n_frames) * raw.frame_time_s
    fixed: list[FloorFix | None] = list(fixes) if fixes else [None] * len(results)
    pairs = sorted(zip(results, fixed), key=lambda pair: pair[0].method == "paper")
    shown = [(res, res.positions_m if fix is None else fix.apply(res.positions_m)) for res, fix in pairs]
    floors = {"ankle": ankle_floor_m(raw.positions_m, raw.frame_time_s),
              "toe": toe_floor_m(raw.positions_m, raw.present, raw.frame_time_s)}
    dots = _one_frame_marks(raw.n_frames)
    for ax, (level, slots) in zip(axes, _height_levels(raw)):
        if level in floors:
            # over the curves, dashed: drawn first and solid it lay under the standing feet's lines, unseen
            ax.plot(t, floors[level], color="black", lw=1.0, ls=(0, (4, 3)), zorder=6,
                    label=f"floor: where the raw {level}s stood", **dots)
        for side, shade in (("l", 0.0), ("r", 1.0)):
            if not raw.present[slots[side]]:
                continue
            ax.plot(t, raw.positions_m[:, slots[side], 1], color="0.55", ls="--" if side == "r" else ":",
                    lw=1, label=f"raw {side}", **dots)
            for res, positions in shown:
                paper = res.method == "paper"
                ax.plot(t, positions[:, slots[side], 1], color=COLOURS.get(res.method, "tab:blue"),
                        ls="-" if side == "r" else "-.", lw=2.0 if paper else 1.2, alpha=0.6 + 0.4 * shade,
                        zorder=4 if paper else 3,
                        label=f"{res.method} {side}" + ("" if fixes is None else ", as written"), **dots)
        ax.set_ylabel(f"{level} height (m)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)  # beside: inside it hid a kick's peak
    axes[-1].set_xlabel("time (s)")
    note = "corrected as the corrector left them, before the floor lift" if fixes is None and results else ""
    if title or note:
        suptitle(fig, f"{title}\n{note}" if title and note else title or note)
    fig.tight_layout()
