"""Pictures of an acquisition: E(θ) with K and the failure modes, each leg's reach, and the cloth at the limit."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from kitsuke.acquisition.acquire import Acquired
from kitsuke.acquisition.sweep import (
    DEFAULT_SWEEP,
    DirectionResult,
    SweepSettings,
    displacement_rotation,
    dress_standing,
    judge,
    standing_for,
    theta_prime_rad,
)
from kitsuke.core.body_pose import KP
from kitsuke.correction.profile import LEVELS, ConstraintProfile

_MODE_COLOURS = {"outside": "#c0392b", "strain": "#2471a3", "unstable": "#7d3c98", "reach": "#7f8c8d", "none": "#27ae60"}


def plot_regions(acq: Acquired, path: str | Path) -> None:
    """E(θ) for knees and ankles in the body frame, coloured by what broke, with K's rest ellipse.

    Each point is the farthest one leg's joint went in one displacement
    direction (circles: the right leg moved; triangles: the left), drawn as
    the right joint's place about the left one (at the origin); the black
    line is E(θ) as the corrector uses it, the smaller of the two legs'.
    """
    from kitsuke.viz.plots import new_figure, save_png, suptitle

    stand = standing_for(acq.job.body)
    with new_figure(1, 2, figsize=(11, 5.4)) as (fig, axes):
        for ax, level in zip(axes, LEVELS):
            left = stand[KP[f"{level}_l"], [0, 2]] - stand[KP["pelvis"], [0, 2]]
            for side, marker, name in (("r", "o", "right"), ("l", "^", "left")):
                dirs = acq.directions[level][side]
                pts = np.array([d.boundary_m for d in dirs])
                ax.plot(-pts[:, 0], -pts[:, 1], "-", color="#888888", lw=0.8)  # right joint about the left: -d
                for d in dirs:
                    ax.plot(-d.boundary_m[0], -d.boundary_m[1], marker, color=_MODE_COLOURS.get(d.criterion, "k"), ms=5)
                ax.plot([], [], marker, color="#888888", label=f"{name} leg moved")
            e = acq.profile.level(level).E_m
            th = np.array([theta_prime_rad(i * math.pi / len(e)) for i in range(len(e))])
            order = np.argsort(th)
            ax.plot(-(e * np.cos(th))[order], -(e * np.sin(th))[order], "k-", lw=1.2, label="E(θ) (line directions)")
            fit = acq.k_fits[level]
            t = np.linspace(0, 2 * np.pi, 200)
            a, b = fit.semi_axes_m
            c, s = math.cos(fit.angle_rad), math.sin(fit.angle_rad)
            ex, ez = a * np.cos(t), b * np.sin(t)
            cx, cz = fit.centre_m - left  # K was fitted about the pelvis; the plot is about the left joint
            ax.plot(cx + c * ex - s * ez, cz + s * ex + c * ez, "-", color="#b8860b",
                    label=f"K rest: semi-axes {a * 100:.1f} x {b * 100:.1f} cm, A {fit.area_m2 * 1e4:.0f} cm²")
            ax.plot(0, 0, "k+", ms=10)
            modes = {d.criterion for side in acq.directions[level].values() for d in side}
            for mode, colour in _MODE_COLOURS.items():
                if mode in modes:
                    ax.plot([], [], "s", color=colour, label=f"ended by: {mode}")
            ax.set_aspect("equal")
            ax.grid(alpha=0.3)
            ax.set_xlabel("lateral (m, wearer's left +)")
            ax.set_ylabel("forward (m)")
            ax.set_title(f"{level}s: E(θ) {e.min() * 100:.0f}-{e.max() * 100:.0f} cm (right joint about the left)",
                         fontsize=9)
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)  # below: not over the points
        batch = acq.profile.provenance.get("jobs_in_batch", 1)
        suptitle(fig, f"{acq.profile.name}: constraint regions acquired from the cloth "
                 f"({acq.profile.provenance.get('time_s', '?')} s of sweeps"
                 f"{f', a batch of {batch} profiles' if batch > 1 else ''})")
        fig.tight_layout()
        save_png(fig, Path(path), dpi=100)


def plot_reach(profile: ConstraintProfile, body: str, path: str | Path) -> None:
    """Each leg's reach for knees and ankles: where the joint may go across the floor, about its hip.

    Seen from above (lateral right to left, forward up), one outline per leg
    around its hip's floor point (+): solid over the swept directions
    (forward, out to the leg's own side, back), dashed across the inward half,
    where the corrector bridges the back and forward ends. ``body`` places the
    hips (the body preset the profile was acquired on).
    """
    from kitsuke.viz.plots import new_figure, save_png, suptitle

    stand = standing_for(body)
    with new_figure(1, 2, figsize=(11, 5.4)) as (fig, axes):
        colours = {"r": "#c0392b", "l": "#2471a3"}
        for ax, level in zip(axes, LEVELS):
            reach = profile.level(level).reach
            if reach is None:
                ax.text(0.5, 0.5, "no reach in this profile", ha="center", transform=ax.transAxes)
                continue
            for side in "rl":
                hip = stand[KP[f"hip_{side}"], [0, 2]] - stand[KP["pelvis"], [0, 2]]
                for inward, style in ((False, "-"), (True, "--")):
                    phi = np.radians(np.linspace(270.0, 450.0, 61) if inward else reach.phi_deg)
                    theta = phi if side == "r" else math.pi - phi  # body-frame direction (lateral to forward)
                    r = reach.R(side, theta)
                    ax.plot(hip[0] + r * np.cos(theta), hip[1] + r * np.sin(theta), style, color=colours[side],
                            label=None if inward else f"{'right' if side == 'r' else 'left'} {level}: "
                            f"{reach.R_m[side].min() * 100:.1f}-{reach.R_m[side].max() * 100:.1f} cm")
                ax.plot(*hip, "+", color=colours[side], ms=10)
            ax.plot([], [], "k--", label="inward: bridged, not swept")
            ax.set_aspect("equal")
            ax.grid(alpha=0.3)
            ax.set_xlabel("lateral (m, wearer's left +)")
            ax.set_ylabel("forward (m)")
            ax.set_title(f"{level}s: how far each may go from below its hip", fontsize=9)
            # below, as regions.png's: in the lower left it lay over the right leg's outlines
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
        suptitle(fig, f"{profile.name}: each leg's reach, from the same sweeps as E")
        # room kept under the panels for their legends, which tight_layout leaves out: the
        # second line of each (the left leg's) was cut off the picture's foot
        fig.tight_layout(rect=(0.0, 0.07, 1.0, 0.96))
        save_png(fig, Path(path), dpi=100)


def limit_directions(acq: Acquired, phis_deg: tuple[float, ...]) -> list[DirectionResult]:
    """Per direction asked for (degrees), the ankles' swept direction nearest it, of the leg that
    may move less far there; each once, in order: a coarse sweep has fewer (at 60° steps the
    picture showed φ = 150° twice, re-simulated)."""
    shown: list[DirectionResult] = []
    for phi in phis_deg:
        nearest = [min(side, key=lambda r: abs(r.phi_deg - phi)) for side in acq.directions["ankle"].values()]
        d = min(nearest, key=lambda r: r.distance_m)
        if not any(c.side == d.side and c.phi_deg == d.phi_deg for c in shown):
            shown.append(d)
    return shown


def plot_limits(acq: Acquired, path: str | Path, phis_deg: tuple[float, ...] = (90.0, 135.0, 180.0, 225.0, 270.0),
                settings: SweepSettings = DEFAULT_SWEEP) -> None:
    """The cloth at the ankles' limit for a few displacement directions, front and side views.

    In each direction the leg shown is the one that may move less far there.
    """
    from kitsuke.acquisition.sweep import posed
    from kitsuke.viz.plots import cloth_panel, draw_legs, new_figure, save_png, suptitle

    garment = acq.garment
    stand = standing_for(acq.job.body)
    shown = limit_directions(acq, phis_deg)
    with new_figure(2, len(shown), figsize=(3.0 * len(shown), 6.4), squeeze=False) as (fig, axes):
        names = {"r": "right", "l": "left"}
        dressed = dress_standing(garment, stand, settings, acq.job.body)  # every picture starts from it
        for j, d in enumerate(shown):
            rot = displacement_rotation(stand, "ankle", math.radians(d.phi_deg), d.distance_m, d.side)
            verdict, x = judge(garment, stand, "ankle", rot, settings, acq.job.body, keep=True, label_m=d.distance_m,
                               side=d.side, dressed=dressed)
            if x is None:
                raise RuntimeError("the judge kept no cloth")
            pose = posed(stand, "ankle", rot, 1.0, d.side) if rot is not None else stand
            for row, (a, label, across) in enumerate(((0, "front", "lateral X (m, + wearer's left)"), (2, "side", "forward Z (m)"))):
                title = (f"{names[d.side]} ankle moved {d.distance_m * 100:.1f} cm at φ={d.phi_deg:g}° ({label})\n"
                         f"out {verdict.leg_outside_m * 100:.1f} cm, strain {verdict.max_strain * 100:.1f} %")
                cloth_panel(axes[row, j], x[:, a] - stand[0, a], x[:, 1], "#2b4c7e", title, 0.6, 1.55, 7, across)
                draw_legs(axes[row, j], pose, a, stand[0, a], legend=(row, j) == (0, 0))
        suptitle(fig, f"{acq.profile.name}: the cloth at the ankles' limit, the leg that may move less far in each "
                      f"direction φ (90° forward, 180° out to its own side, 270° back)")
        fig.tight_layout()
        save_png(fig, Path(path), dpi=100)
