"""The paper's two motions (§4), generated on a standard skeleton.

- ``side_spread``: the right leg spread wide to the side (its figure 4);
- ``front_lift``: the right leg lifted high to the front (its figure 5).

Each stands still, rises smoothly (raised cosine), holds, falls back and
stands again. The skeleton uses cgspeed names, metres, facing +Z, left +X.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from kitsuke.core.motion import Motion
from kitsuke.core.skeleton import Skeleton
from kitsuke.source.bvh import BvhClip

PAPER_MOTIONS = ("side_spread", "front_lift")

_JOINTS = (
    ("Hips", -1, (0.0, 0.92, 0.0)),
    ("LeftUpLeg", 0, (0.09, -0.06, 0.0)),
    ("LeftLeg", 1, (0.0, -0.42, 0.0)),
    ("LeftFoot", 2, (0.0, -0.40, 0.0)),
    ("LeftToeBase", 3, (0.0, -0.05, 0.13)),
    ("RightUpLeg", 0, (-0.09, -0.06, 0.0)),
    ("RightLeg", 5, (0.0, -0.42, 0.0)),
    ("RightFoot", 6, (0.0, -0.40, 0.0)),
    ("RightToeBase", 7, (0.0, -0.05, 0.13)),
    ("Spine", 0, (0.0, 0.10, 0.0)),
    ("Spine1", 9, (0.0, 0.22, 0.0)),
    ("Neck", 10, (0.0, 0.22, 0.0)),
    ("Head", 11, (0.0, 0.10, 0.0)),
    ("LeftArm", 11, (0.17, -0.02, 0.0)),
    ("LeftForeArm", 13, (0.0, -0.28, 0.0)),
    ("LeftHand", 14, (0.0, -0.25, 0.0)),
    ("RightArm", 11, (-0.17, -0.02, 0.0)),
    ("RightForeArm", 16, (0.0, -0.28, 0.0)),
    ("RightHand", 17, (0.0, -0.25, 0.0)),
)


def standard_skeleton() -> Skeleton:
    """A 1.6 m standing figure in cgspeed naming (metres, Y up, facing +Z)."""
    names = tuple(n for n, _, _ in _JOINTS)
    return Skeleton(
        names,
        np.array([p for _, p, _ in _JOINTS]),
        np.array([o for _, _, o in _JOINTS]),
        {names.index(n): np.array(o) for n, o in (("Head", (0, 0.18, 0)), ("LeftHand", (0, -0.18, 0)),
                                                  ("RightHand", (0, -0.18, 0)), ("LeftToeBase", (0, 0, 0.06)),
                                                  ("RightToeBase", (0, 0, 0.06)))},
    )


def envelope(t_s: np.ndarray, rise_s: float, hold_s: float, still_s: float) -> np.ndarray:
    """0 -> 1 -> 0 raised-cosine envelope over ``t_s`` (seconds)."""
    x = np.clip((t_s - still_s) / rise_s, 0.0, 1.0)
    y = np.clip((t_s - still_s - rise_s - hold_s) / rise_s, 0.0, 1.0)
    return 0.5 * (1 - np.cos(math.pi * x)) - 0.5 * (1 - np.cos(math.pi * y))


def paper_motion(
    name: str,
    fps: float = 30.0,
    peak_deg: float | None = None,
    rise_s: float = 2.0,
    hold_s: float = 1.0,
    still_s: float = 0.5,
) -> Motion:
    """One of ``PAPER_MOTIONS`` as a Motion.

    Parameters
    ----------
    name
        ``side_spread`` (hip abduction, default peak 60°) or ``front_lift``
        (hip flexion, default peak 80°, knee bent by a quarter of it).
    fps
        Frames per second.
    peak_deg
        The largest hip angle.
    rise_s, hold_s, still_s
        Seconds rising (and falling), holding at the peak, standing at each end.
    """
    if name not in PAPER_MOTIONS:
        raise ValueError(f"unknown paper motion {name!r} (known: {', '.join(PAPER_MOTIONS)})")
    sk = standard_skeleton()
    n = round((2 * still_s + 2 * rise_s + hold_s) * fps) + 1
    t = np.arange(n) / fps
    env = envelope(t, rise_s, hold_s, still_s)
    rot = np.broadcast_to(np.eye(3), (n, sk.n_joints, 3, 3)).copy()
    hip, knee = sk.index("RightUpLeg"), sk.index("RightLeg")
    if name == "side_spread":
        peak = math.radians(60.0 if peak_deg is None else peak_deg)
        # About +Z (forward): a negative angle swings the right leg out to -X.
        rot[:, hip] = Rotation.from_rotvec(np.outer(-peak * env, [0, 0, 1])).as_matrix()
    else:
        peak = math.radians(80.0 if peak_deg is None else peak_deg)
        # About +X: a negative angle swings the leg forward (+Z); the knee bends back.
        rot[:, hip] = Rotation.from_rotvec(np.outer(-peak * env, [1, 0, 0])).as_matrix()
        rot[:, knee] = Rotation.from_rotvec(np.outer(0.25 * peak * env, [1, 0, 0])).as_matrix()
    trans = np.broadcast_to(sk.offsets_m, (n, sk.n_joints, 3)).copy()
    return Motion(sk, rot, trans, 1.0 / fps)


def paper_clip(name: str, **options: float) -> BvhClip:
    """``paper_motion(name, **options)`` as a clip, as ``read_bvh`` gives a file: the motion, a BVH
    document for export (centimetres, ZXY), the lower-body mapping found and the units.

    The root's position channels hold its whole position (not added to its OFFSET), as
    ``document_for`` writes them.
    """
    from kitsuke.core.mapping import find_mapping
    from kitsuke.sink.bvh import document_for

    motion = paper_motion(name, **options)
    doc = document_for(motion, scale_m=0.01)
    mapping = find_mapping(motion.skeleton, name)
    return BvhClip(motion, doc, mapping, "cm", 0.01, False, np.zeros(motion.skeleton.n_joints, dtype=bool))
