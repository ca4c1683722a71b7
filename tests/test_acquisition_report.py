"""The acquisition's pictures: regions for both legs, the cloth at the ankles' limit."""

from __future__ import annotations

import imageio.v3 as iio

from kitsuke.acquisition.report import limit_directions, plot_limits, plot_reach, plot_regions
from tests.test_acquisition_acquire import coarse_local  # noqa: F401 (fixture)
from tests.test_acquisition_sweep import COARSE


def test_regions_and_limits_pictures_are_written(coarse_local, tmp_path):  # noqa: F811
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


def test_every_criterion_that_ends_a_direction_has_its_colour():
    from kitsuke.acquisition import report, sweep

    assert set(report._MODE_COLOURS) == set(sweep.CRITERIA)


def test_the_limits_picture_shows_each_swept_direction_once(coarse_local):  # noqa: F811
    """At 60° steps the five directions asked for (90-270°) fell on fewer swept ones: the
    picture showed φ = 150° twice, each re-simulated."""
    shown = limit_directions(coarse_local, (90.0, 135.0, 180.0, 225.0, 270.0))
    keys = [(d.side, d.phi_deg) for d in shown]
    assert len(keys) == len(set(keys)) and 1 < len(keys) < 5, keys
