"""Measuring the allowed region of one joint pair: pose, settle, judge, bisect.

The offline half of the method (METHOD.md, "Offline: two constraint
regions"). One leg is moved from the standing pose, the other standing:
the thigh swung about the hip for the knees, the shank about the knee for
the ankles. For the knees the shank keeps hanging straight down (the knee
bends), so that the ankles move with the knees and not twice as far. Each
leg is swept in turn: the kimono is wrapped left over right, so the two
are not mirror images (the right knee breaks it 9.4 cm forward, the left
16.2 cm; the left ankle 7.1 cm forward and out, the right 11.1 cm), and E
is the smaller of the two at each θ.

For each *displacement direction* φ (the floor-plane direction the moved
joint goes in, over the half circle that takes it away from the other
joint: forward (90°), straight out to its side (180°), back (270°); for
the left leg mirrored, so that 180° is out to the left) a bisection on the
distance moved finds the farthest pose that does not break. The cloth
starts settled on the standing body, follows the leg over ``move_s`` and
holds it for ``hold_s``; the pose *breaks* when, at the end of the hold, a
leg point lies outside the skirt by more than ``outside_tol_m``, the
skirt's strain passes the fabric's limit, or a step is unstable. Those
farthest poses trace the boundary of the region the left-minus-right
vector d may take, one boundary per moved leg; ``E_from_boundary`` reads
E(θ) off each along each line direction θ.

(An earlier version bisected on the separation along each line direction
θ directly. Short separations along a line pointing forward force the
moved leg inward across the other, so whole arcs of θ broke at the
smallest separation tried and E came out jagged, 13 to 26 cm; the
corrector then left 12 frames unreachable on the Daz front kick.)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import cast

import numpy as np
from scipy.spatial.transform import Rotation

from kitsuke.cloth.body import body_measures
from kitsuke.cloth.garment import Garment
from kitsuke.cloth.mesh import MeshResolution
from kitsuke.cloth.simulation import (
    SOLVER_FPS,
    SOLVER_FRAME_S,
    ClothSimulation,
    ClothState,
    SolverSettings,
)
from kitsuke.core.body_pose import KP, BodyPose, body_pose_from_lower
from kitsuke.core.lower_body import lower_body_from_motion
from kitsuke.core.mapping import find_mapping
from kitsuke.core.motion import Motion
from kitsuke.experiment.paper_motions import standard_skeleton

# level -> (pivot, joint, joints turned about the pivot, joints carried along unturned)
LEVEL_JOINTS = {"knee": ("hip", "knee", ("knee",), ("ankle", "toe")), "ankle": ("knee", "ankle", ("ankle", "toe"), ())}
CRITERIA = ("none", "outside", "strain", "unstable", "reach")  # what ends a direction; a Judgement has the first four
SIDES = ("r", "l")  # the leg moved: right, then left
# The solver the sweep runs: the clips' own, but never re-dressing a leg left out (a pose that
# breaks the kimono is what the sweep looks for; ``SolverSettings.redress_after_s``).
SWEEP_SOLVER = SolverSettings(redress_after_s=0.0)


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
        """The settings as JSON, as recorded in a profile's provenance."""
        d = asdict(self)
        d["mesh"] = dict(self.mesh)
        return d

    def mesh_options(self) -> MeshResolution:
        """``mesh`` as ``ClothSimulation.build``'s keyword arguments."""
        return cast(MeshResolution, dict(self.mesh))


DEFAULT_SWEEP = SweepSettings()


def standing_keypoints(leg_length_m: float) -> np.ndarray:
    """(17, 3) a standing body, metres, whose leg (hip to ankle) is ``leg_length_m``, feet on the
    floor, facing +Z with its left along +X (``leg_rotation`` and ``displacement_rotation``
    assume so)."""
    sk = standard_skeleton()
    rot = np.broadcast_to(np.eye(3), (1, sk.n_joints, 3, 3)).copy()
    motion = Motion(sk, rot, sk.offsets_m[None].copy(), SOLVER_FRAME_S)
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


def _check_side(side: str) -> None:
    if side not in SIDES:
        raise ValueError(f"side must be 'r' or 'l', got {side!r}")


