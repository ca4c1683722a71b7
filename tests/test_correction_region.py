"""Paper §3.1: K from a pose; nearest points on its ellipse; the separation test."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kitsuke.correction.profile import LevelRegion
from kitsuke.correction.region import (
    Ellipse,
    ETable,
    body_theta,
    nearest_point,
    region_from_pair,
    separation_excess_batch,
)

SETTINGS = settings(max_examples=30, deadline=None)
fin = {"allow_nan": False, "allow_infinity": False}


def _dense(e: Ellipse, x: float, z: float, n: int = 100_001):
    """Closest point of the ellipse to (x, z) by dense sampling, refined by a local resample."""
    def pts(t):
        u, v = e.a * np.cos(t), e.b * np.sin(t)
        return e.cx + u * e.ux - v * e.uz, e.cz + u * e.uz + v * e.ux

    t = np.linspace(0, 2 * math.pi, n)
    px, pz = pts(t)
    d = np.hypot(px - x, pz - z)
    i = int(np.argmin(d))
    step = 2 * math.pi / (n - 1)
    t2 = np.linspace(t[i] - 2 * step, t[i] + 2 * step, 20_001)
    px, pz = pts(t2)
    d2 = np.hypot(px - x, pz - z)
    j = int(np.argmin(d2))
    return px[j], pz[j], d2[j]


def _inside(e: Ellipse, x: float, z: float) -> float:
    """(u/a)^2 + (v/b)^2 of (x, z) in the ellipse's frame."""
    px, pz = x - e.cx, z - e.cz
    u, v = px * e.ux + pz * e.uz, -px * e.uz + pz * e.ux
    return (u / e.a) ** 2 + (v / e.b) ** 2


def _outside(e: Ellipse, ang: float, scale: float) -> tuple[float, float]:
    """A point on the ray at angle ``ang`` of the ellipse's frame, ``scale`` times its boundary's distance."""
    u, v = scale * e.a * math.cos(ang), scale * e.b * math.sin(ang)
    return e.cx + u * e.ux - v * e.uz, e.cz + u * e.uz + v * e.ux


def _ellipses(max_aspect: float):
    return st.builds(
        lambda cx, cz, ang, a, log_ratio: Ellipse(
            cx, cz, math.cos(ang), math.sin(ang), a, a * math.exp(log_ratio)
        ),
        st.floats(-1, 1, **fin), st.floats(-1, 1, **fin), st.floats(-math.pi, math.pi, **fin),
        st.floats(0.05, 0.4, **fin), st.floats(-math.log(max_aspect), math.log(max_aspect), **fin),
    )


# K's ellipses from the packaged profile have aspect (longer / shorter semi-axis)
# 1.17 at the knees and 1.55-3.19 at the ankles (b = A / (pi a), a = E / 2).
ellipses = _ellipses(3.5)
# Up to aspect 8: the evolute iteration nearest_point used before was 1e-4 m off at aspect 7;
# its Newton solve agrees with dense sampling to 6e-13 m over 2,000 random cases up to aspect 8.
eccentric = _ellipses(8.0)


@SETTINGS
@given(ellipses, st.floats(-math.pi, math.pi, **fin), st.floats(1.0001, 4.0, **fin))
def test_nearest_point_matches_dense_sampling(e, ang, scale):
    x, z = _outside(e, ang, scale)
    qx, qz, dist = nearest_point(e, x, z)
    sx, sz, sd = _dense(e, x, z)
    assert abs(dist - sd) < 1e-6
    assert math.hypot(qx - sx, qz - sz) < 1e-4 or abs(dist - sd) < 1e-9  # same point unless a tie
    assert abs(_inside(e, qx, qz) - 1.0) < 1e-6  # on the boundary
    assert dist == pytest.approx(math.hypot(x - qx, z - qz), abs=1e-12)


@SETTINGS
@given(ellipses, st.floats(-1, 1, **fin), st.floats(-1, 1, **fin))
def test_nearest_point_random_points(e, x, z):
    qx, qz, dist = nearest_point(e, x, z)
    if _inside(e, x, z) <= 1.0:
        assert (qx, qz, dist) == (x, z, 0.0)
    else:
        _, _, sd = _dense(e, x, z)
        assert abs(dist - sd) < 1e-6
        assert dist > 0.0


@SETTINGS
@given(eccentric, st.floats(-math.pi, math.pi, **fin), st.floats(1.0001, 4.0, **fin))
def test_nearest_point_eccentric_ellipses_as_exact_as_round_ones(e, ang, scale):
    x, z = _outside(e, ang, scale)
    qx, qz, dist = nearest_point(e, x, z)
    _, _, sd = _dense(e, x, z)
    assert abs(dist - sd) < 1e-9  # as test_nearest_point_matches_dense_sampling's round ones
    assert abs(_inside(e, qx, qz) - 1.0) < 1e-6  # still exactly on the boundary


