"""K's rest ellipse: slicing a skirt and fitting an ellipse to the outline."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kitsuke.acquisition.kfit import fit_ellipse, slice_points


def test_fit_recovers_a_rotated_ellipse():
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    a, b, ang = 0.18, 0.12, math.radians(20)
    x, z = a * np.cos(t), b * np.sin(t)
    pts = np.stack([0.03 + x * math.cos(ang) - z * math.sin(ang), -0.01 + x * math.sin(ang) + z * math.cos(ang)], 1)
    fit = fit_ellipse(pts)
    np.testing.assert_allclose(fit.semi_axes_m, [a, b], rtol=2e-3)
    np.testing.assert_allclose(fit.centre_m, [0.03, -0.01], atol=1e-5)
    assert math.degrees(fit.angle_rad) == pytest.approx(20, abs=0.2)
    assert fit.area_m2 == pytest.approx(math.pi * a * b, rel=5e-3)
    assert fit.hull_area_m2 == pytest.approx(fit.area_m2, rel=5e-3)


def test_overlapping_wrap_is_measured_by_its_outline():
    # 1.4 turns of a spiral round a circle of 0.15 m: the outline is the outer turn
    t = np.linspace(0, 1.4 * 2 * np.pi, 300)
    r = 0.15 + 0.008 * t / (2 * np.pi)
    fit = fit_ellipse(np.stack([r * np.cos(t), r * np.sin(t)], 1))
    assert 0.15 < fit.semi_axes_m.min() <= fit.semi_axes_m.max() < 0.162


def test_slice_of_a_cylinder_grid():
    ang = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    grid = np.stack([np.stack([0.2 * np.cos(ang), np.full(32, y), 0.2 * np.sin(ang)], 1) for y in np.linspace(1, 0, 11)])
    pts = slice_points(grid, 0.55)
    assert pts.shape == (32, 2)
    np.testing.assert_allclose(np.hypot(pts[:, 0], pts[:, 1]), 0.2)
    assert slice_points(grid, -0.1).shape == (0, 2)


@pytest.mark.parametrize("n", [0, 1, 2])
def test_fewer_than_three_points_are_no_cross_section(n):
    with pytest.raises(ValueError, match="at least 3 points"):
        fit_ellipse(np.zeros((n, 2)))


def test_a_slice_interpolates_between_rows_and_takes_each_columns_first_crossing():
    """A cone (radius 0.1 m at the top, 0.3 at the hem): at 0.55 m, between rows, the radius read
    is the interpolated one, 0.19. A column that folds back up (crosses the height twice) gives
    its upper crossing, and a slice exactly at a row's height that row's point."""
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ys = np.linspace(1.0, 0.0, 11)
    radius = 0.1 + 0.2 * (1.0 - ys)
    grid = np.stack([np.stack([r * np.cos(ang), np.full(16, y), r * np.sin(ang)], 1) for r, y in zip(radius, ys)])
    pts = slice_points(grid, 0.55)
    np.testing.assert_allclose(np.hypot(pts[:, 0], pts[:, 1]), 0.19, atol=1e-12)
    at_row = slice_points(grid, float(grid[4, 0, 1]))  # row 4's height exactly
    assert at_row.shape == (16, 2)
    np.testing.assert_allclose(np.hypot(at_row[:, 0], at_row[:, 1]), 0.18, atol=1e-12)
    folded = grid.copy()
    folded[8:, 0, 1] = [0.8, 0.8, 0.7]  # column 0 turns back up, then down past 0.75 m again
    first = slice_points(folded, 0.75)
    np.testing.assert_allclose(np.hypot(*first[0]), 0.15, atol=1e-12)  # its first crossing, rows 2-3