def _floor_direction(phi_rad: float, side: str) -> np.ndarray:
    """(3,) unit floor vector of displacement direction φ for ``side``'s leg (mirrored for the left)."""
    return np.array([(1.0 if side == "r" else -1.0) * math.cos(phi_rad), 0.0, math.sin(phi_rad)])


def leg_rotation(
    stand: np.ndarray, level: str, theta_rad: float, separation_m: float, side: str = "r"
) -> Rotation | None:
    """Rotation of ``side``'s thigh (knee) or shank (ankle) putting its joint at that separation
    from the other along line direction θ (uncrossed); None if out of reach. ``stand`` (17, 3)
    metres, ``standing_keypoints``' body (facing +Z, left along +X).

    Not how the sweep searches (it moves along displacement directions, above): how a pose at a
    given fraction of E(θ) is made to check the acquired profile (the 0.9 / 1.1 E test)."""
    _check_side(side)
    _, joint_name, _, _ = LEVEL_JOINTS[level]
    tp = theta_prime_rad(theta_rad)
    # stand's body frame: lateral +X, forward +Z (standard skeleton); d = left - right
    d = separation_m * np.array([math.cos(tp), 0.0, math.sin(tp)])
    target = stand[KP[f"{joint_name}_l"]] - d if side == "r" else stand[KP[f"{joint_name}_r"]] + d
    return _rotation_to(stand, level, target, side)


def displacement_rotation(
    stand: np.ndarray, level: str, phi_rad: float, distance_m: float, side: str = "r"
) -> Rotation | None:
    """Rotation moving ``side``'s joint ``distance_m`` from where it stands, in floor direction φ
    (from lateral toward forward for the right leg, mirrored for the left: 180° is out to its
    own side); None if out of reach. ``stand`` as ``leg_rotation``'s."""
    _check_side(side)
    _, joint_name, _, _ = LEVEL_JOINTS[level]
    target = stand[KP[f"{joint_name}_{side}"]] + distance_m * _floor_direction(phi_rad, side)
    return _rotation_to(stand, level, target, side)


def _rotation_to(stand: np.ndarray, level: str, target: np.ndarray, side: str) -> Rotation | None:
    """The pivot rotation bringing ``side``'s joint's floor position to ``target`` (its height follows)."""
    pivot_name, joint_name, _, _ = LEVEL_JOINTS[level]
    pivot, joint = stand[KP[f"{pivot_name}_{side}"]], stand[KP[f"{joint_name}_{side}"]]
    target = target.copy()
    length = np.linalg.norm(joint - pivot)
    horizontal = np.hypot(target[0] - pivot[0], target[2] - pivot[2])
    if horizontal > 0.98 * length:
        return None
    target[1] = pivot[1] - math.sqrt(length**2 - horizontal**2)
    rot, _ = Rotation.align_vectors([target - pivot], [joint - pivot])
    return rot


def posed(stand: np.ndarray, level: str, rot: Rotation, share: float, side: str = "r") -> np.ndarray:
    """(17, 3) ``stand`` with ``side``'s leg turned ``share`` (0..1) of the way by ``rot``."""
    _check_side(side)
    pivot_name, joint_name, turned, carried = LEVEL_JOINTS[level]
    out = stand.copy()
    pivot = stand[KP[f"{pivot_name}_{side}"]]
    r = Rotation.from_rotvec(share * rot.as_rotvec())
    for name in turned:
        out[KP[f"{name}_{side}"]] = pivot + r.apply(stand[KP[f"{name}_{side}"]] - pivot)
    shift = out[KP[f"{joint_name}_{side}"]] - stand[KP[f"{joint_name}_{side}"]]
    for name in carried:  # the shank keeps hanging straight down below the knee
        out[KP[f"{name}_{side}"]] = stand[KP[f"{name}_{side}"]] + shift
    return out


@dataclass(frozen=True)
class Judgement:
    """One pose tried: did it break, by which criterion, and the worst figures at the end of the hold.

    Attributes
    ----------
    distance_m
        The separation or displacement asked for (``judge``'s ``label_m``), metres.
    broke, criterion
        Whether the kimono broke, and why: ``"reach"`` (the leg cannot be posed there),
        ``"unstable"`` (the solver's guard fired during the move or hold), ``"outside"`` (a
        leg point out by more than ``outside_tol_m``), ``"strain"`` (past ``strain_factor``
        times the fabric's limit), or ``"none"`` (held).
    leg_outside_m, max_strain
        Over the judged end of the hold: the deepest leg point outside the skirt, metres, and
        the largest edge strain (a share); NaN for ``"reach"``.
    """

    distance_m: float
    broke: bool
    criterion: str
    leg_outside_m: float
    max_strain: float