def test_nearest_point_on_the_packaged_profiles_ellipses(profile):
    # every K the corrector can build from the packaged profile, points all round
    rng = np.random.default_rng(7)
    for level in (profile.knee, profile.ankle):
        table = ETable(level)
        for theta in np.linspace(0, math.pi, 13):
            e = region_from_pair(0.2 * math.cos(theta), 0.2 * math.sin(theta), 0.0, 0.0, 1.0, 0.0, table)
            for _ in range(8):
                ang, r = rng.uniform(-math.pi, math.pi), rng.uniform(0.3, 1.0)
                x, z = e.cx + r * math.cos(ang), e.cz + r * math.sin(ang)
                _, _, dist = nearest_point(e, x, z)
                if _inside(e, x, z) > 1.0:
                    assert abs(dist - _dense(e, x, z)[2]) < 1e-8


def test_nearest_point_axis_cases():
    e = Ellipse(0.0, 0.0, 1.0, 0.0, 0.3, 0.1)
    assert nearest_point(e, 0.5, 0.0) == pytest.approx((0.3, 0.0, 0.2), abs=1e-9)
    assert nearest_point(e, 0.0, -0.4) == pytest.approx((0.0, -0.1, 0.3), abs=1e-9)
    assert nearest_point(e, 0.1, 0.05) == (0.1, 0.05, 0.0)
    # rotated 90 degrees and moved: the major axis along z
    e = Ellipse(1.0, 2.0, 0.0, 1.0, 0.3, 0.1)
    assert nearest_point(e, 1.0, 2.5) == pytest.approx((1.0, 2.3, 0.2), abs=1e-9)


def test_body_theta():
    assert body_theta(1.0, 0.0, 1.0, 0.0) == pytest.approx(0.0)
    assert body_theta(0.0, 1.0, 1.0, 0.0) == pytest.approx(math.pi / 2)  # forward = +Z for lateral +X
    assert body_theta(0.0, 1.0, 0.0, 1.0) == pytest.approx(0.0)
    assert body_theta(1.0, 0.0, 0.0, 1.0) == pytest.approx(-math.pi / 2)


levels = st.builds(
    lambda e, ax: LevelRegion(np.array(e), np.array(ax)),
    st.lists(st.floats(0.15, 0.6, **fin), min_size=2, max_size=36),
    st.tuples(st.floats(0.05, 0.25, **fin), st.floats(0.05, 0.25, **fin)),
)
xz = st.floats(-0.8, 0.8, **fin)


@SETTINGS
@given(levels, xz, xz, xz, xz, st.floats(-math.pi, math.pi, **fin))
def test_region_from_pair(level, lx, lz, rx, rz, heading):
    latx, latz = math.cos(heading), math.sin(heading)
    table = ETable(level)
    e = region_from_pair(lx, lz, rx, rz, latx, latz, table)
    assert (e.cx, e.cz) == pytest.approx((0.5 * (lx + rx), 0.5 * (lz + rz)), abs=1e-12)
    theta = body_theta(lx - rx, lz - rz, latx, latz)
    assert e.a == pytest.approx(0.5 * float(level.E(theta)), abs=1e-12)
    assert math.pi * e.a * e.b == pytest.approx(level.area_m2, rel=1e-12)
    assert math.hypot(e.ux, e.uz) == pytest.approx(1.0, abs=1e-12)
    sep = math.hypot(lx - rx, lz - rz)
    if sep > 1e-9:
        # major axis along the segment joining them
        assert abs(e.ux * (lz - rz) - e.uz * (lx - rx)) < 1e-9 * max(1.0, sep)
        # both joints inside their own K iff separation <= E(θ), as separation_excess_batch says
        pos = np.zeros((1, 11, 3))
        pos[0, 2] = [lx, 0.5, lz]
        pos[0, 7] = [rx, 0.5, rz]
        excess = separation_excess_batch(pos, 2, 7, np.array([[latx, 0.0, latz]]), level)[0]
        assert excess == pytest.approx(0.5 * (sep - float(level.E(theta))), abs=1e-12)
        in_l, in_r = _inside(e, lx, lz), _inside(e, rx, rz)
        assert in_l == pytest.approx(in_r, rel=1e-9, abs=1e-12)
        if abs(excess) > 1e-9:
            assert (in_l <= 1.0) == (excess <= 0.0) == (sep <= float(level.E(theta)))
            # nearest_point agrees: distance = excess outside, 0 inside
            _, _, dist = nearest_point(e, lx, lz)
            assert dist == pytest.approx(max(0.0, excess), abs=1e-9)


def test_region_from_coincident_pair_uses_lateral():
    level = LevelRegion(np.full(4, 0.3), np.array([0.2, 0.1]))
    e = region_from_pair(0.2, 0.1, 0.2, 0.1, 0.0, 1.0, ETable(level))
    assert (e.ux, e.uz) == (0.0, 1.0)
    assert e.a == pytest.approx(0.15)
    assert e.b == pytest.approx(0.2 * 0.1 / 0.15)


