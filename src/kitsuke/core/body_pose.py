"""The whole-body keypoints that the cloth stage dresses: legs, torso, arms.

The correction works on the lower body only (``lower_body.py``); the kimono
also needs the torso and the arms (the obi, the collar, the sleeves). A
``BodyPose`` holds 17 keypoints per frame in metres, Y up (``KEYPOINTS``).
Any source produces it: a BVH through the naming families below, or, in the
live issue, image landmarks. Upper-body joints a skeleton lacks are placed
from the pelvis frame (arms hanging), and marked absent in ``present``.
Where the source knows the pelvis's own orientation (a BVH's pelvis joint),
the pose carries its up (``pelvis_up``): the skirt hangs from the obi at the
pelvis, which pitches less than the trunk when the spine bends forward, and
more when a high kick tilts it back under an upright trunk.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from kitsuke.core.lower_body import ANKLE, HIP, KNEE, TOE, LowerBody
from kitsuke.core.mapping import SIDE_SPELLINGS, LowerBodyMapping, name_key
from kitsuke.core.motion import Motion
from kitsuke.core.skeleton import Skeleton
from kitsuke.core.vectors import cross

KEYPOINTS = (
    "pelvis",
    "hip_l", "hip_r", "knee_l", "knee_r", "ankle_l", "ankle_r", "toe_l", "toe_r",
    "chest", "neck",
    "shoulder_l", "shoulder_r", "elbow_l", "elbow_r", "wrist_l", "wrist_r",
)
KP = {name: i for i, name in enumerate(KEYPOINTS)}

# Upper-body role -> candidate joint names per naming family ({Side}, {S}, {s}
# as in ``mapping.FAMILIES``). The first candidate present wins.
UPPER_FAMILIES: dict[str, dict[str, tuple[str, ...]]] = {
    "cgspeed/mixamo": {
        # CMU's (cgspeed) Neck sits on Spine1, at the chest (zero OFFSET): its Neck1 is the neck
        "chest": ("Spine2", "Spine1"), "neck": ("Neck1", "Neck"),
        "shoulder": ("{Side}Arm",), "elbow": ("{Side}ForeArm",), "wrist": ("{Side}Hand",),
    },
    "daz": {
        "chest": ("chestUpper", "chest"), "neck": ("neckLower", "neck"),
        "shoulder": ("{s}ShldrBend", "{s}Shldr"), "elbow": ("{s}ForearmBend", "{s}ForeArm"),
        "wrist": ("{s}Hand",),
    },
    "character-creator": {
        "chest": ("CC_Base_Spine02",), "neck": ("CC_Base_NeckTwist01",),
        "shoulder": ("CC_Base_{S}_Upperarm",), "elbow": ("CC_Base_{S}_Forearm",),
        "wrist": ("CC_Base_{S}_Hand",),
    },
    "bandai": {
        "chest": ("Chest",), "neck": ("Neck",),
        "shoulder": ("UpperArm_{S}",), "elbow": ("LowerArm_{S}",), "wrist": ("Hand_{S}",),
    },
    # the leg families mapping.FAMILIES has beyond these: Rigify and MakeHuman, Unreal's mannequin
    # (UE5's spine_05, UE4's spine_03), Unity's humanoid and Xsens (T8), Genesis 9, CMU's ASF
    "blender": {
        "chest": ("spine.003", "chest"), "neck": ("spine.004", "neck"),
        "shoulder": ("upper_arm.{S}",), "elbow": ("forearm.{S}",), "wrist": ("hand.{S}",),
    },
    "unreal": {
        "chest": ("spine_05", "spine_03"), "neck": ("neck_01",),
        "shoulder": ("upperarm_{s}",), "elbow": ("lowerarm_{s}",), "wrist": ("hand_{s}",),
    },
    "unity/xsens": {
        "chest": ("UpperChest", "Chest", "T8"), "neck": ("Neck",),
        "shoulder": ("{Side}UpperArm",), "elbow": ("{Side}LowerArm", "{Side}ForeArm"), "wrist": ("{Side}Hand",),
    },
    "daz-genesis9": {
        "chest": ("spine4", "spine3"), "neck": ("neck1",),
        "shoulder": ("{s}_upperarm",), "elbow": ("{s}_forearm",), "wrist": ("{s}_hand",),
    },
    "cmu-asf": {
        "chest": ("thorax", "upperback"), "neck": ("lowerneck",),
        "shoulder": ("{s}humerus",), "elbow": ("{s}radius",), "wrist": ("{s}wrist",),
    },
    "3dsmax-biped": {  # its Bip01 prefix dropped (mapping.name_key)
        "chest": ("Spine2", "Spine1"), "neck": ("Neck",),
        "shoulder": ("{S} UpperArm", "{S}_UpperArm"), "elbow": ("{S} Forearm", "{S}_Forearm"),
        "wrist": ("{S} Hand", "{S}_Hand"),
    },
}
SIDED = ("shoulder", "elbow", "wrist")
UPPER_KEYPOINTS = KEYPOINTS[KP["chest"]:]  # the trunk and arms: what a source may give, else placed
# A clip's lowest foot point stands, on its median frame, 0.11 m above Y = 0 at most on the shared
# clips (-0.01 on the paper's motions); further off than this, its floor is where it stands.
FLOOR_OFF_M = 0.25


def feet_height_m(keypoints_m: np.ndarray) -> float:
    """Where a clip's feet stand, metres up: the median over the frames of the lowest toe or
    ankle of keypoints (F, 17, 3)."""
    feet = [KP[f"{j}_{s}"] for j in ("toe", "ankle") for s in "lr"]
    return float(np.median(np.asarray(keypoints_m)[:, feet, 1].min(axis=1)))


def floor_framed_m(keypoints_m: np.ndarray) -> float:
    """The floor a picture of a clip frames, metres up: Y = 0 (the project's floor), or where its
    feet stand (``feet_height_m``) when that is more than ``FLOOR_OFF_M`` off it; keypoints
    (F, 17, 3)."""
    low = feet_height_m(keypoints_m)
    return 0.0 if abs(low) <= FLOOR_OFF_M else low


@dataclass(frozen=True)
class BodyPose:
    """Whole-body keypoints over a clip.

    Attributes
    ----------
    keypoints_m
        (F, 17, 3) positions, metres, Y up, order ``KEYPOINTS``.
    present
        (17,) bool: which keypoints the source really has (others placed).
    frame_time_s
        Seconds between frames.
    pelvis_up
        (F, 3) unit vectors, the pelvis's own up (``pelvis_up_from_motion``),
        or None where the source does not know it: then the trunk's axis,
        pelvis to neck, stands for it (``waist_frames``).
    """

    keypoints_m: np.ndarray
    present: np.ndarray
    frame_time_s: float
    pelvis_up: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.keypoints_m.ndim != 3 or self.keypoints_m.shape[1:] != (len(KEYPOINTS), 3):
            raise ValueError(f"keypoints_m must be (F, {len(KEYPOINTS)}, 3), got {self.keypoints_m.shape}")
        if self.pelvis_up is not None and self.pelvis_up.shape != (self.keypoints_m.shape[0], 3):
            raise ValueError(f"pelvis_up must be ({self.keypoints_m.shape[0]}, 3), got {self.pelvis_up.shape}")
        bad = ~np.isfinite(self.keypoints_m).all(axis=(1, 2))
        if bad.any():  # it reached the cloth as "legs nan m long (a clip read in the wrong units?)"
            raise ValueError(f"keypoints_m must be finite; frame {int(np.argmax(bad))} is not")

    @property
    def n_frames(self) -> int:
        """Number of frames F."""
        return self.keypoints_m.shape[0]

    def up_at(self, frame: int) -> np.ndarray | None:
        """(3,) the pelvis's up on ``frame``, or None (the trunk's axis stands for it)."""
        return None if self.pelvis_up is None else self.pelvis_up[frame]

    def _frames(self, which: slice, frame_time_s: float) -> BodyPose:
        """The frames ``which`` of every per-frame field, ``frame_time_s`` apart."""
        up = None if self.pelvis_up is None else self.pelvis_up[which]
        return replace(self, keypoints_m=self.keypoints_m[which], frame_time_s=frame_time_s, pelvis_up=up)

    def every(self, stride: int) -> BodyPose:
        """Every ``stride``-th frame (the first kept), its frame time ``stride`` times as long."""
        return self._frames(slice(None, None, stride), self.frame_time_s * stride)

    def first(self, n_frames: int | None) -> BodyPose:
        """The first ``n_frames`` frames (all of them for None)."""
        return self if n_frames is None else self._frames(slice(None, n_frames), self.frame_time_s)


def find_upper_joints(skeleton: Skeleton) -> dict[str, int]:
    """Role (``chest``, ``neck``, ``shoulder_l`` ...) -> joint index, best family; may be partial."""
    index = {name_key(n): i for i, n in enumerate(skeleton.names)}
    best: dict[str, int] = {}
    for patterns in UPPER_FAMILIES.values():
        found: dict[str, int] = {}
        for part, candidates in patterns.items():
            sides = SIDE_SPELLINGS.items() if part in SIDED else [("", {"Side": "", "S": "", "s": ""})]
            for side, subs in sides:
                for pattern in candidates:
                    j = index.get(pattern.format(**subs).lower())
                    if j is not None:
                        found[f"{part}_{side}" if side else part] = j
                        break
        if len(found) > len(best):
            best = found
    return best


def pelvis_frames(hip_l_m: np.ndarray, hip_r_m: np.ndarray, up_hint: np.ndarray | None = None) -> np.ndarray:
    """(F, 3, 3) rotation matrices, columns (lateral, up, forward) of the pelvis.

    Parameters
    ----------
    hip_l_m, hip_r_m
        (F, 3) hip positions, metres.
    up_hint
        (F, 3) a direction near the body's up (pelvis to neck: ``waist_frames``); world up if None.
    """
    lat = hip_l_m - hip_r_m
    lat = lat / np.maximum(np.linalg.norm(lat, axis=-1, keepdims=True), 1e-9)
    up = np.broadcast_to(np.array([0.0, 1.0, 0.0]), lat.shape) if up_hint is None else up_hint
    up = up - np.sum(up * lat, axis=-1, keepdims=True) * lat
    n = np.linalg.norm(up, axis=-1, keepdims=True)
    up = np.where(n > 1e-6, up / np.maximum(n, 1e-9), np.array([0.0, 1.0, 0.0]))
    fwd = cross(lat, up)
    return np.stack([lat, up, fwd], axis=-1)


def waist_frames(keypoints_m: np.ndarray, pelvis_up: np.ndarray | None = None) -> np.ndarray:
    """(..., 3, 3) the waist frame of poses (..., 17, 3): columns (lateral, up, forward), the
    lateral from the right hip to the left, the up along ``pelvis_up`` (..., 3) where the
    source knows it (``BodyPose.pelvis_up``), else along the whole trunk, pelvis to neck.

    The pelvis's own up where known: in a side arabesque the trunk pitches 34° forward and
    the CC rig's pelvis joint 9°; an obi ring pitched with the trunk lifted the back hem off
    the standing calf, 5 cm on every seed of input noise (docs/NOTEBOOK.md, "How far the
    cloth's figures move"). Else pelvis to neck, not to chest: the chest keypoint follows the
    spine's curve, which on the Character Creator rig leans 17° forward of the hips while the
    neck is 5° forward (the arabesque's first frame); an obi ring tilted with it held the
    skirt slanting back off the shins (README, "Cloth").
    """
    k = np.asarray(keypoints_m, dtype=float)
    flat = k.reshape(-1, k.shape[-2], 3)
    if pelvis_up is None:
        hint = flat[:, KP["neck"]] - flat[:, KP["pelvis"]]
    else:
        hint = np.asarray(pelvis_up, dtype=float).reshape(-1, 3)
    frames = pelvis_frames(flat[:, KP["hip_l"]], flat[:, KP["hip_r"]], hint)
    return frames.reshape(k.shape[:-2] + (3, 3))


#: Frames with the trunk within this of vertical calibrate the pelvis joint's up, degrees.
UPRIGHT_DEG = 15.0


def pelvis_joint(skeleton: Skeleton, mapping: LowerBodyMapping) -> int | None:
    """The pelvis joint: the nearest common ancestor of the two hip (thigh) joints; None when
    they have none (a user's map that puts a hip on the root)."""
    right = int(skeleton.parents[mapping.joints["hip_r"]])
    j = int(skeleton.parents[mapping.joints["hip_l"]])
    while j >= 0 and not skeleton.is_ancestor(j, right):
        j = int(skeleton.parents[j])
    return j if j >= 0 else None


def pelvis_up_from_motion(motion: Motion, mapping: LowerBodyMapping, keypoints_m: np.ndarray) -> np.ndarray | None:
    """(F, 3) the pelvis joint's up (None without a pelvis joint: ``pelvis_joint``).

    The direction, fixed in the joint's own frame, that the trunk (pelvis to neck of
    ``keypoints_m`` (F, 17, 3)) takes on the frames where it stands within ``UPRIGHT_DEG``
    of vertical (median; every frame if none does), carried by the joint's world rotation.
    On upright frames it stays near the trunk's axis (a median 0.9° apart on the bow, 6.2°
    on the side arabesque). Where the spine bends it follows the pelvis (the thighs' common
    parent: CMU and Bandai ``Hips``, Daz ``hip``, Character Creator ``CC_Base_Pelvis``):
    forward less than the trunk in a bow or an arabesque, back more than it in a high kick
    (the leg-above-hip clip's pelvis 37° back while its trunk stands 3° back).
    """
    joint = pelvis_joint(motion.skeleton, mapping)
    if joint is None:
        return None
    rot, _ = motion.world_transforms()
    r = rot[:, joint]  # (F, 3, 3)
    trunk = keypoints_m[:, KP["neck"]] - keypoints_m[:, KP["pelvis"]]
    trunk = trunk / np.maximum(np.linalg.norm(trunk, axis=1, keepdims=True), 1e-9)
    upright = trunk[:, 1] >= np.cos(np.radians(UPRIGHT_DEG))
    if not upright.any():
        upright[:] = True
    local = np.median(np.einsum("fji,fj->fi", r[upright], trunk[upright]), axis=0)  # R^T trunk
    local /= max(float(np.linalg.norm(local)), 1e-9)
    return np.einsum("fij,j->fi", r, local)


# Placement of absent upper keypoints in the pelvis frame (lateral, up, forward),
# metres: a standing adult of 1.6 m, arms hanging 15° out from the body.
_PLACED = {
    "chest": (0.0, 0.32, 0.0), "neck": (0.0, 0.52, 0.0),
    "shoulder_l": (0.18, 0.48, 0.0), "shoulder_r": (-0.18, 0.48, 0.0),
    "elbow_l": (0.25, 0.21, 0.0), "elbow_r": (-0.25, 0.21, 0.0),
    "wrist_l": (0.31, -0.03, 0.03), "wrist_r": (-0.31, -0.03, 0.03),
}


def body_pose_from_lower(lower: LowerBody, upper_m: dict[str, np.ndarray] | None = None) -> BodyPose:
    """Whole-body keypoints from a (corrected) lower body plus any upper joints.

    Parameters
    ----------
    lower
        Lower-body positions (F, 11, 3), metres.
    upper_m
        Role -> (F, 3) positions for the upper keypoints the source has.
    """
    upper_m = upper_m or {}
    p = lower.positions_m
    f = p.shape[0]
    kp = np.zeros((f, len(KEYPOINTS), 3))
    present = np.ones(len(KEYPOINTS), dtype=bool)
    kp[:, KP["pelvis"]] = p[:, 0]
    for s in "lr":
        kp[:, KP[f"hip_{s}"]] = p[:, HIP[s]]
        kp[:, KP[f"knee_{s}"]] = p[:, KNEE[s]]
        kp[:, KP[f"ankle_{s}"]] = p[:, ANKLE[s]]
        kp[:, KP[f"toe_{s}"]] = p[:, TOE[s]]
        present[KP[f"toe_{s}"]] = bool(lower.present[TOE[s]])
    hint = upper_m["chest"] - kp[:, 0] if "chest" in upper_m else None
    frames = pelvis_frames(kp[:, KP["hip_l"]], kp[:, KP["hip_r"]], hint)
    for role, local in _PLACED.items():
        if role in upper_m:
            kp[:, KP[role]] = upper_m[role]
        else:
            kp[:, KP[role]] = kp[:, 0] + frames @ np.array(local)
            present[KP[role]] = False
    return BodyPose(kp, present, lower.frame_time_s)


def body_pose_from_motion(motion: Motion, lower: LowerBody, mapping: LowerBodyMapping | None = None) -> BodyPose:
    """Whole-body keypoints: ``lower`` (raw or corrected) plus the motion's upper joints, and,
    given the motion's ``mapping``, its pelvis joint's up (``pelvis_up_from_motion``; the
    correction rotates the thighs only, so the raw pelvis is the corrected one's)."""
    joints = find_upper_joints(motion.skeleton)
    pos = motion.positions_m() if joints else None
    upper = {role: pos[:, j] for role, j in joints.items()} if pos is not None else {}
    pose = body_pose_from_lower(lower, upper)
    if mapping is None:
        return pose
    return replace(pose, pelvis_up=pelvis_up_from_motion(motion, mapping, pose.keypoints_m))


def legs_straightened(keypoints_m: np.ndarray, bone_lengths_m: dict[tuple[str, str], float] | None = None) -> np.ndarray:
    """(17, 3) the same body standing straight: legs hanging from the hips, toes forward.

    Parameters
    ----------
    keypoints_m
        (17, 3) one pose, order ``KEYPOINTS``, metres.
    bone_lengths_m
        Thigh, shank and foot lengths keyed by (parent, child) keypoint names
        (``("hip_l", "knee_l")``...); read off ``keypoints_m`` where absent.

    Returns
    -------
    keypoints_m
        (17, 3) a copy: knees and ankles straight below the hips, toes
        forward along the pelvis heading and 26° down; the rest unchanged.
    """
    kp = np.array(keypoints_m, dtype=float)
    fwd = pelvis_frames(kp[None, KP["hip_l"]], kp[None, KP["hip_r"]], None)[0][:, 2]
    down = np.array([0.0, -1.0, 0.0])
    lengths = bone_lengths_m or {}
    for s in "lr":
        bones = ((f"hip_{s}", f"knee_{s}"), (f"knee_{s}", f"ankle_{s}"), (f"ankle_{s}", f"toe_{s}"))
        thigh, shank, foot = (lengths.get(b, float(np.linalg.norm(kp[KP[b[1]]] - kp[KP[b[0]]]))) for b in bones)
        kp[KP[f"knee_{s}"]] = kp[KP[f"hip_{s}"]] + thigh * down
        kp[KP[f"ankle_{s}"]] = kp[KP[f"knee_{s}"]] + shank * down
        toe = 0.9 * fwd + 0.44 * down  # the foot 26° down from level
        kp[KP[f"toe_{s}"]] = kp[KP[f"ankle_{s}"]] + foot * toe / np.linalg.norm(toe)
    return kp
