"""Ramanujan's perimeter against the arc length, and the axes of a given perimeter."""

from __future__ import annotations

import math

import pytest
from scipy.integrate import quad

from kitsuke.ellipse import ramanujan_perimeter_m, semi_axes_m


def _arc_length_m(a: float, b: float) -> float:
    return quad(lambda t: math.hypot(a * math.sin(t), b * math.cos(t)), 0.0, 2.0 * math.pi, epsabs=1e-12)[0]


@pytest.mark.parametrize("a, b, rel", [(0.2, 0.2, 1e-12), (0.2, 0.15, 1e-7), (0.27, 0.2, 1e-7), (0.3, 0.1, 1e-4)])
def test_ramanujans_perimeter_is_the_arc_length(a, b, rel):
    """Within 1e-7 for the kimono's shapes (1.35:1 at most), 3.4e-5 at 3:1."""
    assert ramanujan_perimeter_m(a, b) == pytest.approx(_arc_length_m(a, b), rel=rel)
    assert ramanujan_perimeter_m(a, a) == pytest.approx(2 * math.pi * a, rel=1e-14)  # a circle exactly


@pytest.mark.parametrize("perimeter_m, a_over_b", [(0.98, 1 / 0.75), (1.03, 1.3), (0.8, 1.0), (1.2, 0.5)])
def test_semi_axes_have_the_shape_and_the_perimeter_asked_for(perimeter_m, a_over_b):
    a, b = semi_axes_m(perimeter_m, a_over_b)
    assert a / b == pytest.approx(a_over_b, rel=1e-14)
    assert ramanujan_perimeter_m(a, b) == pytest.approx(perimeter_m, rel=1e-14)
