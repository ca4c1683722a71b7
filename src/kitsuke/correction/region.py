"""Paper §3.1: referencing the kimono constraint region K from a pose.

For one level (knees or ankles), given the left and right joint:
1. K's ellipse is centred at their floor-plane midpoint;
2. one axis (the paper's major axis) lies along the segment joining them
   (direction θ in the body frame);
3. that axis' length is E(θ);
4. the other keeps K's area A: b = A / (π a), a = E(θ) / 2. With the acquired
   profiles' A (the whole skirt's rest cross-section) b is the longer, b/a
   1.2-2.5; with the provisional profile's, 0.3-0.9.
K is the vertical cylinder on that ellipse, so "inside K" is a floor-plane test.

Scalar functions (plain floats) serve the per-frame corrector, where numpy's
per-call overhead on 2-vectors would dominate; ``*_batch`` ones serve metrics.

Compiled with mypyc at install, with ``paper.py`` (setup.py; ``compiled.py``).
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from kitsuke.correction.profile import LevelRegion, Reach


class ETable:
    """E(θ) as a scalar function (metres of rad), periodic with period π."""

    __slots__ = ("area_m2", "inv_step", "n", "values")

    def __init__(self, level: LevelRegion) -> None:
        self.values = [float(v) for v in level.E_m]
        self.n = len(self.values)
        self.inv_step = self.n / math.pi
        self.area_m2 = level.area_m2

    def __call__(self, theta_rad: float) -> float:
        """E (m) at body-frame direction ``theta_rad``, period π, as ``LevelRegion.E``."""
        x = (theta_rad % math.pi) * self.inv_step
        i = int(x)
        w = x - i
        i %= self.n
        return (1.0 - w) * self.values[i] + w * self.values[(i + 1) % self.n]


class ReachTable:
    """One leg's reach R(θ) as a scalar function (metres of rad), period 2π; see ``profile.Reach``.

    θ is the body-frame direction of the hip-to-joint floor vector (``body_theta``).
    """

    __slots__ = ("left", "n", "step_rad", "values")

    def __init__(self, reach: Reach, side: str) -> None:
        self.values = [float(v) for v in reach.R_m[side]]
        self.n = len(self.values)
        self.step_rad = math.pi / (self.n - 1)
        self.left = side == "l"

    def __call__(self, theta_rad: float) -> float:
        """This leg's reach (m) at body-frame direction ``theta_rad``, as ``Reach.R``."""
        phi = math.pi - theta_rad if self.left else theta_rad
        x = (phi - 0.5 * math.pi) % (2.0 * math.pi)  # 0..π the swept arc, π..2π the inward bridge
        v = self.values
        if x <= math.pi:
            t = x / self.step_rad
            i = min(int(t), self.n - 2)
            w = t - i
            return (1.0 - w) * v[i] + w * v[i + 1]
        w = (x - math.pi) / math.pi
        return (1.0 - w) * v[-1] + w * v[0]


class Ellipse:
    """K's floor-plane ellipse (metres): centre, unit axis along the two joints, semi-axes a
    (along it) and b (across; the longer with the acquired profiles). Read-only by
    convention (``Final`` to mypy; not enforced at run time), compared by identity.

    A plain class, not a frozen dataclass: compiled, a frozen dataclass's ``__init__`` sets
    each field through ``object.__setattr__``; with it the corrector took 14.3-14.5 times
    clamp's time over the shared clips, without it 13.6-14.2 (three runs each, by turns).
    """

    __slots__ = ("a", "b", "cx", "cz", "ux", "uz")

    cx: Final[float]
    cz: Final[float]
    ux: Final[float]
    uz: Final[float]
    a: Final[float]
    b: Final[float]

    def __init__(self, cx: float, cz: float, ux: float, uz: float, a: float, b: float) -> None:
        self.cx, self.cz, self.ux, self.uz, self.a, self.b = cx, cz, ux, uz, a, b

    def __repr__(self) -> str:
        return f"Ellipse(cx={self.cx!r}, cz={self.cz!r}, ux={self.ux!r}, uz={self.uz!r}, a={self.a!r}, b={self.b!r})"


def body_theta(dx: float, dz: float, latx: float, latz: float) -> float:
    """Direction (rad) of the floor vector (dx, dz) in the body frame, from lateral to forward.

    Forward = lateral x up = (-lat_z, lat_x).
    """
    return math.atan2(-dx * latz + dz * latx, dx * latx + dz * latz)


