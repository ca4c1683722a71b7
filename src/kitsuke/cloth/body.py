"""The collision body: capsules around the skeleton, sized from body measurements.

Capsules (``CAPSULES``): pelvis (across the hips), thighs, shanks, feet,
torso, upper arms and forearms. The thigh, calf and waist radii come from
girths (radius = girth / 2π), the pelvis's from the hip circumference, and
the feet's and arms' are fixed sizes scaled with height (``radii_m``): of a
preset (S, M, L) or of given measurements, optionally scaled so that the
preset's leg length matches the motion's own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from kitsuke.core.body_pose import KP, BodyPose, waist_frames
from kitsuke.errors import KitsukeInputError

# name, keypoint a, keypoint b, which girth sets the radius
CAPSULES = (
    ("pelvis", "hip_r", "hip_l", "hip"),
    ("thigh_l", "hip_l", "knee_l", "thigh"),
    ("thigh_r", "hip_r", "knee_r", "thigh"),
    ("shank_l", "knee_l", "ankle_l", "calf"),
    ("shank_r", "knee_r", "ankle_r", "calf"),
    ("foot_l", "ankle_l", "toe_l", "foot"),
    ("foot_r", "ankle_r", "toe_r", "foot"),
    ("torso", "pelvis", "neck", "waist"),
    ("upper_arm_l", "shoulder_l", "elbow_l", "arm"),
    ("upper_arm_r", "shoulder_r", "elbow_r", "arm"),
    ("forearm_l", "elbow_l", "wrist_l", "forearm"),
    ("forearm_r", "elbow_r", "wrist_r", "forearm"),
)
CAPSULE = {c[0]: i for i, c in enumerate(CAPSULES)}
LEG_CAPSULES = tuple(CAPSULE[n] for n in ("thigh_l", "thigh_r", "shank_l", "shank_r"))
_A = np.array([KP[c[1]] for c in CAPSULES])
_B = np.array([KP[c[2]] for c in CAPSULES])


@dataclass(frozen=True)
class BodyMeasures:
    """Body measurements, metres.

    Attributes
    ----------
    name
        Preset name or ``"custom"``.
    height_m, leg_length_m
        Standing height; hip joint to ankle along the leg.
    hip_m, waist_m, thigh_m, calf_m
        Circumferences (hip at the widest, waist, thigh half way down (one
        capsule stands for the whole thigh, which tapers to the knee), calf).
    """

    name: str
    height_m: float
    leg_length_m: float
    hip_m: float
    waist_m: float
    thigh_m: float
    calf_m: float

    def radii_m(self) -> dict[str, float]:
        """Capsule radius per girth name, metres."""
        two_pi = 2.0 * math.pi
        return {
            "hip": 0.105 * self.hip_m / 0.92,
            "thigh": self.thigh_m / two_pi,
            "calf": self.calf_m / two_pi,
            "foot": 0.035 * self.height_m / 1.6,
            "waist": self.waist_m / two_pi,
            "arm": 0.042 * self.height_m / 1.6,
            "forearm": 0.033 * self.height_m / 1.6,
        }

    def scaled(self, factor: float) -> BodyMeasures:
        """Every length times ``factor``."""
        if not factor > 0:
            raise ValueError(f"scale factor must be positive, got {factor}")
        return replace(
            self,
            height_m=self.height_m * factor, leg_length_m=self.leg_length_m * factor,
            hip_m=self.hip_m * factor, waist_m=self.waist_m * factor,
            thigh_m=self.thigh_m * factor, calf_m=self.calf_m * factor,
        )


#: Leg lengths (hip to ankle, metres) a body is dressed at: a small child to a very tall adult.
LEG_LENGTH_RANGE_M = (0.3, 1.5)

BODY_PRESETS = {
    "S": BodyMeasures("S", 1.50, 0.76, 0.86, 0.64, 0.43, 0.33),
    "M": BodyMeasures("M", 1.60, 0.81, 0.92, 0.68, 0.46, 0.35),
    "L": BodyMeasures("L", 1.70, 0.86, 0.98, 0.74, 0.49, 0.37),
}


def body_measures(name: str = "M") -> BodyMeasures:
    """A preset: ``S``, ``M`` or ``L``."""
    if name not in BODY_PRESETS:
        raise KitsukeInputError(f"--body {name}", f"unknown body preset (one of {', '.join(BODY_PRESETS)})")
    return BODY_PRESETS[name]


def pose_leg_length_m(pose: BodyPose) -> float:
    """Median hip-knee-ankle length over frames and both legs, metres."""
    k = pose.keypoints_m
    lengths = [
        np.linalg.norm(k[:, KP[f"knee_{s}"]] - k[:, KP[f"hip_{s}"]], axis=1)
        + np.linalg.norm(k[:, KP[f"ankle_{s}"]] - k[:, KP[f"knee_{s}"]], axis=1)
        for s in "lr"
    ]
    return float(np.median(np.concatenate(lengths)))


@dataclass(frozen=True)
class CollisionBody:
    """Capsules of one body: radii fixed, endpoints from each pose.

    Attributes
    ----------
    measures
        The measurements the radii come from.
    radii_m
        (C,) radius per capsule, order ``CAPSULES``.
    """

    measures: BodyMeasures
    radii_m: np.ndarray

    @classmethod
    def from_measures(cls, measures: BodyMeasures) -> CollisionBody:
        """The capsules of ``measures``, each radius from its girth."""
        r = measures.radii_m()
        return cls(measures, np.array([r[c[3]] for c in CAPSULES]))

    @classmethod
    def for_pose(cls, pose: BodyPose, preset: str = "M", scale_to_pose: bool = True) -> CollisionBody:
        """A preset body, scaled so that its leg length matches ``pose``'s.

        Raises
        ------
        KitsukeInputError
            When the pose's legs are not of a person's size (a clip read in the wrong units).
        """
        m = body_measures(preset)
        if scale_to_pose:
            leg = pose_leg_length_m(pose)
            if not LEG_LENGTH_RANGE_M[0] <= leg <= LEG_LENGTH_RANGE_M[1]:
                raise KitsukeInputError(
                    "pose", f"legs {leg:.3g} m long, not a person's {LEG_LENGTH_RANGE_M[0]:g}-"
                    f"{LEG_LENGTH_RANGE_M[1]:g} m (a clip read in the wrong units? see --units)")
            m = m.scaled(leg / m.leg_length_m)
        return cls.from_measures(m)

    def endpoints_m(
        self, keypoints_m: np.ndarray, pelvis_up: np.ndarray | None = None, waist: np.ndarray | None = None,
    ) -> np.ndarray:
        """(..., C, 2, 3) capsule segment endpoints for keypoints (..., 17, 3), metres.

        The pelvis capsule runs across the hips, lengthened so that its
        outline matches the hip circumference (a stadium of perimeter
        2 L + 2π r); the torso starts 10 cm above the pelvis centre, along
        the waist frame's up (``waist_frames``: ``pelvis_up`` (..., 3) where given).
        ``waist`` (..., 3, 3): that frame where the caller has built it already (the cloth's step).
        """
        k = np.asarray(keypoints_m, dtype=float)
        ends = np.stack([k[..., _A, :], k[..., _B, :]], axis=-2)
        frames = waist_frames(k, pelvis_up) if waist is None else waist
        lat, up = frames[..., 0], frames[..., 1]
        r_hip = self.radii_m[CAPSULE["pelvis"]]
        half = max(0.5 * (self.measures.hip_m - 2.0 * math.pi * r_hip) / 2.0, 0.01)
        centre = k[..., KP["pelvis"], :] - 0.02 * up
        ends[..., CAPSULE["pelvis"], 0, :] = centre - half * lat
        ends[..., CAPSULE["pelvis"], 1, :] = centre + half * lat
        ends[..., CAPSULE["torso"], 0, :] = k[..., KP["pelvis"], :] + 0.10 * up
        return ends
