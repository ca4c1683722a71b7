"""The canonical lower body that the correction works on, and the body heading.

Slots (``LOWER_JOINTS``): pelvis centre (midpoint of the hips), then per side
hip, knee, ankle, heel, toe. A slot the source lacks (heel or toe) holds a
copy of that side's ankle and is marked absent in ``present``.

Body frame: *lateral* is the floor-plane unit vector from the right hip to the
left hip, *forward* = lateral x up (Y up, right-handed). Angles θ in the body
frame are measured from lateral toward forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kitsuke.core.mapping import LowerBodyMapping
from kitsuke.core.motion import Motion

LOWER_JOINTS = (
    "pelvis",
    "hip_l", "knee_l", "ankle_l", "heel_l", "toe_l",
    "hip_r", "knee_r", "ankle_r", "heel_r", "toe_r",
)
PELVIS = 0
HIP = {"l": 1, "r": 6}
KNEE = {"l": 2, "r": 7}
ANKLE = {"l": 3, "r": 8}
HEEL = {"l": 4, "r": 9}
TOE = {"l": 5, "r": 10}
# Slots moved by a thigh rotation / a shank rotation, per side.
BELOW_HIP = {s: (KNEE[s], ANKLE[s], HEEL[s], TOE[s]) for s in "lr"}
BELOW_KNEE = {s: (ANKLE[s], HEEL[s], TOE[s]) for s in "lr"}


@dataclass(frozen=True)
class LowerBody:
    """Canonical lower-body positions over a clip.

    Attributes
    ----------
    positions_m
        (F, 11, 3) positions in metres, slots as ``LOWER_JOINTS``.
    present
        (11,) bool, which slots the source skeleton really has.
    frame_time_s
        Seconds between frames.
    """

    positions_m: np.ndarray
    present: np.ndarray
    frame_time_s: float

    def __post_init__(self) -> None:
        if self.positions_m.ndim != 3 or self.positions_m.shape[1:] != (len(LOWER_JOINTS), 3):
            raise ValueError(f"positions_m must be (F, {len(LOWER_JOINTS)}, 3), got {self.positions_m.shape}")
        bad = ~np.isfinite(self.positions_m).all(axis=(1, 2))
        if bad.any():  # a NaN went through the corrector as "cannot convert float NaN to integer"
            raise ValueError(f"positions_m must be finite; frame {int(np.argmax(bad))} is not")
        if np.shape(self.present) != (len(LOWER_JOINTS),):
            raise ValueError(f"present must be ({len(LOWER_JOINTS)},) bool, got shape {np.shape(self.present)}")
        if not (math.isfinite(self.frame_time_s) and self.frame_time_s > 0.0):
            raise ValueError(f"frame_time_s must be a positive number of seconds, got {self.frame_time_s}")

    @property
    def n_frames(self) -> int:
        """Number of frames F."""
        return int(self.positions_m.shape[0])

    def joint(self, name: str) -> np.ndarray:
        """(F, 3) positions of slot ``name``, metres."""
        return self.positions_m[:, LOWER_JOINTS.index(name)]


def lower_body_from_motion(motion: Motion, mapping: LowerBodyMapping) -> LowerBody:
    """Canonical lower body of ``motion`` (forward kinematics), metres."""
    world = motion.positions_m()
    f = motion.n_frames
    out = np.empty((f, len(LOWER_JOINTS), 3))
    present = np.zeros(len(LOWER_JOINTS), dtype=bool)
    for slot, name in enumerate(LOWER_JOINTS[1:], start=1):
        side = name[-1]
        j = mapping.joints.get(name)
        if j is None:
            out[:, slot] = world[:, mapping.joints[f"ankle_{side}"]]
        else:
            out[:, slot] = world[:, j]
            present[slot] = True
    out[:, PELVIS] = 0.5 * (out[:, HIP["l"]] + out[:, HIP["r"]])
    present[PELVIS] = True
    return LowerBody(out, present, motion.frame_time_s)


def floor_axes(
    hip_l_m: np.ndarray, hip_r_m: np.ndarray, min_width_m: float = 1e-9
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The body frame's floor-plane axes from the hips, the one rule every stage uses.

    Parameters
    ----------
    hip_l_m, hip_r_m
        (..., 3) left and right hip positions, metres.
    min_width_m
        The floor-plane hip width, metres, at or below which the heading is undefined.

    Returns
    -------
    lateral, forward, defined
        (..., 3) unit vectors with zero Y, right hip -> left hip and lateral x up (+X and +Z
        where undefined), and (...) bool, where the heading is defined.
    """
    lat = (np.asarray(hip_l_m, dtype=float) - hip_r_m) * np.array([1.0, 0.0, 1.0])
    width = np.linalg.norm(lat, axis=-1, keepdims=True)
    defined = width > min_width_m
    lat = np.where(defined, lat / np.where(defined, width, 1.0), np.array([1.0, 0.0, 0.0]))
    fwd = np.stack([-lat[..., 2], np.zeros(lat.shape[:-1]), lat[..., 0]], axis=-1)
    return lat, fwd, defined[..., 0]


def heading_frames(positions_m: np.ndarray, min_width_m: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame axes in the floor plane, per frame.

    Parameters
    ----------
    positions_m
        (F, 11, 3) canonical positions.
    min_width_m
        Below this floor-plane hip width the heading is taken as undefined
        (the pelvis on its side) and the previous frame's is kept; before any
        defined frame, lateral is +X. The stream corrector follows the same rule.

    Returns
    -------
    lateral, forward
        (F, 3) unit vectors with zero Y: right hip -> left hip, and
        lateral x up.
    """
    lat, fwd, ok = floor_axes(positions_m[:, HIP["l"]], positions_m[:, HIP["r"]], min_width_m)
    # Carry the last defined heading over undefined frames; +X (floor_axes' own) before the first.
    idx = np.where(ok, np.arange(len(ok)), -1)
    np.maximum.accumulate(idx, out=idx)
    keep = np.where(idx >= 0, idx, np.arange(len(ok)))
    return lat[keep], fwd[keep]


def heading_angle_rad(positions_m: np.ndarray) -> np.ndarray:
    """(F,) heading of (F, 11, 3) lower-body positions (metres): the forward vector's azimuth,
    atan2(f_x, f_z), radians."""
    _, fwd = heading_frames(positions_m)
    return np.arctan2(fwd[:, 0], fwd[:, 2])
