"""Motion: per-frame local joint rotations and translations; forward kinematics.

Rotation glossary (one for the whole package):
- *local rotation* of joint j: rotation matrix from j's frame to its parent's.
- *world rotation* of joint j: product of local rotations from the root down.
- Matrices act on column vectors: ``p_parent = R_local @ p_child + t_local``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from kitsuke.core.skeleton import Skeleton


@dataclass(frozen=True)
class Motion:
    """A clip on a skeleton, metres and seconds.

    Attributes
    ----------
    skeleton
        The joint hierarchy.
    local_rotations
        (F, J, 3, 3) local rotation matrices.
    local_translations_m
        (F, J, 3) translation of each joint in its parent's frame, metres: the
        rest offset, or the per-frame position channels where a joint has them
        (the root always does).
    frame_time_s
        Seconds between frames.
    """

    skeleton: Skeleton
    local_rotations: np.ndarray
    local_translations_m: np.ndarray
    frame_time_s: float

    def __post_init__(self) -> None:
        f = self.local_rotations.shape[0]
        j = self.skeleton.n_joints
        if self.local_rotations.shape != (f, j, 3, 3):
            raise ValueError(f"local_rotations must be (F, {j}, 3, 3), got {self.local_rotations.shape}")
        if self.local_translations_m.shape != (f, j, 3):
            raise ValueError(
                f"local_translations_m must be ({f}, {j}, 3), got {self.local_translations_m.shape}"
            )
        if not self.frame_time_s > 0:
            raise ValueError(f"frame_time_s must be positive, got {self.frame_time_s}")

    @property
    def n_frames(self) -> int:
        """Number of frames F."""
        return int(self.local_rotations.shape[0])

    @property
    def fps(self) -> float:
        """Frames per second, 1 / ``frame_time_s``."""
        return 1.0 / self.frame_time_s

    def world_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics, vectorised over frames.

        Returns
        -------
        rotations
            (F, J, 3, 3) world rotation of each joint.
        positions_m
            (F, J, 3) world position of each joint, metres.
        """
        return forward_kinematics(self.skeleton.parents, self.local_rotations, self.local_translations_m)

    def positions_m(self) -> np.ndarray:
        """(F, J, 3) world joint positions, metres."""
        return self.world_transforms()[1]

    def with_rotations(self, local_rotations: np.ndarray) -> Motion:
        """A copy with other local rotations (same shape)."""
        return replace(self, local_rotations=local_rotations)


def forward_kinematics(
    parents: np.ndarray, local_rotations: np.ndarray, local_translations_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (F, J, 3, 3) and positions (F, J, 3) from local ones.

    ``parents`` is (J,), parents before children, -1 for the root.
    """
    f, j = local_rotations.shape[:2]
    rot = np.empty((f, j, 3, 3))
    pos = np.empty((f, j, 3))
    for k in range(j):
        p = parents[k]
        if p < 0:
            rot[:, k] = local_rotations[:, k]
            pos[:, k] = local_translations_m[:, k]
        else:
            rot[:, k] = rot[:, p] @ local_rotations[:, k]
            pos[:, k] = pos[:, p] + np.einsum("fab,fb->fa", rot[:, p], local_translations_m[:, k])
    return rot, pos
