"""The provisional profile: the geometric tube model checked by hand, its invariants, the shipped file."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, replace
from importlib import resources

import numpy as np
import pytest
from scipy.integrate import quad

from kitsuke.correction.profile import LEVELS, profile_from_json
from kitsuke.correction.provisional import KimonoMeasures, provisional_profile

M = KimonoMeasures()

# By hand, size M (metres). Knee tube P = 0.92 + 0.06 = 0.98; E_lat = (0.98 * 1.03 - 2 pi 0.055) / 2
# = (1.0094 - 0.3455752) / 2. Ankle tube P = 0.98 * 0.9 = 0.882; E_lat = (0.90846 - 2 pi 0.035) / 2
# = (0.90846 - 0.2199115) / 2; forward the hem parts by 0.3 (1.38 - 0.882) = 0.1494.
KNEE_E_M = 0.3319124
ANKLE_E_LAT_M = 0.3442743
ANKLE_E_FWD_M = 0.4936743
# Ramanujan with b = 0.75 a: P = pi a (5.25 - sqrt(3.75 * 3.25)) = pi a 1.7589400
KNEE_AXES_M = (0.98 / (math.pi * 1.7589400), 0.75 * 0.98 / (math.pi * 1.7589400))


def _shipped() -> dict:
    ref = resources.files("kitsuke.correction").joinpath("data", "provisional_komon_M.json")
    return json.loads(ref.read_text(encoding="utf-8"))


def ellipse_perimeter_m(a: float, b: float) -> float:
    """Arc length of the ellipse (a cos t, b sin t), by quadrature (not Ramanujan)."""
    return quad(lambda t: math.hypot(a * math.sin(t), b * math.cos(t)), 0.0, 2.0 * math.pi, epsabs=1e-12)[0]


@pytest.fixture(scope="module")
def prov():
    return provisional_profile()


def test_measures_of_a_komon_M():
    """The sewn hem is twice (後幅 + 前幅 + 衽幅) = 2 (0.30 + 0.24 + 0.15) = 1.38 m."""
    assert M.sewn_hem_m == pytest.approx(1.38)
    assert replace(M, overlap_panel_m=0.10).sewn_hem_m == pytest.approx(1.28)


def test_E_by_hand_at_knee_and_ankle(prov):
    """Knees: a circle of E_lat (no parting). Ankles: E_lat side by side, E_lat + parting one before the other."""
    np.testing.assert_allclose(prov.knee.E_m, KNEE_E_M, atol=1e-7)
    assert prov.ankle.E_m[0] == pytest.approx(ANKLE_E_LAT_M, abs=1e-7)
    assert prov.ankle.E_m[18] == pytest.approx(ANKLE_E_FWD_M, abs=1e-7)  # theta = 90 deg
    # the polar ellipse 1/E^2 = cos^2/E_lat^2 + sin^2/E_fwd^2, at 45 deg (node 9 of 36)
    at45 = 1.0 / math.sqrt(0.5 / ANKLE_E_LAT_M**2 + 0.5 / ANKLE_E_FWD_M**2)
    assert prov.ankle.E_m[9] == pytest.approx(at45, abs=1e-7)
    assert float(prov.ankle.E(math.radians(45.0))) == pytest.approx(at45, abs=1e-7)


def test_rest_ellipse_has_the_tube_perimeter_and_aspect(prov):
    """K's rest ellipse: semi-axes in ratio 0.75, perimeter the tube's (quadrature, to 1e-4), area pi a b."""
    np.testing.assert_allclose(prov.knee.rest_semi_axes_m, KNEE_AXES_M, rtol=1e-6)
    for level, perim in ((prov.knee, 0.98), (prov.ankle, 0.882)):
        a, b = level.rest_semi_axes_m
        assert b / a == pytest.approx(M.aspect)
        assert ellipse_perimeter_m(a, b) == pytest.approx(perim, rel=1e-4)
        assert level.area_m2 == pytest.approx(math.pi * a * b)
    # a round tube: Ramanujan is exact, radius P / 2 pi
    round_tube = provisional_profile(replace(M, aspect=1.0))
    np.testing.assert_allclose(round_tube.knee.rest_semi_axes_m, 0.98 / (2 * math.pi), rtol=1e-9)


@pytest.mark.parametrize("n_theta", [36, 12, 7])
def test_E_positive_symmetric_and_periodic(n_theta):
    """E > 0 on a grid of n_theta over [0, pi); mirror-symmetric about 90 deg (E_m[k] = E_m[n - k]);
    period pi; at the ankles rising from lateral to forward."""
    p = provisional_profile(n_theta=n_theta)
    for lv in LEVELS:
        e = p.level(lv).E_m
        assert e.shape == (n_theta,) and np.all(e > 0)
        np.testing.assert_allclose(e[1:], e[1:][::-1], atol=1e-12)
        theta = np.linspace(-4.0, 4.0, 101)
        np.testing.assert_allclose(p.level(lv).E(theta + math.pi), p.level(lv).E(theta), atol=1e-12)
    ankle = p.ankle.E_m
    half = ankle[: n_theta // 2 + 1]
    assert np.all(np.diff(half) > 0)
    assert ankle.min() == pytest.approx(ANKLE_E_LAT_M, abs=1e-7)


def test_lengths_scale_E_and_K_alike():
    """Every length doubled (stretch, taper, parting, aspect unchanged): E and the semi-axes double."""
    lengths = {k: 2 * v for k, v in asdict(M).items() if k.endswith("_m")}
    big, base = provisional_profile(replace(M, **lengths)), provisional_profile()
    for lv in LEVELS:
        np.testing.assert_allclose(big.level(lv).E_m, 2 * base.level(lv).E_m, rtol=1e-12)
        np.testing.assert_allclose(big.level(lv).rest_semi_axes_m, 2 * base.level(lv).rest_semi_axes_m, rtol=1e-9)


def test_thicker_legs_and_wider_hips_move_E_the_right_way(prov):
    """A thicker knee leaves less of the tube: E shrinks by pi times the extra radius; wider hips widen it."""
    thick = provisional_profile(replace(M, knee_radius_m=M.knee_radius_m + 0.01))
    np.testing.assert_allclose(prov.knee.E_m - thick.knee.E_m, math.pi * 0.01, atol=1e-12)
    wide = provisional_profile(replace(M, hip_girth_m=1.00))
    assert np.all(wide.knee.E_m > prov.knee.E_m) and np.all(wide.ankle.rest_semi_axes_m > prov.ankle.rest_semi_axes_m)
    # more of the hem's overlap parting: only the ankles, only forward
    loose = provisional_profile(replace(M, part_fraction=0.5))
    np.testing.assert_array_equal(loose.knee.E_m, prov.knee.E_m)
    assert loose.ankle.E_m[0] == pytest.approx(prov.ankle.E_m[0])
    assert loose.ankle.E_m[18] == pytest.approx(ANKLE_E_LAT_M + 0.5 * (1.38 - 0.882), abs=1e-7)


def test_labelled_provisional_with_its_measures_and_no_reach(prov):
    """Marked provisional everywhere it is recorded; the measures used are in its provenance."""
    assert prov.provisional is True and prov.name == "komon-M-provisional"
    assert "PROVISIONAL" in prov.provenance["note"] and "not cloth simulation" in prov.provenance["method"]
    assert prov.provenance["measures"] == asdict(M)
    assert prov.provenance["garment"] == "komon" and prov.provenance["body"] == "M"  # as its name says
    assert prov.knee.reach is None and prov.ankle.reach is None
    other = provisional_profile(replace(M, ease_m=0.08))
    assert other.provenance["measures"]["ease_m"] == 0.08


def test_shipped_file_is_the_model_at_its_own_measures():
    """provisional_komon_M.json: E at each listed theta is the hand formula on its recorded measures,
    and it loads to what the module computes (to the file's 9 decimals)."""
    data = _shipped()
    m = KimonoMeasures(**data["provenance"]["measures"])
    assert m == M
    theta = np.radians(data["theta_deg"])
    knee_p, ankle_p = m.hip_girth_m + m.ease_m, (m.hip_girth_m + m.ease_m) * m.hem_taper
    for lv, perim, r, parting in (("knee", knee_p, m.knee_radius_m, 0.0),
                                  ("ankle", ankle_p, m.ankle_radius_m, m.part_fraction * (m.sewn_hem_m - ankle_p))):
        e_lat = (perim * (1 + m.stretch_limit) - 2 * math.pi * r) / 2
        e_fwd = e_lat + parting
        expected = 1 / np.sqrt(np.cos(theta) ** 2 / e_lat**2 + np.sin(theta) ** 2 / e_fwd**2)
        np.testing.assert_allclose(data["levels"][lv]["E_m"], expected, atol=1e-9)
    loaded, computed = profile_from_json(data, "provisional_komon_M.json"), provisional_profile(m)
    assert loaded.name == computed.name and loaded.provisional
    for lv in LEVELS:
        np.testing.assert_allclose(loaded.level(lv).E_m, computed.level(lv).E_m, atol=5e-10)
        np.testing.assert_allclose(loaded.level(lv).rest_semi_axes_m, computed.level(lv).rest_semi_axes_m, atol=5e-10)
        assert data["levels"][lv]["rest_ellipse"]["area_m2"] == pytest.approx(computed.level(lv).area_m2, abs=5e-10)


def test_legs_too_thick_for_the_tube_are_refused():
    """Ankles of radius 0.15 m need 2 pi 0.15 = 0.94 m of a 0.91 m tube: no separation is possible.

    Before the fix the negative E_lat was squared away: the profile said the ankles
    might stand 1.7 cm apart side by side.
    """
    with pytest.raises(ValueError, match=r"ankle.*radius 0\.15"):
        provisional_profile(replace(M, ankle_radius_m=0.15))
    with pytest.raises(ValueError, match="knee"):
        provisional_profile(replace(M, hip_girth_m=0.2))


def test_hem_narrower_than_the_tube_is_refused():
    """Panels of 2 (0.1 + 0.1 + 0.1) = 0.6 m cannot wrap the 0.98 m knee tube: the fronts cannot overlap."""
    with pytest.raises(ValueError, match=r"sewn hem 0\.60 m"):
        provisional_profile(replace(M, back_width_m=0.1, front_width_m=0.1, overlap_panel_m=0.1))