@dataclass(frozen=True)
class Dressed:
    """The kimono dressed and settled on the standing body, and its state then (to start each pose from)."""

    sim: ClothSimulation
    state: ClothState


def dress_standing(garment: Garment, stand: np.ndarray, settings: SweepSettings, body: str = "M") -> Dressed:
    """Dress ``garment`` on the standing keypoints ``stand`` (17, 3) and let it settle."""
    pose = BodyPose(stand[None], np.ones(len(KP), dtype=bool), SOLVER_FRAME_S)
    sim = ClothSimulation.build(garment, pose, body=body, settings=SWEEP_SOLVER, **settings.mesh_options())
    return Dressed(sim, sim.snapshot())


def judge(
    garment: Garment, stand: np.ndarray, level: str, rot: Rotation | None, settings: SweepSettings,
    body: str = "M", keep: bool = False, label_m: float = math.nan, side: str = "r",
    dressed: Dressed | None = None,
) -> tuple[Judgement, np.ndarray | None]:
    """Simulate the move to the pose ``rot`` gives ``side``'s leg and judge the hold; the last
    vertices too if ``keep`` ((N, 3) metres, else None).

    ``stand`` is the standing body's keypoints (17, 3), metres; ``rot`` the
    leg's rotation (about the hip for ``level`` "knee", the knee for "ankle").

    ``label_m`` is recorded as the judgement's distance (the separation or
    displacement the caller asked for); None (out of reach) breaks.
    ``dressed``: start from this dressing of ``garment`` on ``stand``
    (``dress_standing``) instead of dressing anew; the same result, without
    cutting the mesh and settling the cloth again for every pose.
    """
    if rot is None:
        return Judgement(label_m, True, "reach", math.nan, math.nan), None
    if dressed is None:
        dressed = dress_standing(garment, stand, settings, body)
    elif dressed.sim.garment != garment:
        raise ValueError(f"judge: the dressing given is of {dressed.sim.garment.name!r}, not {garment.name!r}")
    sim = dressed.sim
    sim.restore(dressed.state)
    n_move = max(1, round(settings.move_s * SOLVER_FPS))
    unstable = False  # any step of the move or the hold: a reset would re-dress the cloth round the moved leg
    # the legs' measure (0.7 ms a frame; it changes nothing) only on the frames judged
    for k in range(1, n_move + 1):
        share = 0.5 - 0.5 * math.cos(math.pi * k / n_move)
        unstable |= not sim.step(posed(stand, level, rot, share, side), SOLVER_FRAME_S, measure_legs=False).stable
    final = posed(stand, level, rot, 1.0, side)
    worst_out, worst_strain = 0.0, 0.0
    n_hold = max(1, round(settings.hold_s * SOLVER_FPS))
    n_judge = min(n_hold, max(1, round(settings.judge_s * SOLVER_FPS)))
    for k in range(n_hold):
        judged = k >= n_hold - n_judge
        d = sim.step(final, SOLVER_FRAME_S, measure_legs=judged)
        unstable |= not d.stable
        if judged:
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
    j = Judgement(label_m, criterion != "none", criterion, worst_out, worst_strain)
    return j, (sim.positions_m.copy() if keep else None)


@dataclass(frozen=True)
class DirectionResult:
    """The farthest one joint may move in one floor direction, with the search's record.

    Attributes
    ----------
    level, side, phi_deg
        Which joint pair, which leg moved (``r`` or ``l``), and the direction
        it moved in (from lateral toward forward, mirrored for the left leg:
        180° is straight out to its own side).
    distance_m
        Largest displacement that did not break (the search's lower end).
    boundary_m
        (2,) the left-minus-right vector d (lateral, forward) at that pose.
    criterion
        What broke the smallest breaking displacement tried (``reach``:
        none broke up to the bone's reach).
    tried
        Every judgement, in order.
    """

    level: str
    side: str
    phi_deg: float
    distance_m: float
    boundary_m: tuple[float, float]
    criterion: str
    tried: tuple[Judgement, ...]


