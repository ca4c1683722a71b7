"""Small vector operations the per-frame code calls many times on a few vectors at a time."""

from __future__ import annotations

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3) cross products of ``a`` and ``b`` (..., 3), broadcast, in their units multiplied.

    ``np.cross``'s products and differences written out, so the same to the bit: its
    axis handling took 45 µs a call on one pair of vectors here (``pelvis_frames`` 116 µs
    a pose with it, 82 without; the cloth steps call it several times a frame).
    """
    a, b = np.asarray(a), np.asarray(b)
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)
