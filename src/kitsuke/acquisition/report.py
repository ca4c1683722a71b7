"""Pictures of an acquisition: E(θ) with K and the failure modes, and the cloth at the limit."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from kitsuke.acquisition.acquire import Acquired
from kitsuke.acquisition.sweep import (
    DEFAULT_SWEEP,
    SweepSettings,
    judge,
    standing_keypoints,
    theta_prime_rad,
)
from kitsuke.cloth.body import body_measures
from kitsuke.cloth.garment import load_garment
from kitsuke.correction.profile import LEVELS
from kitsuke.sink.atomic import atomic_path

_MODE_COLOURS = {"outside": "#c0392b", "strain": "#2471a3", "unstable": "#7d3c98", "reach": "#7f8c8d", "none": "#27ae60"}


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


def plot_regions(acq: Acquired, path: str | Path) -> None:
    """E(θ) for knees and ankles in the body frame, coloured by what broke, with K's rest ellipse.

    Each point is where the right joint may go relative to the left one
    (left at the origin); the mirror half (θ + 180°) is drawn faint.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 5.4))
    for ax, level in zip(axes, LEVELS):
        dirs = acq.directions[level]
        tp = np.array([theta_prime_rad(math.radians(d.theta_deg)) for d in dirs])
        e = np.array([d.E_m for d in dirs])
        order = np.argsort(tp)
        x, z = -e * np.cos(tp), -e * np.sin(tp)
        ax.plot(np.append(x[order], x[order][0]), np.append(z[order], z[order][0]), "k-", lw=1)
        ax.plot(-np.append(x[order], x[order][0]), -np.append(z[order], z[order][0]), "k:", lw=0.8, alpha=0.5)
        for d, xi, zi in zip(dirs, x, z):
            ax.plot(xi, zi, "o", color=_MODE_COLOURS.get(d.criterion, "k"), ms=5)
        fit = acq.k_fits[level]
        t = np.linspace(0, 2 * np.pi, 200)
        a, b = fit.semi_axes_m
        c, s = math.cos(fit.angle_rad), math.sin(fit.angle_rad)
        ex, ez = a * np.cos(t), b * np.sin(t)
        ax.plot(fit.centre_m[0] + c * ex - s * ez, fit.centre_m[1] + s * ex + c * ez, "-", color="#b8860b",
                label=f"K rest: {a * 100:.1f} x {b * 100:.1f} cm, A {fit.area_m2 * 1e4:.0f} cm²")
        ax.plot(0, 0, "k+", ms=10)
        for mode, colour in _MODE_COLOURS.items():
            if any(d.criterion == mode for d in dirs):
                ax.plot([], [], "o", color=colour, label=f"ended by: {mode}")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("lateral (m, wearer's left +)")
        ax.set_ylabel("forward (m)")
        ax.set_title(f"{level}s: E(θ) {e.min() * 100:.0f}-{e.max() * 100:.0f} cm (right joint about the left)")
        ax.legend(fontsize=7, loc="lower left")
    fig.suptitle(f"{acq.profile.name}: constraint regions acquired from the cloth "
                 f"({acq.profile.provenance.get('time_s', '?')} s)")
    fig.tight_layout()
    _save(fig, Path(path))


def plot_limits(acq: Acquired, path: str | Path, thetas_deg: tuple[float, ...] = (0.0, 45.0, 90.0, 135.0),
                settings: SweepSettings = DEFAULT_SWEEP) -> None:
    """The cloth at the ankles' limit E(θ) for a few directions, front and side views."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    garment = load_garment(acq.job.garment)
    stand = standing_keypoints(body_measures(acq.job.body).leg_length_m)
    fig, axes = plt.subplots(2, len(thetas_deg), figsize=(3.0 * len(thetas_deg), 6.4), squeeze=False)
    by_theta = {d.theta_deg: d for d in acq.directions["ankle"]}
    for j, th in enumerate(thetas_deg):
        d = by_theta.get(th) or min(by_theta.values(), key=lambda r: abs(r.theta_deg - th))
        verdict, x = judge(garment, stand, "ankle", math.radians(d.theta_deg), d.E_m, settings, acq.job.body, keep=True)
        for row, (a, label) in enumerate(((0, "front"), (2, "side"))):
            ax = axes[row, j]
            ax.scatter(x[:, a] - stand[0, a], x[:, 1], s=0.3, c="#2b4c7e")
            ax.set_aspect("equal")
            ax.set_xlim(-0.6, 0.6)
            ax.set_ylim(-0.05, 1.55)
            ax.set_title(f"ankles θ={d.theta_deg:g}° at E={d.E_m * 100:.1f} cm ({label})\n"
                         f"out {verdict.leg_outside_m * 100:.1f} cm, strain {verdict.max_strain * 100:.1f} %", fontsize=7)
            ax.tick_params(labelsize=6)
    fig.tight_layout()
    _save(fig, Path(path))