def region_from_pair(
    lx: float, lz: float, rx: float, rz: float, latx: float, latz: float, table: ETable
) -> Ellipse:
    """K for joints at floor positions (lx, lz) (left) and (rx, rz) (right), metres."""
    dx, dz = lx - rx, lz - rz
    sep = math.hypot(dx, dz)
    if sep > 1e-12:
        ux, uz = dx / sep, dz / sep
    else:
        ux, uz = latx, latz
    a = 0.5 * table(body_theta(dx, dz, latx, latz))
    return Ellipse(0.5 * (lx + rx), 0.5 * (lz + rz), ux, uz, a, table.area_m2 / (math.pi * a))


def nearest_point(e: Ellipse, x: float, z: float) -> tuple[float, float, float]:
    """Nearest point of the ellipse to (x, z), and the distance to it (0 when inside).

    The closest point (e0² y0 / (t + e0²), e1² y1 / (t + e1²)) solves
    F(t) = Σ (e_i y_i / (t + e_i²))² − 1 = 0 (Eberly, "Distance from a point
    to an ellipse"); F is convex and decreasing, so Newton's method started
    left of the root climbs to it monotonically, at any aspect ratio. (The
    evolute iteration used before lost accuracy past aspect 3.5; acquired
    profiles give K up to aspect 5, tests/test_correction_region.py.)

    Returns
    -------
    qx, qz, dist_m
        The boundary point and the distance; (x, z, 0.0) when the point is inside.
    """
    px, pz = x - e.cx, z - e.cz
    u = px * e.ux + pz * e.uz
    v = -px * e.uz + pz * e.ux
    a, b = e.a, e.b
    if (u / a) ** 2 + (v / b) ** 2 <= 1.0:
        return x, z, 0.0
    swap = a < b
    e0, e1, y0, y1 = (b, a, abs(v), abs(u)) if swap else (a, b, abs(u), abs(v))
    if y1 < 1e-15 * e0:  # on the major axis (outside): the vertex
        x0, x1 = e0, 0.0
    else:
        s0, s1 = e0 * y0, e1 * y1
        # Both terms alone reach 1 at these t, so F >= 0 there: left of the root.
        t = max(-e1 * e1 + s1, -e0 * e0 + s0)
        for _ in range(60):
            d0, d1 = t + e0 * e0, t + e1 * e1
            r0, r1 = s0 / d0, s1 / d1
            f = r0 * r0 + r1 * r1 - 1.0
            if f <= 1e-15:
                break
            t += f / (2.0 * (r0 * r0 / d0 + r1 * r1 / d1))
        x0, x1 = e0 * e0 * y0 / (t + e0 * e0), e1 * e1 * y1 / (t + e1 * e1)
    pu, pv = (x1, x0) if swap else (x0, x1)
    bu, bv = math.copysign(pu, u), math.copysign(pv, v)
    qx = e.cx + bu * e.ux - bv * e.uz
    qz = e.cz + bu * e.uz + bv * e.ux
    return qx, qz, math.hypot(x - qx, z - qz)


def separation_excess_batch(
    positions_m: np.ndarray, left: int, right: int, lateral: np.ndarray, level: LevelRegion
) -> np.ndarray:
    """How far each joint lies outside its own frame's K, metres (negative: inside).

    Both joints sit on K's axis a at distance sep/2 from its centre, so
    each is outside by (sep − E(θ)) / 2.

    Parameters
    ----------
    positions_m
        (F, 11, 3) canonical positions.
    left, right
        Slots of the level's joints.
    lateral
        (F, 3) body lateral unit vectors (see ``heading_frames``).
    level
        The level's region.

    Returns
    -------
    (F,) excess in metres.
    """
    dist, theta = _floor_polar(positions_m[:, left] - positions_m[:, right], lateral)
    return 0.5 * (dist - level.E(theta))


def reach_excess_batch(
    positions_m: np.ndarray, joint: int, hip: int, lateral: np.ndarray, reach: Reach, side: str
) -> np.ndarray:
    """How far ``side``'s joint lies beyond its reach from its hip, metres (negative: within).

    Parameters
    ----------
    positions_m
        (F, 11, 3) canonical positions.
    joint, hip
        Slots of the joint and of the same leg's hip.
    lateral
        (F, 3) body lateral unit vectors (see ``heading_frames``).
    reach, side
        The level's reach and which leg.

    Returns
    -------
    (F,) excess in metres.
    """
    dist, theta = _floor_polar(positions_m[:, joint] - positions_m[:, hip], lateral)
    return dist - reach.R(side, theta)


def _floor_polar(d: np.ndarray, lateral: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, 3) vectors -> their floor-plane lengths (m) and body-frame directions (rad, ``body_theta``)."""
    dx, dz = d[:, 0], d[:, 2]
    latx, latz = lateral[:, 0], lateral[:, 2]
    return np.hypot(dx, dz), np.arctan2(-dx * latz + dz * latx, dx * latx + dz * latz)
