"""Write a correction back into a skeleton's joint rotations.

The corrector works on canonical positions and returns, per frame, world
rotations applied at each thigh (pivot: hip) and shank (pivot: knee, after
the thigh's). On the source skeleton that is a change of the local rotation
of the hip joint and the knee joint only (and, given the floor fix, of the
root's height and of the ankle joint of a foot turned toe up):

    L_hip'   = P_hip^T  D_hip  P_hip  L_hip          (P: parent's world rotation)
    L_knee'  = P'_knee^T D_knee P'_knee L_knee,    P'_knee = D_hip P_knee
    L_ankle' = P'_ankle^T D_foot P'_ankle L_ankle,  P'_ankle = D_knee D_hip P_ankle
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from kitsuke.core.mapping import LowerBodyMapping
from kitsuke.core.motion import Motion
from kitsuke.correction.floor import FloorFix
from kitsuke.correction.result import ROTATED, CorrectionResult


def corrected_joints(mapping: LowerBodyMapping) -> dict[str, int]:
    """Role -> skeleton joint index of the joints a correction may rotate."""
    return {role: mapping.joints[role] for role in ROTATED}


def apply_to_motion(
    motion: Motion, mapping: LowerBodyMapping, result: CorrectionResult, floor: FloorFix | None = None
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
    floor
        The corrected feet kept above the floor (``floor_fix_for``): the root raised by its
        ``lift_m``, each ankle joint turned by its ``foot_rotvec_rad``; None: neither.
    """
    if result.rotvec_rad.shape[0] != motion.n_frames:
        raise ValueError("correction and motion differ in frame count")
    world, _ = motion.world_transforms()
    parents = motion.skeleton.parents
    local = motion.local_rotations.copy()
    eye = np.eye(3)
    for n, side in enumerate("lr"):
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
        d_k = np.broadcast_to(eye, (motion.n_frames, 3, 3)).copy()
        d_k[on_k] = Rotation.from_rotvec(rv_k[on_k]).as_matrix()
        if on_k.any():
            p = d_h[on_k] @ world[on_k, parents[k]]
            local[on_k, k] = np.swapaxes(p, 1, 2) @ d_k[on_k] @ p @ motion.local_rotations[on_k, k]
        on_a = floor.turned[:, n] if floor is not None else np.zeros(motion.n_frames, dtype=bool)
        if floor is not None and on_a.any():
            a = mapping.joints[f"ankle_{side}"]
            p = d_k[on_a] @ d_h[on_a] @ world[on_a, parents[a]]  # the ankle's parent is below the knee
            d_a = Rotation.from_rotvec(floor.foot_rotvec_rad[on_a, n]).as_matrix()
            local[on_a, a] = np.swapaxes(p, 1, 2) @ d_a @ p @ motion.local_rotations[on_a, a]
    fixed = motion.with_rotations(local)
    if floor is not None and floor.lifted.any():
        trans = motion.local_translations_m.copy()
        for root in np.flatnonzero(parents < 0):
            trans[:, root, 1] += floor.lift_m
        fixed = replace(fixed, local_translations_m=trans)
    return fixed


def floor_fix_for(motion: Motion, mapping: LowerBodyMapping, result: CorrectionResult) -> FloorFix:
    """The floor lift and the feet's turns of ``result``, corrected from ``motion``: see
    ``correction.floor.floor_fix``."""
    from kitsuke.core.lower_body import lower_body_from_motion
    from kitsuke.correction.floor import floor_fix

    return floor_fix(lower_body_from_motion(motion, mapping), result.positions_m)