def test_separation_excess_batch_directional():
    # E = 0.2 laterally, 0.4 forward; a 0.3 m gap is outside side by side, inside one ahead
    level = LevelRegion(np.array([0.2, 0.4]), np.array([0.1, 0.1]))
    pos = np.zeros((2, 11, 3))
    pos[0, 3, 0], pos[0, 8, 0] = 0.15, -0.15
    pos[1, 3, 2], pos[1, 8, 2] = 0.15, -0.15
    lat = np.tile([1.0, 0.0, 0.0], (2, 1))
    np.testing.assert_allclose(separation_excess_batch(pos, 3, 8, lat, level), [0.05, -0.05], atol=1e-12)
    # turn the body by 90 degrees: the roles swap
    lat = np.tile([0.0, 0.0, 1.0], (2, 1))
    np.testing.assert_allclose(separation_excess_batch(pos, 3, 8, lat, level), [-0.05, 0.05], atol=1e-12)


def test_reach_table_agrees_with_vectorised_reach(profile):
    from kitsuke.correction.region import ReachTable

    theta = np.linspace(-10, 10, 2001)
    for lv in ("knee", "ankle"):
        reach = profile.level(lv).reach
        for sd in "lr":
            t = ReachTable(reach, sd)
            np.testing.assert_allclose([t(x) for x in theta], reach.R(sd, theta), atol=1e-12)


def test_reach_excess_is_distance_beyond_R(profile):
    from kitsuke.correction.region import reach_excess_batch

    reach = profile.knee.reach
    pos = np.zeros((3, 11, 3))
    lateral = np.tile([1.0, 0.0, 0.0], (3, 1))
    hip = 6  # right hip slot
    pos[:, hip] = [-0.09, 0.9, 0.0]
    forward = float(reach.R("r", np.pi / 2))
    for i, extra in enumerate((-0.02, 0.0, 0.05)):
        pos[i, 7] = pos[i, hip] + [0.0, -0.4, forward + extra]  # right knee, straight ahead of its hip
    np.testing.assert_allclose(reach_excess_batch(pos, 7, hip, lateral, reach, "r"), [-0.02, 0.0, 0.05], atol=1e-12)
    # mirrored: each leg's 180° is out to its own side (the right leg toward -X, the left toward +X)
    pos = np.zeros((2, 11, 3))
    lateral = np.tile([1.0, 0.0, 0.0], (2, 1))
    pos[:, 6], pos[:, 1] = [-0.09, 0.9, 0.0], [0.09, 0.9, 0.0]
    for s, hip, knee, out_x in (("r", 6, 7, -1.0), ("l", 1, 2, 1.0)):
        out_R = float(reach.R(s, np.pi if s == "r" else 0.0))  # body θ of straight out
        assert out_R == pytest.approx(reach.R_m[s][18])  # its φ = 180° entry
        pos[0, knee] = pos[0, hip] + [out_x * out_R, -0.4, 0.0]  # straight out, at R
        pos[1, knee] = pos[1, hip] + [-out_x * 0.05, -0.4, 0.0]  # 5 cm inward: the bridged half
        inward = 0.5 * (reach.R_m[s][0] + reach.R_m[s][-1])
        np.testing.assert_allclose(reach_excess_batch(pos, knee, hip, lateral, reach, s), [0.0, 0.05 - inward],
                                   atol=1e-12, err_msg=s)


def test_reach_table_straight_behind_the_hip_is_its_last_value(profile):
    """θ = −π/2 is the end of the swept arc (x = π exactly): the table's last value, not an
    IndexError one past it."""
    from kitsuke.correction.region import ReachTable

    for lv in ("knee", "ankle"):
        reach = profile.level(lv).reach
        for sd in "lr":
            t = ReachTable(reach, sd)
            assert t(-math.pi / 2) == pytest.approx(float(reach.R(sd, -math.pi / 2)), abs=1e-12)
            assert t(-math.pi / 2) == pytest.approx(t.values[-1], abs=1e-12)


@pytest.mark.parametrize("ang", [0.0, 0.7, 2.0, 4.5])
def test_a_point_just_inside_is_its_own_nearest_point(ang):
    """A point at 0.995 of the way to the boundary is inside: returned as it is, at distance 0."""
    e = Ellipse(0.5, -0.2, math.cos(0.3), math.sin(0.3), 0.3, 0.1)
    u, v = 0.995 * e.a * math.cos(ang), 0.995 * e.b * math.sin(ang)
    x, z = e.cx + u * e.ux - v * e.uz, e.cz + u * e.uz + v * e.ux
    assert nearest_point(e, x, z) == (x, z, 0.0)
