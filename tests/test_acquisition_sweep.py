"""The sweep: poses along θ, judging, bisection; 0.9 E holds and 1.1 E breaks (coarse mesh)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kitsuke.acquisition.sweep import (
    SweepSettings,
    judge,
    leg_rotation,
    posed,
    standing_keypoints,
    sweep_direction,
    theta_prime_rad,
)
from kitsuke.cloth.garment import load_garment
from kitsuke.core.body_pose import KP

COARSE = SweepSettings(mesh=(("skirt_rows", 16), ("skirt_cols", 36), ("sleeve_cols", 5), ("sleeve_drop_rows", 5)))


def test_theta_prime_keeps_the_legs_uncrossed():
    assert theta_prime_rad(0.0) == 0.0
    assert theta_prime_rad(math.pi / 2) == pytest.approx(math.pi / 2)
    assert theta_prime_rad(math.radians(135)) == pytest.approx(math.radians(-45))


@pytest.mark.parametrize("level", ["knee", "ankle"])
@pytest.mark.parametrize("theta_deg", [0.0, 60.0, 90.0, 150.0])
def test_pose_has_the_requested_separation_and_bone_lengths(level, theta_deg):
    stand = standing_keypoints(0.81)
    rot = leg_rotation(stand, level, math.radians(theta_deg), 0.25)
    kp = posed(stand, level, rot, 1.0)
    d = kp[KP[f"{level}_l"]] - kp[KP[f"{level}_r"]]
    tp = theta_prime_rad(math.radians(theta_deg))
    np.testing.assert_allclose([d[0], d[2]], [0.25 * math.cos(tp), 0.25 * math.sin(tp)], atol=1e-9)
    for a, b in (("hip_r", "knee_r"), ("knee_r", "ankle_r")):
        assert np.linalg.norm(kp[KP[a]] - kp[KP[b]]) == pytest.approx(np.linalg.norm(stand[KP[a]] - stand[KP[b]]))
    np.testing.assert_array_equal(kp[KP["ankle_l"]], stand[KP["ankle_l"]])  # the other leg stands


def test_out_of_reach_is_none():
    assert leg_rotation(standing_keypoints(0.81), "ankle", 0.0, 2.0) is None


@pytest.mark.parametrize("level, theta_deg", [("ankle", 0.0), ("knee", 0.0), ("ankle", 90.0)])
def test_below_E_holds_and_above_E_breaks(level, theta_deg):
    garment = load_garment("komon")
    r = sweep_direction(garment, level, theta_deg, "M", COARSE)
    assert not r.at_minimum, r
    stand = standing_keypoints(0.81)
    below, _ = judge(garment, stand, level, math.radians(theta_deg), 0.9 * r.E_m, COARSE)
    above, _ = judge(garment, stand, level, math.radians(theta_deg), 1.1 * r.E_m, COARSE)
    assert not below.broke, below
    assert above.broke, above
