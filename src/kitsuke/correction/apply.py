"""Write a correction back into a skeleton's joint rotations.

The corrector works on canonical positions and returns, per frame, world
rotations applied at each thigh (pivot: hip) and shank (pivot: knee, after
the thigh's). On the source skeleton that is a change of the local rotation
of the hip joint and the knee joint only (and, given a floor lift, of the
root's height):

    L_hip'  = P_hip^T  D_hip  P_hip  L_hip          (P: parent's world rotation)
    L_knee' = P'_knee^T D_knee P'_knee L_knee,   P'_knee = D_hip P_knee
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from kitsuke.core.mapping import LowerBodyMapping
from kitsuke.core.motion import Motion
from kitsuke.correction.result import ROTATED, CorrectionResult


def corrected_joints(mapping: LowerBodyMapping) -> dict[str, int]:
    """Role -> skeleton joint index of the joints a correction may rotate."""
    return {role: mapping.joints[role] for role in ROTATED}


def apply_to_motion(
    motion: Motion, mapping: LowerBodyMapping, result: CorrectionResult, lift_m: np.ndarray | None = None
) -> Motion:
    """The motion with the correction's rotations applied; other joints and frames untouched.

    Parameters
    ----------
    motion
        The raw motion the correction was computed from.
    mapping
        Its lower-body mapping.
    result
        The correction (F frames, as the motion).
    lift_m
        (F,) metres to raise the root on each frame (``correction.floor.floor_lift_m``: the
        corrected feet kept above the floor); None: not raised.
    """
    if result.rotvec_rad.shape[0] != motion.n_frames:
        raise ValueError("correction and motion differ in frame count")
    world, _ = motion.world_transforms()
    parents = motion.skeleton.parents
    local = motion.local_rotations.copy()
    eye = np.eye(3)
    for side in "lr":
        h = mapping.joints[f"hip_{side}"]
        k = mapping.joints[f"knee_{side}"]
        rv_h = result.rotvec_rad[:, ROTATED.index(f"hip_{side}")]
        rv_k = result.rotvec_rad[:, ROTATED.index(f"knee_{side}")]
        on_h = np.any(rv_h != 0.0, axis=1)
        on_k = np.any(rv_k != 0.0, axis=1)
        d_h = np.broadcast_to(eye, (motion.n_frames, 3, 3)).copy()
        d_h[on_h] = Rotation.from_rotvec(rv_h[on_h]).as_matrix()
        if on_h.any():
            p = world[on_h, parents[h]] if parents[h] >= 0 else np.broadcast_to(eye, (on_h.sum(), 3, 3))
            local[on_h, h] = np.swapaxes(p, 1, 2) @ d_h[on_h] @ p @ motion.local_rotations[on_h, h]
        if on_k.any():
            p = d_h[on_k] @ world[on_k, parents[k]]
            d_k = Rotation.from_rotvec(rv_k[on_k]).as_matrix()
            local[on_k, k] = np.swapaxes(p, 1, 2) @ d_k @ p @ motion.local_rotations[on_k, k]
    fixed = motion.with_rotations(local)
    if lift_m is not None and np.any(lift_m):
        trans = motion.local_translations_m.copy()
        for root in np.flatnonzero(parents < 0):
            trans[:, root, 1] += lift_m
        fixed = replace(fixed, local_translations_m=trans)
    return fixed


def lift_for(motion: Motion, mapping: LowerBodyMapping, result: CorrectionResult) -> np.ndarray:
    """(F,) the floor lift (metres) of ``result``, corrected from ``motion``: see ``floor_lift_m``."""
    from kitsuke.core.lower_body import lower_body_from_motion
    from kitsuke.correction.floor import floor_lift_m

    return floor_lift_m(lower_body_from_motion(motion, mapping).positions_m, result.positions_m)
