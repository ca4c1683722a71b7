"""The acquisition's pictures: regions for both legs, the cloth at the ankles' limit."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio

from kitsuke.acquisition.report import limit_directions, plot_limits, plot_reach, plot_regions
from tests.coarse import COARSE_SWEEP as COARSE


def test_regions_and_limits_pictures_are_written(coarse_local, tmp_path, monkeypatch):
    """The three pictures are written at their sizes, and the regions and reach pictures draw both
    legs, read off the figures as saved: per level, the regions one marks each swept direction's
    boundary of the right leg (circles) and of the left (triangles) where the sweep found it,
    and the reach one outlines each leg about its own hip at the reach acquired. A picture
    drawing one leg only passed, its pixels checked only for something drawn."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from kitsuke.correction.profile import LEVELS
    from kitsuke.viz import plots

    saved = {}
    save_png = plots.save_png

    def recording(fig, path, dpi=110):
        saved[Path(path).name] = fig
        save_png(fig, path, dpi=dpi)

    monkeypatch.setattr(plots, "save_png", recording)
    plot_regions(coarse_local, tmp_path / "regions.png")
    plot_reach(coarse_local.profile, "M", tmp_path / "reach.png")
    plot_limits(coarse_local, tmp_path / "limits.png", phis_deg=(90.0, 270.0), settings=COARSE)
    regions = iio.imread(tmp_path / "regions.png")
    limits = iio.imread(tmp_path / "limits.png")
    assert regions.shape[:2] == (540, 1100)  # 11 x 5.4 in at 100 dpi
    assert limits.shape[:2] == (640, 600)  # two directions, front and side
    assert regions[..., :3].std() > 10 and limits[..., :3].std() > 10  # something is drawn
    reach = iio.imread(tmp_path / "reach.png")
    assert reach.shape[:2] == (540, 1100) and reach[..., :3].std() > 10
    assert sorted(p.name for p in tmp_path.iterdir()) == ["limits.png", "reach.png", "regions.png"]  # no temporary

    for name in ("regions.png", "reach.png"):  # each panel's legend, under it, whole on the picture: the
        fig = saved[name]  # reach's lost its second line (the left leg's) off the foot
        canvas = FigureCanvasAgg(fig)  # drawn again as saved: the closed figure keeps no renderer
        canvas.draw()
        box = fig.bbox
        for ax in fig.axes:
            legend = ax.get_legend().get_window_extent(canvas.get_renderer())
            assert box.x0 <= legend.x0 and legend.x1 <= box.x1 and box.y0 <= legend.y0 and legend.y1 <= box.y1, name
    for ax, level in zip(saved["regions.png"].axes, LEVELS, strict=True):
        for side, marker in (("r", "o"), ("l", "^")):
            drawn = np.array([ln.get_xydata()[0] for ln in ax.get_lines()
                              if ln.get_marker() == marker and len(ln.get_xdata()) == 1])
            swept = -np.array([d.boundary_m for d in coarse_local.directions[level][side]])
            assert drawn.shape == swept.shape and len(swept) > 2, (level, side)
            np.testing.assert_allclose(np.sort(drawn, axis=0), np.sort(swept, axis=0), atol=1e-12)
    colours = {"r": "#c0392b", "l": "#2471a3"}
    for ax, level in zip(saved["reach.png"].axes, LEVELS, strict=True):
        acquired = coarse_local.profile.level(level).reach
        for side, colour in colours.items():
            lines = [ln for ln in ax.get_lines() if ln.get_color() == colour]
            (hip,) = [ln.get_xydata()[0] for ln in lines if ln.get_marker() == "+"]
            assert hip[0] > 0 if side == "l" else hip[0] < 0  # lateral: the wearer's left +
            (solid,) = [ln.get_xydata() for ln in lines if ln.get_linestyle() == "-" and ln.get_marker() != "+"]
            np.testing.assert_allclose(np.linalg.norm(solid - hip, axis=1), acquired.R_m[side], atol=1e-9)
            assert sum(ln.get_linestyle() == "--" for ln in lines) == 1  # the bridged inward half


def test_every_criterion_that_ends_a_direction_has_its_colour():
    from kitsuke.acquisition import report, sweep

    assert set(report._MODE_COLOURS) == set(sweep.CRITERIA)


def test_the_limits_picture_shows_each_swept_direction_once(coarse_local):
    """At 60° steps the five directions asked for (90-270°) fell on fewer swept ones: the
    picture showed φ = 150° twice, each re-simulated."""
    shown = limit_directions(coarse_local, (90.0, 135.0, 180.0, 225.0, 270.0))
    keys = [(d.side, d.phi_deg) for d in shown]
    assert len(keys) == len(set(keys)) and 1 < len(keys) < 5, keys
