"""Ramanujan's ellipse perimeter, and the semi-axes of an ellipse of a given perimeter and shape
(the kimono's cross-sections: the provisional profile's K, the skirt's rings, its obi).

Ramanujan's first approximation is within 3e-8 of the arc length for the kimono's shapes
(axes 1.35:1 at most; 3.4e-5 at 3:1, ``tests/test_ellipse.py``) and is homogeneous of degree
one, so the axes of a given perimeter come in closed form: the ellipse of that shape with
b = 1, scaled (the provisional profile searched for a root instead).
"""

from __future__ import annotations

import math


def ramanujan_perimeter_m(a_m: float, b_m: float) -> float:
    """The perimeter of the ellipse of semi-axes ``a_m``, ``b_m`` (metres), Ramanujan's first
    approximation: pi (3 (a + b) - sqrt((3a + b)(a + 3b)))."""
    return math.pi * (3 * (a_m + b_m) - math.sqrt((3 * a_m + b_m) * (a_m + 3 * b_m)))


def semi_axes_m(perimeter_m: float, a_over_b: float) -> tuple[float, float]:
    """The semi-axes (a, b), metres, with a = ``a_over_b`` b, of the ellipse whose
    ``ramanujan_perimeter_m`` is ``perimeter_m``."""
    scale = perimeter_m / ramanujan_perimeter_m(a_over_b, 1.0)
    return a_over_b * scale, scale