def sweep_directions_deg(step_deg: float) -> list[float]:
    """Displacement directions over the half circle away from the other joint: 90° (forward)
    through 180° (out to the moved leg's side) to 270° (back), inclusive."""
    n = round(180.0 / step_deg)
    return [90.0 + k * 180.0 / n for k in range(n + 1)]


def standing_for(body: str) -> np.ndarray:
    """(17, 3) ``standing_keypoints`` of body preset ``body`` (S, M, L), metres: where every sweep starts."""
    return standing_keypoints(body_measures(body).leg_length_m)


def sweep_direction(
    garment: Garment, level: str, phi_deg: float, body: str = "M", settings: SweepSettings = DEFAULT_SWEEP,
    side: str = "r", dressed: Dressed | None = None,
) -> DirectionResult:
    """Bisection on how far ``side``'s joint may move in direction φ, on body preset ``body``.

    From standing (0 m) up to the moved bone's reach; the other leg stands.
    Deterministic: same input, same result. ``dressed``: ``dress_standing`` of ``garment`` on
    ``standing_for(body)`` with ``settings``, made earlier (the same result; a dressing takes a
    little longer than a pose judged); None: dressed here.
    """
    _check_side(side)
    stand = standing_for(body)
    phi = math.radians(phi_deg)
    pivot_name, joint_name, _, _ = LEVEL_JOINTS[level]
    reach = float(np.linalg.norm(stand[KP[f"{joint_name}_{side}"]] - stand[KP[f"{pivot_name}_{side}"]]))
    lo, hi = 0.0, reach
    tried = []
    criterion = "reach"
    if dressed is None:
        dressed = dress_standing(garment, stand, settings, body)
    for _ in range(settings.bisection_steps):
        mid = 0.5 * (lo + hi)
        j, _ = judge(garment, stand, level, displacement_rotation(stand, level, phi, mid, side), settings, body,
                     label_m=mid, side=side, dressed=dressed)
        tried.append(j)
        if j.broke:
            hi, criterion = mid, j.criterion
        else:
            lo = mid
    joints = {sd: stand[KP[f"{joint_name}_{sd}"]] for sd in SIDES}
    joints[side] = joints[side] + lo * _floor_direction(phi, side)
    d = joints["l"] - joints["r"]
    return DirectionResult(level, side, phi_deg, lo, (float(d[0]), float(d[2])), criterion, tuple(tried))


def E_from_boundary(boundary_m: np.ndarray, n_theta: int, floor_m: float) -> np.ndarray:
    """E(θ_i), θ_i = i π / n, from the region's outer boundary.

    Parameters
    ----------
    boundary_m
        (K, 2) d vectors (lateral, forward) of the farthest poses, in sweep
        order (forward, out to the side, back).
    n_theta
        Directions in the profile.
    floor_m
        The least E anywhere (the legs' touching distance).

    Each line direction θ is taken uncrossed (θ'), and E is the farthest
    crossing of the ray from d = 0 along θ' with the boundary polyline. A
    ray that misses it (pointing more nearly straight ahead or behind than
    any measured pose) takes the length of the boundary point nearest it in
    angle (an end of the polyline where the boundary's angles run in order).
    Every E is at least ``floor_m``.
    """
    pts = np.asarray(boundary_m, dtype=float)
    out = np.empty(n_theta)
    ang = np.arctan2(pts[:, 1], pts[:, 0])
    for i in range(n_theta):
        tp = theta_prime_rad(i * math.pi / n_theta)
        ux, uz = math.cos(tp), math.sin(tp)
        best = -1.0
        for k in range(len(pts) - 1):
            ax, az = pts[k]
            bx, bz = pts[k + 1]
            ex, ez = bx - ax, bz - az
            den = ux * ez - uz * ex
            if abs(den) < 1e-15:
                continue
            t = (ax * ez - az * ex) / den  # distance along the ray
            w = (ax * uz - az * ux) / den  # position along the segment
            if t > 0 and -1e-12 <= w <= 1 + 1e-12:
                best = max(best, t)
        if best < 0:
            k = int(np.argmin(np.abs(np.angle(np.exp(1j * (ang - tp))))))
            best = float(np.hypot(*pts[k]))
        out[i] = max(best, floor_m)
    return out
