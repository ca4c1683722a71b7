"""Landmarks -> kitsuke's skeleton with fixed bone lengths (calibrated, then kept).

MediaPipe's metric landmarks change length from frame to frame (a shin
3-5 cm longer when the leg turns towards the camera). The cloth is cut for
one body, so the skeleton's bones are measured once, from the first frames
in view (median per bone, left and right averaged), and kept: each frame,
every bone keeps its calibrated length and points where the landmarks point
(the bone's swing rotation; twist does not move a point), from the pelvis
outwards.

The skeleton gives both views the later stages use: the correction's
canonical lower body (11 slots, ``core/lower_body.py``) and the cloth's 17
keypoints (``core/body_pose.py``). Positions are metres in the frame the
landmarks are in, MediaPipe's camera frame (y down: ``SkeletonFit.follow``
lets a bone too short to point fall along +y); ``align.py`` turns them into
kitsuke's world (Y up).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from kitsuke.core.body_pose import KEYPOINTS, KP
from kitsuke.core.lower_body import ANKLE, HEEL, HIP, KNEE, LOWER_JOINTS, PELVIS, TOE
from kitsuke.pose.mediapipe_pose import LM

# Bones of the fitted skeleton, parent -> child, from the pelvis outwards.
# "neck" and "chest" have no landmark: neck = shoulders' midpoint, chest on the
# pelvis-neck line (as the BVH skeletons place Spine2: 0.6 of the way up).
CHEST_SHARE = 0.6
BONES = (
    ("pelvis", "hip_l"), ("pelvis", "hip_r"),
    ("hip_l", "knee_l"), ("hip_r", "knee_r"), ("knee_l", "ankle_l"), ("knee_r", "ankle_r"),
    ("ankle_l", "heel_l"), ("ankle_r", "heel_r"), ("ankle_l", "toe_l"), ("ankle_r", "toe_r"),
    ("pelvis", "chest"), ("chest", "neck"),
    ("neck", "shoulder_l"), ("neck", "shoulder_r"),
    ("shoulder_l", "elbow_l"), ("shoulder_r", "elbow_r"), ("elbow_l", "wrist_l"), ("elbow_r", "wrist_r"),
)
JOINTS = ("pelvis", "chest", "neck", "hip_l", "hip_r", "knee_l", "knee_r", "ankle_l", "ankle_r",
          "heel_l", "heel_r", "toe_l", "toe_r", "shoulder_l", "shoulder_r", "elbow_l", "elbow_r",
          "wrist_l", "wrist_r")
J = {name: i for i, name in enumerate(JOINTS)}
_BONE_IDX = np.array([(J[a], J[b]) for a, b in BONES])


def joints_from_landmarks(landmarks_m: np.ndarray) -> np.ndarray:
    """(..., 19, 3) the skeleton's joints (order ``JOINTS``), metres, read off (..., 33, 3) landmarks
    (metres, in MediaPipe's camera frame: x right, y down, z away)."""
    lm = np.asarray(landmarks_m, dtype=float)
    out = np.empty(lm.shape[:-2] + (len(JOINTS), 3))
    for name, i in J.items():
        if name in LM:
            out[..., i, :] = lm[..., LM[name], :]
    out[..., J["pelvis"], :] = 0.5 * (lm[..., LM["hip_l"], :] + lm[..., LM["hip_r"], :])
    out[..., J["neck"], :] = 0.5 * (lm[..., LM["shoulder_l"], :] + lm[..., LM["shoulder_r"], :])
    out[..., J["chest"], :] = out[..., J["pelvis"], :] + CHEST_SHARE * (
        out[..., J["neck"], :] - out[..., J["pelvis"], :])
    return out


def bone_lengths_m(joints_m: np.ndarray) -> np.ndarray:
    """(..., n_bones) length of each bone of ``BONES``, metres, from (..., 19, 3) joints."""
    j = np.asarray(joints_m)
    return np.linalg.norm(j[..., _BONE_IDX[:, 1], :] - j[..., _BONE_IDX[:, 0], :], axis=-1)


@dataclass(frozen=True)
class SkeletonFit:
    """A body's calibrated bone lengths.

    Attributes
    ----------
    lengths_m
        (n_bones,) metres, order ``BONES``; left and right equal.
    frames
        How many frames the calibration used.
    """

    lengths_m: np.ndarray
    frames: int

    @classmethod
    def calibrate(cls, landmarks_m: np.ndarray) -> SkeletonFit:
        """Median bone lengths over (F, 33, 3) landmark frames, left and right averaged.

        Raises
        ------
        ValueError
            No frames, a bone with no finite length on any frame (its landmarks NaN
            throughout), or a bone under 1 mm.
        """
        lm = np.asarray(landmarks_m, dtype=float)
        if lm.ndim != 3 or lm.shape[0] == 0 or lm.shape[1:] != (33, 3):
            raise ValueError(f"landmarks_m must be (F>0, 33, 3), got {lm.shape}")
        lengths = bone_lengths_m(joints_from_landmarks(lm))
        with warnings.catch_warnings():  # an all-NaN bone is reported below
            warnings.simplefilter("ignore", RuntimeWarning)
            lengths = np.nanmedian(np.where(np.isfinite(lengths), lengths, np.nan), axis=0)
        names = [f"{a}->{b}" for a, b in BONES]
        for k, (a, b) in enumerate(BONES):
            if a.endswith("_l") or b.endswith("_l"):
                m = BONES.index((a.replace("_l", "_r"), b.replace("_l", "_r")))
                lengths[k] = lengths[m] = 0.5 * (lengths[k] + lengths[m])
        bad = [n for n, v in zip(names, lengths) if not np.isfinite(v) or v < 1e-3]
        if bad:
            raise ValueError(f"calibration: bones without a length: {', '.join(bad)}")
        return cls(lengths, int(lm.shape[0]))

    def leg_length_m(self) -> float:
        """Hip to ankle, metres."""
        return float(self.lengths_m[BONES.index(("hip_l", "knee_l"))]
                     + self.lengths_m[BONES.index(("knee_l", "ankle_l"))])

    def follow(self, landmarks_m: np.ndarray) -> np.ndarray:
        """(19, 3) joints, metres, with the calibrated lengths, pointing as (33, 3) landmarks do
        (metres, in MediaPipe's camera frame, y down: a bone too short to point falls along +y).

        The pelvis stays where the landmarks put it; a bone whose landmarks
        coincide keeps pointing straight down (+y of the camera frame).
        """
        measured = joints_from_landmarks(landmarks_m)
        out = measured.copy()
        for (a, b), length in zip(_BONE_IDX, self.lengths_m):
            d = measured[b] - measured[a]
            n = np.linalg.norm(d)
            d = d / n if n > 1e-9 else np.array([0.0, 1.0, 0.0])
            out[b] = out[a] + length * d
        return out


def lower_body_row(joints_m: np.ndarray) -> np.ndarray:
    """(11, 3) canonical lower-body slots (``LOWER_JOINTS``), metres, from (19, 3) joints."""
    out = np.empty((len(LOWER_JOINTS), 3))
    out[PELVIS] = joints_m[J["pelvis"]]
    for s in "lr":
        out[HIP[s]] = joints_m[J[f"hip_{s}"]]
        out[KNEE[s]] = joints_m[J[f"knee_{s}"]]
        out[ANKLE[s]] = joints_m[J[f"ankle_{s}"]]
        out[HEEL[s]] = joints_m[J[f"heel_{s}"]]
        out[TOE[s]] = joints_m[J[f"toe_{s}"]]
    return out


def body_keypoints(joints_m: np.ndarray, lower_m: np.ndarray | None = None) -> np.ndarray:
    """(17, 3) the cloth's keypoints (``KEYPOINTS``), metres, from (19, 3) joints.

    Parameters
    ----------
    joints_m
        The fitted skeleton.
    lower_m
        (11, 3) a corrected lower body to use instead of the skeleton's legs.
    """
    kp = np.empty((len(KEYPOINTS), 3))
    for name, i in KP.items():
        kp[i] = joints_m[J[name]]
    if lower_m is not None:
        kp[KP["pelvis"]] = lower_m[PELVIS]
        for s in "lr":
            for name, slot in (("hip", HIP), ("knee", KNEE), ("ankle", ANKLE), ("toe", TOE)):
                kp[KP[f"{name}_{s}"]] = lower_m[slot[s]]
    return kp
