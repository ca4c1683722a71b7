"""The kimono simulated on a moving body: build once, step per pose, read back.

    sim = ClothSimulation.build(garment, pose)        # pose: BodyPose
    for f in range(pose.n_frames):
        diag = sim.step_frame(pose, f, pose.frame_time_s)
        vertices = sim.positions_m                     # (N, 3), all pieces

``step_frame`` passes the pose's pelvis up (``BodyPose.pelvis_up``, where the
source has a pelvis joint: a BVH), which the obi line and the skirt hang
from; ``step(keypoints_m, dt_s, pelvis_up=up)`` takes one pose, and without
it the trunk's axis stands in (MediaPipe's landmarks, the live mirror).

The same object serves the live mirror (one pose at a time) and offline work
(acquisition, ``kitsuke simulate``). Fixed substeps, deterministic: the same
poses give the same vertices bit for bit. A guard watches every step: a NaN
or a runaway velocity resets the cloth to its skinned rest shape on the
current pose, and the reset is counted and reported; so does a pose that
jumps faster than a body can move. A leg that stays outside the skirt has
the skirt dressed again round it, where that covers it
(``SolverSettings.redress_after_s``): with no cloth-cloth collision, a skirt
that has wrapped round the wrong side of a leg would stay so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Unpack

import numpy as np

from kitsuke.cloth import xpbd
from kitsuke.cloth.body import CAPSULE, LEG_CAPSULES, CollisionBody
from kitsuke.cloth.garment import Garment, tailored
from kitsuke.cloth.mesh import (
    HEM_ABOVE_ANKLE_M,
    SLEEVE_GAP_M,
    THICKNESS_M,
    GarmentMesh,
    MeshResolution,
    RestBody,
    build_garment_mesh,
)
from kitsuke.core.body_pose import (
    KP,
    BodyPose,
    feet_height_m,
    floor_framed_m,
    legs_straightened,
    pelvis_frames,
    waist_frames,
)
from kitsuke.core.vectors import cross
from kitsuke.errors import KitsukeInputError

SKIRT_GROUP, SLEEVE_GROUP = 0, 1
_SKIRT_CAPS = ("pelvis", "thigh_l", "thigh_r", "shank_l", "shank_r", "foot_l", "foot_r")
_SLEEVE_CAPS = ("pelvis", "torso", "thigh_l", "thigh_r", "shank_l", "shank_r")


AIR_DENSITY_KG_M3 = 1.2
SOLVER_FPS = 30.0  # the solver's frame rate: ``substeps`` are per 1/30 s, compliance set for it
SOLVER_FRAME_S = 1.0 / SOLVER_FPS
SUBSTEP_SLACK = 0.02  # how much longer than the tuned substep one may be (``SolverSettings.substeps_for``)
LAYER_GAP_M = 0.5 * THICKNESS_M  # the least radial gap kept between the over-front and the under-front
LAYER_REACH_M = 0.03  # a front pair slid further apart than this across the radius is not held in order
# A first pose whose knees or ankles are further than this from hanging
# straight is dressed standing and stepped into: dressed in place, the Bandai walk's
# forward knee began 9 cm outside the skirt and stayed there for 16 frames.
STEP_IN_M = 0.02
# After the settle the sleeves alone fall for this long, keeping this share of their velocity
# each step (``ClothSimulation.drape_sleeves``): on arms hanging straight down they are cut
# standing out behind (``_sleeve_axes``), and the quasi-static settle left them there, 43 cm
# behind the back at frame 0, falling over the clip's first half second.
SLEEVE_DRAPE_S = 1.0
SLEEVE_DRAPE_KEEP = 0.9
# The skirt re-dressed on a leg that stays out (``SolverSettings.redress_after_s``,
# ``ClothSimulation.redress``): the legs hanging straight, the step into the pose and the
# hold each REDRESS_S long (0.1 s: 0.06 s of CPU a try, the jete's frames over 1 cm over six
# runs 57-87; 0.25 s: 0.15 s, 56-85). A try that leaves a leg out is not kept, and the next
# waits REDRESS_BACKOFF times longer, up to REDRESS_WAIT_MAX_S: a pose that breaks the
# kimono would otherwise be tried three times a second, each a stall of a live mirror's cloth.
# Tried on any waist: kept only where it covers the legs, a try on the jete's penché (the
# waist 84° from upright) is no harm, and waiting for the waist within 25° of upright left
# that clip 20.3-32.8 cm out (54-123 frames over 1 cm) over nine runs, against 19.9-25.9 (54-66).
REDRESS_S = 0.1
REDRESS_BACKOFF = 1.5
REDRESS_WAIT_MAX_S = 2.0


@dataclass(frozen=True)
class SolverSettings:
    """Solver parameters (SI units).

    Attributes
    ----------
    substeps
        Substeps per 1/30 s (``SOLVER_FPS``), one XPBD iteration each; a
        step of ``dt_s`` takes as many as keep each substep at most 2 % longer
        than ``1 / (30 substeps)`` s (``substeps_for``; rounding to the nearest
        gave a 120 fps clip's 1/120 s step 2, not 3, and a 24 fps one's 12).
    damping_per_s
        Share of velocity kept per second (a slight linear damping; the air's
        drag is ``air_drag_cd``).
    gravity_m_s2
        Gravity along Y (negative).
    margin_m
        Cloth kept this far off the capsule surfaces.
    max_speed_m_s
        A vertex faster than this means the step blew up: reset (with the
        cap below, only a non-finite state gets there).
    speed_cap_m_s
        Cloth velocities are capped at this speed inside the solver (a
        common position-based dynamics safeguard; a kick's foot moves at
        up to 10 m/s).
    max_body_speed_m_s
        A keypoint moving faster than this between two poses (a teleport, a
        tracking glitch) is a jump no cloth can follow: reset onto the new pose.
    settle_s
        Simulated time on the first pose before the first frame.
    redress_after_s
        A leg outside the skirt by more than ``redress_over_m`` for this long
        re-dresses the skirt on the pose (``ClothSimulation.redress``):
        the solver has no cloth-cloth collision, and a skirt wrapped round the
        wrong side of a leg stays so (the corrected jete's, from its first leap to
        the end). Kept only where it covers the legs. 0: never (the acquisition,
        which measures where the cloth breaks).
    redress_over_m
        How far out a leg must be for ``redress_after_s`` to count.
    air_drag_cd
        Drag coefficient of the cloth in still air: quadratic drag ½ ρ C_d
        |v| v per area (ρ 1.2 kg/m³), over the fabric's mass per area. 0.6 is
        a flat plate's 1.2 face-on averaged over orientations. Without it the
        corrected Bandai kick (not raised by the floor lift) whips the hem up
        to 0.56 m above the feet; with it, to 0.42 m
        (``tests/test_cloth_simulation.py::test_air_drag_keeps_a_kicked_hem_down``).
    """

    substeps: int = 10
    damping_per_s: float = 0.5
    gravity_m_s2: float = -9.81
    margin_m: float = 0.004
    max_speed_m_s: float = 30.0
    speed_cap_m_s: float = 20.0
    max_body_speed_m_s: float = 20.0
    settle_s: float = 0.5
    redress_after_s: float = 1.0 / 3.0
    redress_over_m: float = 0.02
    air_drag_cd: float = 0.6

    def __post_init__(self) -> None:
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ValueError(f"substeps must be a whole number 1 or more, got {self.substeps!r}")
        if not 0.0 <= self.damping_per_s <= 1.0:  # a share kept: over 1 feeds the cloth energy
            raise ValueError(f"damping_per_s must be a share of velocity kept, 0-1, got {self.damping_per_s!r}")
        for name in ("margin_m", "max_speed_m_s", "speed_cap_m_s", "max_body_speed_m_s",
                     "settle_s", "redress_after_s", "redress_over_m", "air_drag_cd"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and 0 or more, got {value!r}")
        if not np.isfinite(self.gravity_m_s2):
            raise ValueError(f"gravity_m_s2 must be finite, got {self.gravity_m_s2!r}")

    def substeps_for(self, dt_s: float) -> int:
        """Substeps for a step of ``dt_s`` seconds: each at most 2 % longer than the tuned
        ``1 / (30 substeps)`` s (the slack keeps a 29.97 fps video's frame at 10, not 11)."""
        return max(1, math.ceil(self.substeps * dt_s * SOLVER_FPS / (1.0 + SUBSTEP_SLACK)))

    def drag_per_m(self, mass_kg_m2: float) -> float:
        """Quadratic drag factor for a fabric of ``mass_kg_m2``: ½ ρ_air C_d / mass, 1/m."""
        return 0.5 * AIR_DENSITY_KG_M3 * self.air_drag_cd / mass_kg_m2


@dataclass(frozen=True)
class FrameDiagnostics:
    """What one step did.

    Attributes
    ----------
    max_strain
        Largest structural edge strain of the skirt (length / rest − 1).
    sleeve_strain
        The same over the sleeves.
    strain_limit
        The fabric's limit, for comparison.
    leg_outside_m
        Deepest point of the thighs' and shanks' surface outside the skirt
        (a leg poking through, or out between parted fronts), metres.
    max_speed_m_s
        Fastest cloth vertex.
    stable
        No NaN and no runaway velocity in this step.
    reset
        The guard reset the cloth this step.
    reason
        Why: ``""``, ``"nan"``, ``"speed"`` (runaway vertex) or ``"pose jump"``.
    redressed
        The skirt was re-dressed this step (``SolverSettings.redress_after_s``);
        ``leg_outside_m`` is after it.
    """

    max_strain: float
    sleeve_strain: float
    strain_limit: float
    leg_outside_m: float
    max_speed_m_s: float
    stable: bool
    reset: bool
    reason: str = ""
    redressed: bool = False


def rest_body_from_pose(pose: BodyPose, body: CollisionBody) -> RestBody:
    """The standing body in the waist frame (``waist_frames``): median keypoints of the pose's frames."""
    k = pose.keypoints_m
    frames = waist_frames(k, pose.pelvis_up)
    local = np.einsum("fji,fkj->fki", frames, k - k[:, :1])  # R^T (k - pelvis)
    med = np.median(local, axis=0)
    hip_half = float(np.median(np.linalg.norm(k[:, KP["hip_l"]] - k[:, KP["hip_r"]], axis=1)) / 2)
    sh = med[KP["shoulder_l"]].copy()
    sh_r = med[KP["shoulder_r"]]
    sh[0] = 0.5 * (sh[0] - sh_r[0])
    sh[1] = 0.5 * (sh[1] + sh_r[1])
    return RestBody(
        hip_half, body.measures.leg_length_m, med[KP["chest"]], med[KP["neck"]], sh,
        body.measures.hip_m, body.measures.waist_m,
    )


def cloth_floor_y_m(keypoints_m: np.ndarray) -> float:
    """The floor the cloth lies on for keypoints (F, 17, 3), metres up: the project's (Y = 0, or
    where the feet stand when that is far off it: ``floor_framed_m``), but never above the feet
    (a clip whose feet stood 22 cm under Y = 0 held a furisode's hem up on a floor at its ankles)."""
    return min(floor_framed_m(keypoints_m), feet_height_m(keypoints_m))


MIN_SKIRT_M = 0.3  # the skirt's grid needs this much between the obi and the hem
OBI_BELOW_SHOULDERS_M = 0.05  # the bodice between the obi's top and the shoulders, at least (komon on body M: 16 cm)


def check_fit(garment: Garment, body: CollisionBody, rest: RestBody, hint: str = "") -> None:
    """Raise KitsukeInputError when the garment is too small for the body.

    The panels must wrap the hips with the over-front reaching past the
    centre front by at least a quarter of the hip girth, and 身丈 must reach
    from the shoulders to the hem; the skirt, from the obi's lower edge to
    the hem, must be ``MIN_SKIRT_M`` long, and the obi's top
    ``OBI_BELOW_SHOULDERS_M`` below the shoulders (above them the bodice's
    rings ran downwards and came out kilometres wide). ``hint`` ends the
    message (what the caller can do about it), e.g. ``"(--tailor cuts it to
    the body's height)"``.
    """
    hint = f" {hint}" if hint else ""
    skirt = garment.obi_height_m - rest.hem_y_m
    if skirt < MIN_SKIRT_M:
        raise KitsukeInputError(
            garment.source,
            f"garment does not fit the body: the skirt from the obi ({garment.obi_height_m * 100:.0f} cm above "
            f"the hips) to the hem is {skirt * 100:.0f} cm, {MIN_SKIRT_M * 100:.0f} cm needed{hint}",
        )
    obi_top, shoulders = garment.obi_height_m + garment.obi_width_m, float(rest.shoulder_l_m[1])
    if obi_top > shoulders - OBI_BELOW_SHOULDERS_M:
        raise KitsukeInputError(
            garment.source,
            f"garment does not fit the body: the obi's top ({obi_top * 100:.0f} cm above the hips, "
            f"obi_height_cm + obi_width_cm) is within {OBI_BELOW_SHOULDERS_M * 100:.0f} cm of the shoulders "
            f"({shoulders * 100:.0f} cm){hint}",
        )
    need = 1.25 * 1.05 * body.measures.hip_m
    if garment.hem_width_m < need:
        raise KitsukeInputError(
            garment.source,
            f"garment too small for the body: hem width {_cm_below(garment.hem_width_m, need)} "
            f"needed to wrap hips of {body.measures.hip_m * 100:.0f} cm{hint}",
        )
    length = float(rest.shoulder_l_m[1]) - rest.hem_y_m
    if garment.mitake_m < length:
        raise KitsukeInputError(
            garment.source,
            f"garment too small for the body: mitake {_cm_below(garment.mitake_m, length)} "
            f"from shoulder to hem{hint}",
        )


def _cm_below(have_m: float, need_m: float) -> str:
    """``"96 cm < 121 cm"``, with as many decimals as make the two differ (a 99.6 cm hem read
    "100 cm < 100 cm needed")."""
    for digits in range(4):
        have, need = f"{have_m * 100:.{digits}f}", f"{need_m * 100:.{digits}f}"
        if have != need:
            break
    return f"{have} cm < {need} cm"


#: ``_frame_of``'s (waist origin (3,), waist R (3, 3), chest origin (3,), chest R (3, 3)), metres.
_Frames = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _frame_of(kp: np.ndarray, up: np.ndarray | None = None) -> _Frames:
    """Waist frame (origin, R) and chest frame (origin, R) of one pose (17, 3); ``up`` (3,) the
    pelvis's own up where the source knows it (``BodyPose.pelvis_up``).

    The waist's up is ``up`` where given, else the trunk's whole axis (``waist_frames``): with
    it from pelvis to chest the Character Creator clips were 17-31 cm outside the cloth on
    107-229 frames, with it to the neck 2.5-24 cm on 5-130 (README, "Cloth").
    """
    w = waist_frames(kp, up)
    c = pelvis_frames(kp[None, KP["shoulder_l"]], kp[None, KP["shoulder_r"]], (kp[KP["neck"]] - kp[KP["chest"]])[None])[0]
    return kp[0], w, kp[KP["chest"]], c


@dataclass(frozen=True)
class ClothState:
    """Everything a step changes, copied: ``ClothSimulation.restore`` puts it back exactly.

    Attributes
    ----------
    x_m, v_m_s
        (N, 3) simulated vertex positions (m) and velocities (m/s).
    all_m
        (V, 3) every vertex, simulated then skinned, metres.
    caps_m, pins_m
        The last pose's capsule endpoints (C, 2, 3) and pin targets (P, 3), metres.
    frames, resets, redresses
        Counters.
    out_s, wait_s
        How long a leg has been out since it was last covered or a re-dressing
        tried, and how long it must be out for the next try, seconds
        (``SolverSettings.redress_after_s``).
    """

    x_m: np.ndarray
    v_m_s: np.ndarray
    all_m: np.ndarray
    caps_m: np.ndarray
    pins_m: np.ndarray
    frames: int
    resets: int
    redresses: int = 0
    out_s: float = 0.0
    wait_s: float = 0.0


class ClothSimulation:
    """A kimono on one body: XPBD state plus the skinned pieces.

    Build with ``ClothSimulation.build``; ``step`` once per pose.
    """

    def __init__(
        self, garment: Garment, body: CollisionBody, rest: RestBody, mesh: GarmentMesh,
        settings: SolverSettings = SolverSettings(),
    ) -> None:
        self.garment, self.body, self.rest, self.mesh, self.settings = garment, body, rest, mesh, settings
        n = mesh.n_sim
        self._x = np.zeros((n, 3))
        self._v = np.zeros((n, 3))
        self._p = np.zeros((n, 3))
        self._all = mesh.rest_m.copy()
        # Masses from triangle areas of the simulated pieces. On these grids,
        # whose diagonals alternate, the thirds make interior masses alternate
        # 2:1; even masses were measured and not kept (NOTEBOOK, "Even vertex masses").
        mass = np.zeros(n)
        for name in ("skirt", "sleeve_l", "sleeve_r"):
            f = mesh.pieces[name].faces
            tri = mesh.rest_m[f]
            area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
            np.add.at(mass, f.ravel(), np.repeat(area * garment.mass_kg_m2 / 3.0, 3))
        self._inv_mass = np.where(mass > 0, 1.0 / np.maximum(mass, 1e-12), 0.0)
        self._pins = np.concatenate([mesh.skirt_pins, mesh.sleeve_pins[:, 0]]).astype(np.int64)
        self._inv_mass[self._pins] = 0.0
        self._pin_target = np.zeros((len(self._pins), 3))
        h = SOLVER_FRAME_S / settings.substeps
        w_edge = self._inv_mass_safe(mesh.edges)
        softness = np.zeros(len(mesh.edges))
        softness[mesh.edge_kind == 1] = 0.5
        softness[mesh.edge_kind == 2] = 0.1 * 200.0 ** (1.0 - garment.bending)
        self._compliance = softness * w_edge * h * h  # a share of the edge's stiffest response
        # Shear diagonals only pull: a diagonal that also pushed when the cloth
        # gathered sideways (the bow's front edge, compressed 7.5 %) drove the
        # free column's edges apart, 5.5 % against the fabric's 3 %; pulling
        # only, 4.5 %, and the walks' median strain 7.0 to 5.6 % (README, "Cloth").
        self._pull_only = mesh.edge_kind == 1
        self._tether_len = mesh.tether_rest_m * (1.0 + xpbd.STRAIN_AIM * garment.stretch_limit)
        self._strain_edges = np.flatnonzero(mesh.edge_kind == 0).astype(np.int64)
        self._strain_ab, self._strain_f = xpbd.pack_strain_edges(
            mesh.edges, mesh.edge_rest_m, self._inv_mass, self._strain_edges, garment.stretch_limit)
        in_skirt = mesh.piece_of_vertex[mesh.edges[self._strain_edges, 0]] == 0
        self._skirt_edges = self._strain_edges[in_skirt]
        self._sleeve_edges = self._strain_edges[~in_skirt]
        self._group = np.full(n, SLEEVE_GROUP, dtype=np.int64)
        self._group[: mesh.pieces["skirt"].stop] = SKIRT_GROUP
        self._cap_mask = np.array([
            sum(1 << CAPSULE[c] for c in _SKIRT_CAPS), sum(1 << CAPSULE[c] for c in _SLEEVE_CAPS)
        ], dtype=np.int64)
        self._caps_prev: np.ndarray | None = None  # capsules and pin targets of the last pose
        self._pins_prev: np.ndarray | None = None
        self.floor_y_m = xpbd.NO_FLOOR_M  # ``build`` puts it where the pose's feet stand (``cloth_floor_y_m``)
        self.resets = 0
        self.frames = 0
        self.redresses = 0
        self._out_s = 0.0  # the re-dressing's clocks (``_tangle_guard``)
        self._wait_s = settings.redress_after_s
        samples_t = np.linspace(0.2, 1.0, 6)
        ang = np.linspace(0.0, 2 * np.pi, 9)[:-1]
        self._sample_t, self._sample_ang = samples_t, ang

    def _inv_mass_safe(self, edges: np.ndarray) -> np.ndarray:
        w = self._inv_mass[edges[:, 0]] + self._inv_mass[edges[:, 1]]
        return np.where(w > 0, w, 1.0)

    @classmethod
    def build(
        cls, garment: Garment, pose: BodyPose, body: str | CollisionBody = "M",
        settings: SolverSettings = SolverSettings(), tailor: bool = False, **mesh_options: Unpack[MeshResolution],
    ) -> ClothSimulation:
        """Cut ``garment`` for the body of ``pose`` and dress its first frame.

        Parameters
        ----------
        garment
            The kimono.
        pose
            The motion to be dressed (its median standing shape sets the cut).
        body
            A body preset (S, M, L: scaled to the pose's leg length) or a ``CollisionBody``.
        tailor
            Cut the garment to the body's height first (``garment.tailored``),
            instead of refusing a body it is too small for.
        mesh_options
            The mesh's resolution (``MeshResolution``), passed to ``build_garment_mesh``.
        """
        cbody = body if isinstance(body, CollisionBody) else CollisionBody.for_pose(pose, body)
        rest = rest_body_from_pose(pose, cbody)
        if tailor:
            garment = tailored(garment, cbody.measures.height_m)
        hint = ("(cut to the body's height already: tailoring scales every measurement by height, "
                "not to these hips)" if tailor
                else "(--tailor, or tailor=True from Python, cuts it to the body's height)")
        check_fit(garment, cbody, rest, hint)
        mesh = build_garment_mesh(garment, rest, **mesh_options)
        sim = cls(garment, cbody, rest, mesh, settings)
        sim.floor_y_m = cloth_floor_y_m(pose.keypoints_m)
        first = pose.keypoints_m[0]
        stand = legs_straightened(first)
        legs = [KP[f"{j}_{s}"] for j in ("knee", "ankle") for s in "lr"]
        up = pose.up_at(0)
        if np.linalg.norm(stand[legs] - first[legs], axis=1).max() > STEP_IN_M:  # dressed standing, then stepped in
            sim.reset(stand, up)
            sim.settle(stand, settings.settle_s, then_m=first, pelvis_up=up)
        else:
            sim.reset(first, up)
            sim.settle(first, settings.settle_s, pelvis_up=up)
        sim.drape_sleeves(first, up)
        # A sleeve whose layout faces in on this pose reads mirrored: its u turned once, here, so
        # that the pattern stays on the fabric (decided per frame, it jumped a sleeve's width
        # whenever the panels' sense flipped in motion, 6-24 times a clip).
        sim.mesh = replace(mesh, uv_m=mesh.outward_uv(sim.positions_m))
        return sim

    # ------------------------------------------------------------------ state

    @property
    def positions_m(self) -> np.ndarray:
        """(N, 3) all garment vertices (simulated then skinned), metres."""
        return self._all

    @property
    def skirt_grid_m(self) -> np.ndarray:
        """(rows, cols, 3) skirt vertices."""
        r, c = self.mesh.skirt_shape
        return self._x[: r * c].reshape(r, c, 3)

    def normals(self) -> np.ndarray:
        """(N, 3) unit vertex normals (area-weighted) of the current shape, out of the body."""
        x = self._all
        f = self.mesh.outward_faces(x)
        fn = np.cross(x[f[:, 1]] - x[f[:, 0]], x[f[:, 2]] - x[f[:, 0]])
        n = np.zeros_like(x)
        for k in range(3):
            np.add.at(n, f[:, k], fn)
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)

    # ------------------------------------------------------------------ pose-driven targets

    def _sleeve_attach(self, kp: np.ndarray) -> np.ndarray:
        """(2, cols, 3) attach points along each arm: 裄 − 袖幅 .. 裄 from the neck."""
        cols = self.mesh.sleeve_cols
        out = np.empty((2, cols, 3))
        s = np.linspace(self.mesh.sleeve_span_m[0], self.mesh.sleeve_span_m[1], cols)
        for i, side in enumerate("lr"):
            neck = kp[KP["neck"]].copy()
            shoulder = kp[KP[f"shoulder_{side}"]]
            neck[1] = shoulder[1]
            path = np.stack([neck, shoulder, kp[KP[f"elbow_{side}"]], kp[KP[f"wrist_{side}"]]])
            seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            ss = np.minimum(s, cum[-1])
            for k in range(3):
                out[i, :, k] = np.interp(ss, cum, path[:, k])
            # past the wrist: continue along the forearm
            over = s - ss
            if over.any():
                d = (path[3] - path[2]) / max(seg[2], 1e-9)
                out[i] += over[:, None] * d
        return out

    @staticmethod
    def _sleeve_axes(kp: np.ndarray, fwd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(2, 3) drop and front directions of each sleeve on pose ``kp``, given the waist
        frame's forward ``fwd`` (3,) (``_frame_of``, which its callers have already built).

        The drop is world down made perpendicular to the arm (leaning a
        little backward, and wholly backward for an arm hanging straight
        down); front completes the frame, on the body's front side.
        """
        drop, front = np.empty((2, 3)), np.empty((2, 3))
        for i, s in enumerate("lr"):
            arm = kp[KP[f"wrist_{s}"]] - kp[KP[f"shoulder_{s}"]]
            arm /= max(np.linalg.norm(arm), 1e-9)
            d = np.array([0.0, -1.0, 0.0]) - 0.35 * fwd
            d -= (d @ arm) * arm
            if np.linalg.norm(d) < 0.2:
                d = -fwd - (-fwd @ arm) * arm
            d /= max(np.linalg.norm(d), 1e-9)
            f = cross(d, arm)
            f /= max(np.linalg.norm(f), 1e-9)
            if f @ fwd < 0:
                f = -f
            drop[i], front[i] = d, f
        return drop, front

    def _targets(self, kp: np.ndarray, frames: _Frames) -> np.ndarray:
        """(P, 3) pin targets for pose ``kp``, whose frames (``_frame_of``) are ``frames``: the obi
        line and the sleeves' attach lines."""
        o, rw, _, _ = frames
        m = self.mesh
        skirt = o + m.rest_m[m.skirt_pins] @ rw.T
        attach = self._sleeve_attach(kp)
        _, front = self._sleeve_axes(kp, rw[:, 2])
        sp = m.sleeve_pins
        sleeve = attach[sp[:, 1], sp[:, 2]] + (sp[:, 3] * SLEEVE_GAP_M)[:, None] * front[sp[:, 1]]
        return np.concatenate([skirt, sleeve])

    def _skinned(self, frames: _Frames) -> np.ndarray:
        """(n_skinned, 3) upper body and obi on the pose whose frames (``_frame_of``) are ``frames``."""
        m = self.mesh
        o, rw, oc, rc = frames
        rest = m.rest_m[m.n_sim:]
        w = m.skin_weight_chest[m.n_sim:, None]
        by_waist = o + rest @ rw.T
        by_chest = oc + (rest - self.rest.chest_m) @ rc.T
        return (1.0 - w) * by_waist + w * by_chest

    def _rest_shape(self, kp: np.ndarray, frames: _Frames) -> np.ndarray:
        """(n_sim, 3) the simulated pieces' rest shape on pose ``kp``, whose frames (``_frame_of``) are
        ``frames``: skirt skinned, sleeves hanging."""
        m = self.mesh
        o, rw, _, _ = frames
        out = np.empty((m.n_sim, 3))
        sk = m.pieces["skirt"]
        out[sk.start:sk.stop] = o + m.rest_m[sk.start:sk.stop] @ rw.T
        attach = self._sleeve_attach(kp)
        drop, front = self._sleeve_axes(kp, rw[:, 2])
        cols = m.sleeve_cols
        for i, name in enumerate(("sleeve_l", "sleeve_r")):
            pc = m.pieces[name]
            local = m.rest_m[pc.start:pc.stop]
            col = np.arange(pc.stop - pc.start) % cols
            out[pc.start:pc.stop] = (  # the sleeve frame's y is up and its z toward the back
                attach[i, col] - local[:, 1:2] * drop[i] - local[:, 2:3] * front[i]
            )
        return out

    def reset(self, keypoints_m: np.ndarray, pelvis_up: np.ndarray | None = None) -> None:
        """Put the cloth in its rest shape on pose ``keypoints_m`` (17, 3) metres, at rest;
        ``pelvis_up`` as ``step``'s."""
        kp = keypoints_m
        frames = _frame_of(kp, pelvis_up)
        self._x[:] = self._rest_shape(kp, frames)
        self._v[:] = 0.0
        self._caps_prev = self.body.endpoints_m(kp, pelvis_up, waist=frames[1])
        self._pins_prev = self._targets(kp, frames)
        self._all[: self.mesh.n_sim] = self._x
        self._all[self.mesh.n_sim:] = self._skinned(frames)

    def settle(
        self, keypoints_m: np.ndarray, duration_s: float, then_m: np.ndarray | None = None,
        pelvis_up: np.ndarray | None = None,
    ) -> None:
        """Let the cloth hang on a still pose ``keypoints_m`` (17, 3) metres for ``duration_s``
        (not counted as frames).

        Quasi-static: velocities are cleared after every step, so a rest
        shape that starts inside the body is pushed out without being
        thrown. ``then_m``: afterwards move the body from ``keypoints_m`` into this
        pose over the same time (every keypoint on a straight line, so the
        bones shorten on the way: the capsules only carry the cloth) and
        hold it as long again, velocities cleared. ``pelvis_up`` as ``step``'s, for both poses.
        """
        kp, then = keypoints_m, then_m
        frames, resets = self.frames, self.resets
        n = round(duration_s * SOLVER_FPS)
        for _ in range(n):
            self._step(kp, SOLVER_FRAME_S, False, pelvis_up)
            self._v[:] = 0.0
        if then is not None:
            for a in np.linspace(0.0, 1.0, n + 1)[1:]:
                self._step(kp + a * (then - kp), SOLVER_FRAME_S, False, pelvis_up)
                self._v[:] = 0.0
            for _ in range(n):
                self._step(then, SOLVER_FRAME_S, False, pelvis_up)
                self._v[:] = 0.0
        self.frames, self.resets = frames, resets

    def drape_sleeves(self, keypoints_m: np.ndarray, pelvis_up: np.ndarray | None = None,
                      duration_s: float = SLEEVE_DRAPE_S) -> None:
        """Let the sleeves fall on the still pose ``keypoints_m`` (17, 3) metres for ``duration_s``, damped
        (``SLEEVE_DRAPE_KEEP``), then come to rest; the skirt is put back after every step, as
        it was to the bit: nothing joins it to the sleeves. Not counted as frames."""
        kp = keypoints_m
        skirt = self.mesh.pieces["skirt"].stop
        x, v = self._x[:skirt].copy(), self._v[:skirt].copy()
        frames, resets = self.frames, self.resets
        for _ in range(round(duration_s * SOLVER_FPS)):
            self._step(kp, SOLVER_FRAME_S, False, pelvis_up)
            self._x[:skirt], self._v[:skirt] = x, v
            self._v[skirt:] *= SLEEVE_DRAPE_KEEP
        self._v[skirt:] = 0.0
        self._all[:skirt] = x
        self.frames, self.resets = frames, resets

    def snapshot(self) -> ClothState:
        """A copy of the cloth's state, to come back to (the acquisition dresses once per worker thread)."""
        caps, pins = self._last_pose()
        x, v, all_m, caps, pins = arrays = [a.copy() for a in (self._x, self._v, self._all, caps, pins)]
        for a in arrays:
            a.flags.writeable = False  # a snapshot is not changed by anyone after it is taken
        return ClothState(x, v, all_m, caps, pins, self.frames, self.resets, self.redresses, self._out_s,
                          self._wait_s)

    def _last_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The last pose's capsule endpoints (C, 2, 3) and pin targets (P, 3), metres."""
        if self._caps_prev is None or self._pins_prev is None:
            raise RuntimeError("the cloth has no pose yet: build or reset it first")
        return self._caps_prev, self._pins_prev

    def restore(self, state: ClothState) -> None:
        """Put back a ``snapshot``: stepping on from it gives what stepping on from then gave."""
        if state.x_m.shape != self._x.shape or state.all_m.shape != self._all.shape:
            raise ValueError(f"snapshot of a {state.x_m.shape[0]}-vertex cloth given to a "
                             f"{self._x.shape[0]}-vertex one")
        self._x[:] = state.x_m
        self._v[:] = state.v_m_s
        self._all[:] = state.all_m
        self._caps_prev, self._pins_prev = state.caps_m.copy(), state.pins_m.copy()
        self.frames, self.resets, self.redresses = state.frames, state.resets, state.redresses
        self._out_s, self._wait_s = state.out_s, state.wait_s

    # ------------------------------------------------------------------ stepping

    def step_frame(self, pose: BodyPose, frame: int, dt_s: float, measure_legs: bool = True) -> FrameDiagnostics:
        """``step`` to frame ``frame`` of ``pose``, with its pelvis's up where it has one."""
        return self.step(pose.keypoints_m[frame], dt_s, measure_legs, pose.up_at(frame))

    def step(
        self, keypoints_m: np.ndarray, dt_s: float, measure_legs: bool = True, pelvis_up: np.ndarray | None = None,
    ) -> FrameDiagnostics:
        """Advance to pose ``keypoints_m`` (17, 3) over ``dt_s`` seconds; returns diagnostics.

        ``measure_legs=False`` skips the leg-outside measure (0.7 ms; NaN in
        the diagnostics), for a live mirror that does not show it, unless the
        re-dressing (``SolverSettings.redress_after_s``) needs it.
        ``pelvis_up`` (3,): the pelvis's own up where the source knows it
        (``BodyPose.up_at``), which the obi line and the skirt hang from (and
        the waist frame the sleeves' front side and the skinned obi take);
        None: the trunk's axis (``waist_frames``).
        """
        return self._step(keypoints_m, dt_s, measure_legs, pelvis_up, self.settings.redress_after_s > 0)

    def _step(
        self, keypoints_m: np.ndarray, dt_s: float, measure_legs: bool, pelvis_up: np.ndarray | None,
        guard: bool = False,
    ) -> FrameDiagnostics:
        """``step``; ``guard``: with the re-dressing (off for the settling and the drapes)."""
        kp = np.asarray(keypoints_m, dtype=float)
        if kp.shape != (len(KP), 3) or not np.isfinite(kp).all():
            raise KitsukeInputError("pose", f"keypoints must be finite ({len(KP)}, 3), got shape {kp.shape}")
        if pelvis_up is not None and (np.shape(pelvis_up) != (3,) or not np.isfinite(pelvis_up).all()):
            raise KitsukeInputError("pose", f"pelvis_up must be a finite (3,) vector, got {np.shape(pelvis_up)}")
        if not (np.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"dt_s must be a finite time over 0 s, got {dt_s!r}")
        s = self.settings
        n_sub = s.substeps_for(dt_s)
        h = dt_s / n_sub
        frames = _frame_of(kp, pelvis_up)  # built once: the capsules, pins and skinning take it
        caps1 = self.body.endpoints_m(kp, pelvis_up, waist=frames[1])
        jump = float(np.abs(caps1 - self._last_pose()[0]).max()) / dt_s > s.max_body_speed_m_s
        if jump:  # the cloth cannot follow a teleport: start again on the new pose
            self.reset(kp, pelvis_up)
        caps0, pins0 = self._last_pose()
        pins1 = self._targets(kp, frames)
        axis = np.array([kp[0], [0.0, 1.0, 0.0]])
        m = self.mesh
        drag = s.drag_per_m(self.garment.mass_kg_m2)
        for k in range(n_sub):
            a0, a1 = k / n_sub, (k + 1) / n_sub
            cp = caps0 + a0 * (caps1 - caps0)
            cn = caps0 + a1 * (caps1 - caps0)
            self._pin_target[:] = pins0 + a1 * (pins1 - pins0)
            xpbd.substep(
                self._x, self._v, self._p, self._inv_mass, self._pins, self._pin_target,
                m.edges, m.edge_rest_m, self._compliance, self._pull_only, self._strain_ab, self._strain_f,
                cp, cn, self.body.radii_m, self._cap_mask, self._group, self.garment.friction,
                m.layer_pairs, m.tethers, self._tether_len, axis, LAYER_GAP_M, LAYER_REACH_M,
                h, s.gravity_m_s2, s.damping_per_s, s.margin_m, s.speed_cap_m_s, drag, self.floor_y_m,
            )
        finite = bool(np.isfinite(self._x).all())
        speed = float(np.sqrt((self._v ** 2).sum(axis=1).max())) if finite else float("inf")
        stable = finite and speed <= s.max_speed_m_s and not jump
        reason = "pose jump" if jump else ("nan" if not finite else ("speed" if not stable else ""))
        reset = not stable
        if reset:
            self.resets += 1
            if not jump:
                self.reset(kp, pelvis_up)
        self._caps_prev, self._pins_prev = caps1, pins1
        self._all[: m.n_sim] = self._x
        self._all[m.n_sim:] = self._skinned(frames)
        self.frames += 1
        out = self.leg_outside_m(caps1) if measure_legs or guard else float("nan")
        redressed = guard and not reset and self._tangle_guard(kp, pelvis_up, dt_s, out)
        if redressed:
            out = self.leg_outside_m(caps1)
        return FrameDiagnostics(
            max_strain=float(xpbd.max_strain(self._x, m.edges, m.edge_rest_m, self._skirt_edges)),
            sleeve_strain=float(xpbd.max_strain(self._x, m.edges, m.edge_rest_m, self._sleeve_edges)),
            strain_limit=self.garment.stretch_limit,
            leg_outside_m=out,
            max_speed_m_s=speed if finite else float("nan"),
            stable=stable,
            reset=reset,
            reason=reason,
            redressed=redressed,
        )

    def _tangle_guard(self, kp: np.ndarray, up: np.ndarray | None, dt_s: float, out_m: float) -> bool:
        """After a step of ``dt_s`` to pose ``kp`` that left a leg ``out_m`` outside the skirt:
        re-dress it if a leg has been out long enough (``SolverSettings.redress_after_s``).
        A try that does not cover the legs makes the next wait longer
        (``REDRESS_BACKOFF``, up to ``REDRESS_WAIT_MAX_S``). True if the skirt was re-dressed."""
        s = self.settings
        if out_m <= s.redress_over_m:
            self._out_s, self._wait_s = 0.0, s.redress_after_s
            return False
        self._out_s += dt_s
        if self._out_s < self._wait_s - 1e-4:  # a BVH's 1/30 s, 0.033332 s, ten times is 20 µs short of 1/3
            return False
        done = self.redress(kp, up)
        self._out_s = 0.0
        self._wait_s = s.redress_after_s if done else min(REDRESS_WAIT_MAX_S, self._wait_s * REDRESS_BACKOFF)
        return done

    def redress(self, keypoints_m: np.ndarray, pelvis_up: np.ndarray | None = None) -> bool:
        """Dress the skirt again on pose ``keypoints_m`` (17, 3) metres, as ``build`` dresses the first
        pose: on the legs hanging straight, then stepped into the pose (``REDRESS_S`` each); the
        sleeves stay as they are. Kept only if no leg is then more than the settings'
        ``redress_over_m`` outside the skirt (the pose itself may break the kimono: a leg kicked out
        of it stays out); else the cloth is put back as it was, bit for bit. ``pelvis_up`` as
        ``step``'s. True if kept."""
        kp = np.asarray(keypoints_m, dtype=float)
        before = self.snapshot()
        sleeves = slice(self.mesh.pieces["skirt"].stop, None)  # every simulated vertex after the skirt's
        x, v = self._x[sleeves].copy(), self._v[sleeves].copy()
        stand = legs_straightened(kp)
        self.reset(stand, pelvis_up)
        self.settle(stand, REDRESS_S, then_m=kp, pelvis_up=pelvis_up)
        self._x[sleeves], self._v[sleeves] = x, v
        self._all[: self.mesh.n_sim] = self._x
        if self.leg_outside_m() > self.settings.redress_over_m:  # on the pose stepped into
            self.restore(before)
            return False
        self.redresses += 1
        return True

    def leg_samples_m(self, caps: np.ndarray, side: str | None = None) -> np.ndarray:
        """(S, 3) points on the thighs' and shanks' surfaces (6 rings of 8 per capsule) of (C, 2, 3)
        capsule endpoints ``caps``, metres.

        ``side`` ``"l"`` or ``"r"``: that leg only; None: both.
        """
        legs = list(LEG_CAPSULES if side is None else (CAPSULE[f"thigh_{side}"], CAPSULE[f"shank_{side}"]))
        a, b = caps[legs, 0], caps[legs, 1]  # (C, 3)
        axis = b - a
        u = axis / np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-9)
        ref = np.where(np.abs(u[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]])
        e1 = cross(u, ref)
        e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
        e2 = cross(u, e1)
        ring = (np.cos(self._sample_ang)[None, :, None] * e1[:, None] + np.sin(self._sample_ang)[None, :, None]
                * e2[:, None])  # (C, A, 3)
        centres = a[:, None] + self._sample_t[None, :, None] * axis[:, None]  # (C, T, 3)
        r = self.body.radii_m[legs][:, None, None, None]
        return (centres[:, :, None] + r * ring[:, None]).reshape(-1, 3)

    def leg_outside_m(self, caps: np.ndarray | None = None, side: str | None = None) -> float:
        """Deepest leg-surface point outside the skirt now, metres (0 when covered); ``caps``
        (C, 2, 3) capsule endpoints, metres (``CollisionBody.endpoints_m``; None: the last
        frame's), ``side`` as :meth:`leg_samples_m`."""
        caps = self._last_pose()[0] if caps is None else caps
        out, _ = xpbd.outside_skirt(self.skirt_grid_m, self.leg_samples_m(caps, side), 0.6, HEM_ABOVE_ANKLE_M)
        return float(out.max()) if out.size else 0.0
