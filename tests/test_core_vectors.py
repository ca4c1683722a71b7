"""The written-out cross product: np.cross's values to the bit, broadcast as it broadcasts."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.core.vectors import cross


@pytest.mark.parametrize("shape_a, shape_b", [((3,), (3,)), ((50, 3), (50, 3)), ((7, 1, 3), (4, 3)), ((1, 3), (3,))])
def test_cross_is_np_cross_to_the_bit(shape_a, shape_b):
    rng = np.random.default_rng(7)
    a, b = rng.normal(size=shape_a) * 1e3, rng.normal(size=shape_b) * 1e-3
    got = cross(a, b)
    assert got.shape == np.cross(a, b).shape
    np.testing.assert_array_equal(got, np.cross(a, b))


def test_cross_is_right_handed():
    x, y = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    np.testing.assert_array_equal(cross(x, y), [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(cross(y, x), [0.0, 0.0, -1.0])
