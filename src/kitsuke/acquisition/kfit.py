"""K's rest ellipse: the settled kimono's cross-section at knee and ankle height (METHOD.md).

The skirt is sliced at the joint's height (every column's crossing of that
height, as ``xpbd.outside_skirt`` does), the convex hull of the crossings
is taken (the wrapped layers overlap, the hull is the outline), and the
ellipse with its centroid and second moments is fitted to it (its area
πab, which is A, is 0.09-0.26 % over the hull's on the shipped profiles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull


@dataclass(frozen=True)
class EllipseFit:
    """An ellipse in the body's floor frame (lateral x, forward z), metres.

    Attributes
    ----------
    centre_m
        (2,) centre.
    semi_axes_m
        (2,) semi-axis nearer the lateral axis, then the other.
    angle_rad
        Angle of the first semi-axis from lateral toward forward.
    area_m2
        π a b.
    hull_area_m2
        Area of the cross-section's outline, for comparison.
    """

    centre_m: np.ndarray
    semi_axes_m: np.ndarray
    angle_rad: float
    area_m2: float
    hull_area_m2: float

    def to_dict(self) -> dict:
        """The fit as JSON: metres, square metres, the angle in degrees."""
        return {
            "centre_m": [round(float(v), 6) for v in self.centre_m],
            "semi_axes_m": [round(float(v), 6) for v in self.semi_axes_m],
            "angle_deg": round(math.degrees(self.angle_rad), 3),
            "area_m2": round(self.area_m2, 8),
            "hull_area_m2": round(self.hull_area_m2, 8),
        }


def slice_points(grid_m: np.ndarray, y_m: float) -> np.ndarray:
    """(M, 2) floor-plane (x, z) points where the skirt's columns cross height ``y_m``.

    Parameters
    ----------
    grid_m
        (rows, cols, 3) skirt vertices, rows from the obi line down.
    """
    y = grid_m[:, :, 1] - y_m
    out = []
    for c in range(grid_m.shape[1]):
        cross = np.flatnonzero((y[:-1, c] >= 0) & (y[1:, c] <= 0))
        if len(cross):
            r = cross[0]
            t = y[r, c] / (y[r, c] - y[r + 1, c]) if y[r, c] != y[r + 1, c] else 0.5
            p = grid_m[r, c] + t * (grid_m[r + 1, c] - grid_m[r, c])
            out.append((p[0], p[2]))
    return np.array(out).reshape(-1, 2)


def fit_ellipse(points_m: np.ndarray) -> EllipseFit:
    """The ellipse with the centroid and second moments of the points' convex hull (its
    area ``pi a b``, the hull's own ``hull_area_m2``).

    ``points_m``: (M, 2) floor-plane (x, z) points of one cross-section, metres, M >= 3
    (``ValueError`` with fewer).
    """
    if len(points_m) < 3:
        raise ValueError("need at least 3 points for a cross-section")
    hull = ConvexHull(points_m)
    poly = points_m[hull.vertices]
    x, z = poly[:, 0], poly[:, 1]
    xn, zn = np.roll(x, -1), np.roll(z, -1)
    cross = x * zn - xn * z
    area = 0.5 * cross.sum()
    cx = ((x + xn) * cross).sum() / (6 * area)
    cz = ((z + zn) * cross).sum() / (6 * area)
    # second moments about the centroid (polygon formulas)
    sxx = ((x * x + x * xn + xn * xn) * cross).sum() / 12 - area * cx * cx
    szz = ((z * z + z * zn + zn * zn) * cross).sum() / 12 - area * cz * cz
    sxz = ((x * zn + 2 * x * z + 2 * xn * zn + xn * z) * cross).sum() / 24 - area * cx * cz
    cov = np.array([[sxx, sxz], [sxz, szz]]) / area
    w, v = np.linalg.eigh(cov)
    axes = 2.0 * np.sqrt(np.maximum(w, 0.0))  # a uniform ellipse has variance (a/2)^2
    first = int(np.argmax(np.abs(v[0])))  # the eigenvector nearer lateral first
    order = [first, 1 - first]
    vec = v[:, order[0]]
    angle = math.atan2(vec[1], vec[0])
    angle = (angle + 0.5 * math.pi) % math.pi - 0.5 * math.pi
    semi = axes[order]
    return EllipseFit(np.array([cx, cz]), semi, angle, float(math.pi * semi[0] * semi[1]), float(abs(area)))
