"""What a corrector returns, and the interface every corrector shares."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from kitsuke.core.lower_body import LowerBody

# Order of the four rotated joints in ``rotvec_rad``.
ROTATED = ("hip_l", "hip_r", "knee_l", "knee_r")


@dataclass(frozen=True)
class FrameCorrection:
    """One corrected pose.

    Attributes
    ----------
    positions_m
        (11, 3) corrected canonical positions, metres.
    rotvec_rad
        (4, 3) world-frame rotation vectors applied at hip_l, hip_r, knee_l,
        knee_r (axis times angle, rad); zero where untouched. A knee's
        rotation pivots on the knee after its thigh's rotation.
    needed
        The frame needed the corrector: the input pose was outside K at the
        knees or (after the thigh step) the ankles, or beyond a leg's reach,
        or a running correction still turned it (a kept target, a let-go
        leg easing back).
    unreachable
        (2,) per level (knee, ankle): no angle put the target inside; the closest was taken.
    """

    positions_m: np.ndarray
    rotvec_rad: np.ndarray
    needed: bool
    unreachable: np.ndarray


@dataclass(frozen=True)
class CorrectionResult:
    """A corrected clip: the per-frame fields of ``FrameCorrection`` stacked.

    Attributes
    ----------
    method
        The corrector's name.
    positions_m
        (F, 11, 3) corrected positions.
    rotvec_rad
        (F, 4, 3) rotation vectors, order ``ROTATED``.
    needed
        (F,) bool.
    unreachable
        (F, 2) bool.
    """

    method: str
    positions_m: np.ndarray
    rotvec_rad: np.ndarray
    needed: np.ndarray
    unreachable: np.ndarray

    @property
    def changed(self) -> np.ndarray:
        """(F,) bool: frames where any rotation was applied."""
        return np.any(self.rotvec_rad != 0.0, axis=(1, 2))

    @property
    def angles_rad(self) -> np.ndarray:
        """(F, 4) rotation angle per rotated joint."""
        return np.linalg.norm(self.rotvec_rad, axis=2)


def checked_pose(positions_m: np.ndarray) -> np.ndarray:
    """``positions_m`` as a float (11, 3) array of finite metres, or a ValueError saying what it is
    (a corrector's ``step``: (1, 11, 3) raised IndexError, NaN "cannot convert float NaN to integer")."""
    pose = np.asarray(positions_m, dtype=float)
    if pose.shape != (11, 3):
        raise ValueError(f"a pose must be (11, 3) metres (the lower body's slots), got shape {pose.shape}")
    if not np.isfinite(pose).all():
        raise ValueError("a pose must be finite metres; it has NaN or infinity")
    return pose


class Corrector(Protocol):
    """Shared interface: a stateful stream (``step``) and a whole clip (``correct``)."""

    name: str

    def reset(self) -> None:
        """Forget the previous frame (start a new stream)."""

    def step(self, positions_m: np.ndarray) -> FrameCorrection:
        """Correct one pose, (11, 3) metres, given the poses stepped before."""

    def correct(self, lower: LowerBody) -> CorrectionResult:
        """Correct a whole clip from a fresh state (same result as stepping it)."""


def stack(method: str, frames: list[FrameCorrection]) -> CorrectionResult:
    """Stack per-frame corrections into a clip result."""
    return CorrectionResult(
        method=method,
        positions_m=np.stack([f.positions_m for f in frames]),
        rotvec_rad=np.stack([f.rotvec_rad for f in frames]),
        needed=np.array([f.needed for f in frames], dtype=bool),
        unreachable=np.stack([f.unreachable for f in frames]),
    )
