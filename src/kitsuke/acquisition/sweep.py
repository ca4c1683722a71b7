"""Measuring E(θ) at one level and one direction: pose, settle, judge, bisect.

The offline half of the method (METHOD.md, "Offline: two constraint
regions"). For a direction θ in the body frame the right leg is moved, the
left one standing, so that the left joint minus the right one, in the floor
plane, is s (cos θ', sin θ') along (lateral, forward): the thigh swung about
the hip for the knees (the leg kept straight), the shank about the knee for
the ankles. θ' is the uncrossed representative of the line θ ∈ [0°, 180°):
θ' = θ up to 90° (the right leg out to the side, then behind), θ − 180°
above (the right leg in front). The cloth starts settled on the standing
body, follows the leg there over ``move_s`` and holds it for ``hold_s``;
the pose *breaks* when, during the hold, a leg point lies outside the skirt
by more than ``outside_tol_m``, the skirt's strain passes the fabric's
limit, or a step is unstable. Bisection on s finds the largest separation
that does not break.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from kitsuke.cloth.body import CAPSULE, CollisionBody, body_measures
from kitsuke.cloth.garment import Garment
from kitsuke.cloth.simulation import ClothSimulation, SolverSettings
from kitsuke.core.body_pose import KP, BodyPose, body_pose_from_lower
from kitsuke.core.lower_body import lower_body_from_motion
from kitsuke.core.mapping import find_mapping
from kitsuke.core.motion import Motion
from kitsuke.experiment.paper_motions import standard_skeleton

# level -> (pivot, joint, joints turned about the pivot, joints carried along unturned)
LEVEL_JOINTS = {"knee": ("hip", "knee", ("knee",), ("ankle", "toe")), "ankle": ("knee", "ankle", ("ankle", "toe"), ())}
CRITERIA = ("none", "outside", "strain", "unstable")


@dataclass(frozen=True)
class SweepSettings:
    """How each pose is judged and searched (SI units).

    Attributes
    ----------
    outside_tol_m
        A leg point farther than this outside the skirt breaks it.
    strain_factor
        The skirt's strain may reach ``strain_factor`` x the fabric's limit.
    move_s, hold_s, judge_s
        Seconds to move the leg to the pose and to hold it there; the last
        ``judge_s`` of the hold are judged (the cloth has settled by then).
    bisection_steps
        Halvings of the search interval.
    min_gap_m
        Closest the two joints may come (leg surfaces just apart).
    mesh
        Mesh resolution options (``skirt_rows``, ``skirt_cols``, ...).
    """

    outside_tol_m: float = 0.01
    strain_factor: float = 1.0
    move_s: float = 0.5
    hold_s: float = 0.6
    judge_s: float = 0.2
    bisection_steps: int = 7
    min_gap_m: float = 0.02
    mesh: tuple[tuple[str, int], ...] = ()

    def to_dict(self) -> dict:
        d = asdict(self)
        d["mesh"] = dict(self.mesh)
        return d


DEFAULT_SWEEP = SweepSettings()


def standing_keypoints(leg_length_m: float) -> np.ndarray:
    """(17, 3) a standing body whose leg (hip to ankle) is ``leg_length_m``, feet on the floor."""
    sk = standard_skeleton()
    rot = np.broadcast_to(np.eye(3), (1, sk.n_joints, 3, 3)).copy()
    motion = Motion(sk, rot, sk.offsets_m[None].copy(), 1.0 / 30.0)
    lower = lower_body_from_motion(motion, find_mapping(sk, "standard skeleton"))
    pos = motion.positions_m()
    upper = {r: pos[:, sk.index(n)] for r, n in (
        ("chest", "Spine1"), ("neck", "Neck"), ("shoulder_l", "LeftArm"), ("shoulder_r", "RightArm"),
        ("elbow_l", "LeftForeArm"), ("elbow_r", "RightForeArm"), ("wrist_l", "LeftHand"), ("wrist_r", "RightHand"))}
    kp = body_pose_from_lower(lower, upper).keypoints_m[0]
    leg = np.linalg.norm(kp[KP["knee_l"]] - kp[KP["hip_l"]]) + np.linalg.norm(kp[KP["ankle_l"]] - kp[KP["knee_l"]])
    floor = np.array([kp[0, 0], kp[:, 1].min(), kp[0, 2]])
    return floor + (kp - floor) * (leg_length_m / leg)


def theta_prime_rad(theta_rad: float) -> float:
    """The uncrossed representative of line direction θ ∈ [0, π): in (−π/2, π/2]."""
    return theta_rad if theta_rad <= 0.5 * math.pi + 1e-12 else theta_rad - math.pi


def leg_rotation(stand: np.ndarray, level: str, theta_rad: float, separation_m: float) -> Rotation | None:
    """Rotation of the right thigh (knee) or shank (ankle) giving that separation; None if out of reach."""
    pivot_name, joint_name, _, _ = LEVEL_JOINTS[level]
    pivot, joint = stand[KP[f"{pivot_name}_r"]], stand[KP[f"{joint_name}_r"]]
    other = stand[KP[f"{joint_name}_l"]]
    tp = theta_prime_rad(theta_rad)
    # stand's body frame: lateral +X, forward +Z (standard skeleton)
    target = other - separation_m * np.array([math.cos(tp), 0.0, math.sin(tp)])
    length = np.linalg.norm(joint - pivot)
    horizontal = np.hypot(target[0] - pivot[0], target[2] - pivot[2])
    if horizontal > 0.98 * length:
        return None
    target[1] = pivot[1] - math.sqrt(length**2 - horizontal**2)
    rot, _ = Rotation.align_vectors([target - pivot], [joint - pivot])
    return rot


def posed(stand: np.ndarray, level: str, rot: Rotation, share: float) -> np.ndarray:
    """(17, 3) ``stand`` with the right leg turned ``share`` (0..1) of the way by ``rot``."""
    pivot_name, joint_name, turned, carried = LEVEL_JOINTS[level]
    out = stand.copy()
    pivot = stand[KP[f"{pivot_name}_r"]]
    r = Rotation.from_rotvec(share * rot.as_rotvec())
    for name in turned:
        out[KP[f"{name}_r"]] = pivot + r.apply(stand[KP[f"{name}_r"]] - pivot)
    shift = out[KP[f"{joint_name}_r"]] - stand[KP[f"{joint_name}_r"]]
    for name in carried:  # the shank keeps hanging straight down below the knee
        out[KP[f"{name}_r"]] = stand[KP[f"{name}_r"]] + shift
    return out


@dataclass(frozen=True)
class Judgement:
    """One pose tried: did it break, by which criterion, and the worst figures during the hold."""

    separation_m: float
    broke: bool
    criterion: str
    leg_outside_m: float
    max_strain: float


def judge(
    garment: Garment, stand: np.ndarray, level: str, theta_rad: float, separation_m: float,
    settings: SweepSettings, body: str = "M", keep: bool = False,
) -> tuple[Judgement, np.ndarray | None]:
    """Simulate the move to one pose and judge the hold; the last vertices too if ``keep``."""
    rot = leg_rotation(stand, level, theta_rad, separation_m)
    if rot is None:
        return Judgement(separation_m, True, "reach", math.nan, math.nan), None
    pose = BodyPose(stand[None], np.ones(len(KP), dtype=bool), 1.0 / 30.0)
    sim = ClothSimulation.build(garment, pose, body=body, settings=SolverSettings(), **dict(settings.mesh))
    n_move = max(1, round(settings.move_s * 30))
    for k in range(1, n_move + 1):
        share = 0.5 - 0.5 * math.cos(math.pi * k / n_move)
        d = sim.step(posed(stand, level, rot, share), 1.0 / 30.0)
    final = posed(stand, level, rot, 1.0)
    worst_out, worst_strain, unstable = 0.0, 0.0, not d.stable
    n_hold = max(1, round(settings.hold_s * 30))
    n_judge = min(n_hold, max(1, round(settings.judge_s * 30)))
    for k in range(n_hold):
        d = sim.step(final, 1.0 / 30.0)
        unstable |= not d.stable
        if k >= n_hold - n_judge:
            worst_out = max(worst_out, d.leg_outside_m)
            worst_strain = max(worst_strain, d.max_strain)
    if unstable:
        criterion = "unstable"
    elif worst_out > settings.outside_tol_m:
        criterion = "outside"
    elif worst_strain > settings.strain_factor * garment.stretch_limit:
        criterion = "strain"
    else:
        criterion = "none"
    j = Judgement(separation_m, criterion != "none", criterion, worst_out, worst_strain)
    return j, (sim.positions_m.copy() if keep else None)


@dataclass(frozen=True)
class DirectionResult:
    """E at one level and direction, with the search's record.

    Attributes
    ----------
    level, theta_deg
        Which sample of the profile.
    E_m
        Largest separation that did not break (the search's lower end).
    criterion
        What broke the smallest breaking separation tried (``reach``: none
        broke up to the bone's reach).
    at_minimum
        The smallest separation tried already broke: E is that floor, not a
        separation known to hold.
    tried
        Every judgement, in order.
    """

    level: str
    theta_deg: float
    E_m: float
    criterion: str
    at_minimum: bool
    tried: tuple[Judgement, ...]


def sweep_direction(
    garment: Garment, level: str, theta_deg: float, body: str = "M", settings: SweepSettings = DEFAULT_SWEEP,
) -> DirectionResult:
    """Bisection for E at one level and direction on body preset ``body``.

    The search runs from the two legs' surfaces ``min_gap_m`` apart up to
    the moved bone's reach. Deterministic: same input, same E.
    """
    cb = CollisionBody.from_measures(body_measures(body))
    stand = standing_keypoints(cb.measures.leg_length_m)
    theta = math.radians(theta_deg)
    radius = cb.radii_m[CAPSULE["thigh_r" if level == "knee" else "shank_r"]]
    lo = 2.0 * radius + settings.min_gap_m
    pivot_name, joint_name, _, _ = LEVEL_JOINTS[level]
    reach = np.linalg.norm(stand[KP[f"{joint_name}_r"]] - stand[KP[f"{pivot_name}_r"]])
    hi = lo + reach
    tried = []
    j, _ = judge(garment, stand, level, theta, lo, settings, body)
    tried.append(j)
    if j.broke:
        return DirectionResult(level, theta_deg, lo, j.criterion, True, tuple(tried))
    criterion = "reach"
    for _ in range(settings.bisection_steps):
        mid = 0.5 * (lo + hi)
        j, _ = judge(garment, stand, level, theta, mid, settings, body)
        tried.append(j)
        if j.broke:
            hi, criterion = mid, j.criterion
        else:
            lo = mid
    return DirectionResult(level, theta_deg, lo, criterion, False, tuple(tried))
