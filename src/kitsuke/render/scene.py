"""A dressed body as mesh layers: the kimono, the obi, and a plain avatar where the body shows.

Layers (names key the masks): ``kimono`` (skirt, sleeves, upper body with
the garment's pattern), ``obi``, ``legs`` (thighs and shanks: hidden under
the kimono unless a leg pokes through), ``skin`` (head, forearms, hands),
``hair``, ``tabi`` (white socks) and ``zori`` (sandal soles). A ``ghost``
of the raw legs, a ``debug`` floor drawing of K and E(θ), and a
``skeleton`` overlay are extra layers the caller may add. Camera presets for the front, side and orbit
views follow the body.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from kitsuke.cloth.body import CAPSULE, CollisionBody
from kitsuke.cloth.garment import Garment
from kitsuke.cloth.mesh import GarmentMesh
from kitsuke.core.body_pose import KP, BodyPose, floor_framed_m, waist_frames
from kitsuke.core.lower_body import floor_axes
from kitsuke.errors import KitsukeInputError
from kitsuke.render.camera import Camera, Intrinsics
from kitsuke.render.mesh import Material, MeshLayer, capsule_mesh
from kitsuke.render.patterns import PATTERNS, load_pattern, make_pattern

if TYPE_CHECKING:
    from kitsuke.correction.profile import ConstraintProfile

SKIN = "#e9c9ad"
LEG_CAPSULES = ("thigh_l", "thigh_r", "shank_l", "shank_r")
PATTERN_TILE_M = 0.12  # one pattern tile per 12 cm of fabric


@dataclass(frozen=True)
class Look:
    """Materials of one garment."""

    kimono: Material
    obi: Material

    @classmethod
    def of(cls, garment: Garment, pattern: str | None = None) -> Look:
        """The garment's look; ``pattern`` (a name or an image path) overrides its own."""
        name = pattern or garment.pattern
        if name == "plain":
            tex = None
        elif name in PATTERNS:
            tex = make_pattern(name, garment.ground, garment.figure)
        elif Path(name).suffix:  # an image file: load_pattern names the file if it cannot read it
            tex = load_pattern(name)
        else:
            raise KitsukeInputError(f"pattern {name}", f"not a pattern ({', '.join(PATTERNS)}, plain) nor an image file")
        obi_tex = None if garment.obi_pattern == "plain" else make_pattern(
            garment.obi_pattern, garment.obi_colour, "#f5e6b8")
        return cls(
            Material(colour=garment.ground, pattern=tex, uv_scale=1.0 / PATTERN_TILE_M, wrap=0.55, rim=0.25),
            Material(colour=garment.obi_colour, pattern=obi_tex, uv_scale=1.0 / 0.08, wrap=0.4, rim=0.3),
        )


def _capsules(ends: np.ndarray, radii: np.ndarray, names: tuple[str, ...], n_around: int = 16) -> tuple[np.ndarray, np.ndarray]:
    verts, faces, base = [], [], 0
    for name in names:
        c = CAPSULE[name]
        v, f = capsule_mesh(ends[c, 0], ends[c, 1], float(radii[c]), n_around=n_around, n_along=8)
        verts.append(v)
        faces.append(f + base)
        base += len(v)
    return np.concatenate(verts), np.concatenate(faces)


def _merge(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    verts, faces, base = [], [], 0
    for v, f in parts:
        verts.append(v)
        faces.append(f + base)
        base += len(v)
    return np.concatenate(verts).astype(np.float32), np.concatenate(faces).astype(np.int32)


BODY_PARTS = ("legs", "skin", "hair", "tabi", "zori")


def body_layers(keypoints_m: np.ndarray, body: CollisionBody, prefix: str = "",
                parts: tuple[str, ...] = BODY_PARTS) -> list[MeshLayer]:
    """The avatar on pose ``keypoints_m`` (17, 3): legs, skin, hair, tabi and zori.

    ``parts`` picks the layers (``BODY_PARTS``); only those are built (the
    try-on draws legs, tabi and zori: the real head and hands are in the video).
    """
    kp = keypoints_m
    frame = waist_frames(kp)
    up, fwd = frame[:, 1], frame[:, 2]
    mk = lambda name, meshes, colour, **kw: MeshLayer(
        prefix + name, *_merge(meshes), material=Material(colour=colour, **kw))
    out = {}
    if "legs" in parts:
        out["legs"] = mk("legs", [_capsules(body.endpoints_m(kp), body.radii_m, LEG_CAPSULES)], SKIN,
                         wrap=0.3, rim=0.1)
    head_c = kp[KP["neck"]] + 0.13 * up
    if "skin" in parts:
        skin = [capsule_mesh(head_c - 0.02 * up, head_c + 0.02 * up, 0.095, 20, 10)]
        skin.append(capsule_mesh(kp[KP["neck"]] - 0.03 * up, kp[KP["neck"]] + 0.06 * up, 0.05, 12, 6))
        for s in "lr":
            e, w = kp[KP[f"elbow_{s}"]], kp[KP[f"wrist_{s}"]]
            d = (w - e) / max(np.linalg.norm(w - e), 1e-9)
            skin.append(capsule_mesh(e, w, 0.03, 12, 6))
            skin.append(capsule_mesh(w, w + 0.08 * d, 0.035, 12, 6))
        out["skin"] = mk("skin", skin, SKIN, wrap=0.3, rim=0.1)
    if "hair" in parts:
        hair = capsule_mesh(head_c + 0.03 * up - 0.02 * fwd, head_c + 0.06 * up - 0.03 * fwd, 0.098, 20, 10)
        out["hair"] = mk("hair", [hair], "#1d1a1c", rim=0.15)
    if "tabi" in parts or "zori" in parts:
        tabi, zori = [], []
        for s in "lr":
            a, t = kp[KP[f"ankle_{s}"]], kp[KP[f"toe_{s}"]]
            along = t - a
            length = np.linalg.norm(along)
            along = along / length if length > 1e-6 else fwd
            foot = along * [1.0, 0.0, 1.0]
            n = np.linalg.norm(foot)
            # the heel's way back: the foot's own where it points across the floor, else the body's
            # forward (a foot pointing down, 1 cm across, was drawn 17 cm flat in that 1 cm's way)
            foot = foot / n if n > 0.3 else fwd
            heel = a - 0.04 * foot
            heel[1] = max(a[1] - 0.04, 0.035)
            toe = a + 0.17 * along  # along the foot as it points, down too
            toe[1] = max(toe[1], 0.035)
            tabi.append(capsule_mesh(heel, toe, 0.035, 14, 8))
            tabi.append(capsule_mesh(a - 0.05 * up, a + 0.06 * up, 0.038, 14, 6))
            sole_h, sole_t = heel - 0.01 * foot, toe + 0.02 * foot
            # each end under its end of the tabi: held level at the lower end, the sole came away
            # from a foot that tilts (a lifted leg's toe up), a bar under the heel
            sole_h[1], sole_t[1] = max(heel[1] - 0.03, 0.008), max(toe[1] - 0.03, 0.008)
            zori.append(capsule_mesh(sole_h, sole_t, 0.012, 12, 6))
        out["tabi"] = mk("tabi", tabi, "#f4f4f0", wrap=0.4)
        out["zori"] = mk("zori", zori, "#6b4a2f")
    return [out[name] for name in BODY_PARTS if name in parts]


ARM_COVER_M = 0.008  # the kimono's shoulder over the upper arm: this much outside the arm's capsule


def _arm_covers(positions_m: np.ndarray, mesh: GarmentMesh, keypoints_m: np.ndarray, arm_radius_m: float,
                first: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each shoulder to its sleeve's attach line, where the kimono's body runs down the upper arm
    (the sleeve is sewn on 裄 − 袖幅 from the neck): with the arms raised the sleeves hung clear of
    the shoulders, the upper arm between them drawn by nothing. Capsules of the arm's radius plus
    ``ARM_COVER_M``: vertices (V, 3) m, faces (F, 3) from vertex ``first``, UVs (V, 2) m along and
    round them."""
    verts: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    uvs: list[np.ndarray] = []
    pins = mesh.sleeve_pins
    for i, side in enumerate("lr"):
        start = positions_m[pins[(pins[:, 1] == i) & (pins[:, 2] == 0), 0]].mean(axis=0)
        joint = keypoints_m[KP[f"shoulder_{side}"]]
        down = (start - joint) / max(float(np.linalg.norm(start - joint)), 1e-9)
        shoulder = joint + arm_radius_m * down  # its round end not above the shoulder: the upper body's there
        v, f = capsule_mesh(shoulder, start, arm_radius_m + ARM_COVER_M, 16, 6)
        along = (v - shoulder) @ down
        ring = np.arange(len(v)) % 16 * (2 * math.pi / 16) * (arm_radius_m + ARM_COVER_M)
        faces.append(f + first + sum(len(x) for x in verts))
        verts.append(v)
        uvs.append(np.stack([ring, along], 1))
    return np.concatenate(verts), np.concatenate(faces), np.concatenate(uvs)


def kimono_layers(positions_m: np.ndarray, mesh: GarmentMesh, look: Look, keypoints_m: np.ndarray | None = None,
                  body: CollisionBody | None = None) -> list[MeshLayer]:
    """The garment's vertices (N, 3) as the ``kimono`` and ``obi`` layers; given the pose's
    ``keypoints_m`` (17, 3) and the collision ``body`` (its upper arms' radius), the kimono also
    covers each upper arm from the shoulder to its sleeve (``_arm_covers``)."""
    x = positions_m.astype(np.float32)
    uv = mesh.uv_m.astype(np.float32)  # fixed on the fabric (a sleeve's mirrored at build: ClothSimulation.build)
    obi = mesh.pieces["obi"]  # the last piece: each layer gets only its own vertices
    main = np.concatenate([mesh.pieces[n].faces for n in ("skirt", "sleeve_l", "sleeve_r", "upper")])
    x_main, uv_main = x[: obi.start], uv[: obi.start]
    if keypoints_m is not None and body is not None:
        arm_radius_m = float(body.radii_m[CAPSULE["upper_arm_l"]])
        cv, cf, cuv = _arm_covers(positions_m, mesh, keypoints_m, arm_radius_m, obi.start)
        x_main = np.concatenate([x_main, cv.astype(np.float32)])
        uv_main = np.concatenate([uv_main, cuv.astype(np.float32)])
        main = np.concatenate([main, cf])
    return [
        MeshLayer("kimono", x_main, main.astype(np.int32), uv=uv_main, material=look.kimono),
        MeshLayer("obi", x[obi.start: obi.stop], (obi.faces - obi.start).astype(np.int32),
                  uv=uv[obi.start: obi.stop], material=look.obi),
    ]


DEBUG_COLOURS = {"knee": "#e0b020", "ankle": "#20b8e0"}  # the floor drawing's levels: yellow, cyan
DEBUG_KEY = "floor: K (thick) and E (thin), knees yellow, ankles cyan"  # a panel's key to them


def floor_debug_layers(keypoints_m: np.ndarray, profile: ConstraintProfile, y_m: float = 0.004) -> list[MeshLayer]:
    """K's ellipses at knee and ankle level and the E(θ) outline, drawn flat on the floor at
    height ``y_m`` (thin capsules), one layer per level in ``DEBUG_COLOURS``; ``keypoints_m``
    (17, 3) one frame's keypoints (``KP``), metres."""
    from kitsuke.correction.region import ETable, region_from_pair

    kp = keypoints_m
    lat, fwd, _ = floor_axes(kp[KP["hip_l"]], kp[KP["hip_r"]])
    layers = []
    for level in ("knee", "ankle"):
        parts = []
        table = ETable(profile.level(level))
        a, b = kp[KP[f"{level}_l"]], kp[KP[f"{level}_r"]]
        e = region_from_pair(a[0], a[2], b[0], b[2], lat[0], lat[2], table)
        t = np.linspace(0, 2 * np.pi, 33)
        px = e.cx + e.a * np.cos(t) * e.ux - e.b * np.sin(t) * e.uz
        pz = e.cz + e.a * np.cos(t) * e.uz + e.b * np.sin(t) * e.ux
        pts = np.stack([px, np.full_like(px, y_m), pz], 1)
        parts += [capsule_mesh(p, q, 0.004, 6, 2) for p, q in itertools.pairwise(pts)]
        # E(θ): where the right joint may go about the left one (uncrossed line directions)
        th = np.linspace(0.0, np.pi, 37)[:-1]
        tp = np.where(th <= np.pi / 2, th, th - np.pi)
        order = np.argsort(tp)
        e_m = profile.level(level).E(th)[order]
        tp = tp[order]
        ring = a[None, :] - e_m[:, None] * (np.cos(tp)[:, None] * lat + np.sin(tp)[:, None] * fwd)
        ring[:, 1] = y_m
        parts += [capsule_mesh(p, q, 0.003, 6, 2) for p, q in itertools.pairwise(ring)]
        layers.append(MeshLayer(f"debug_{level}", *_merge(parts),
                                material=Material(colour=DEBUG_COLOURS[level], ambient=1.0, wrap=1.0)))
    return layers


SKELETON_BONES = (
    ("pelvis", "hip_l"), ("pelvis", "hip_r"), ("hip_l", "knee_l"), ("hip_r", "knee_r"),
    ("knee_l", "ankle_l"), ("knee_r", "ankle_r"), ("ankle_l", "toe_l"), ("ankle_r", "toe_r"),
    ("pelvis", "chest"), ("chest", "neck"), ("neck", "shoulder_l"), ("neck", "shoulder_r"),
    ("shoulder_l", "elbow_l"), ("shoulder_r", "elbow_r"), ("elbow_l", "wrist_l"), ("elbow_r", "wrist_r"),
)


def skeleton_layer(keypoints_m: np.ndarray) -> MeshLayer:
    """The (17, 3) keypoints' (``KP``, metres) bones as thin sticks (a debugging overlay, drawn
    over everything)."""
    kp = keypoints_m
    parts = [capsule_mesh(kp[KP[a]], kp[KP[b]], 0.008, 8, 2) for a, b in SKELETON_BONES]
    return MeshLayer("skeleton", *_merge(parts), material=Material(colour="#20c060", ambient=1.0, wrap=1.0))


VIEWS = ("front", "side", "orbit")  # the cameras view_camera places


HEAD_ABOVE_NECK_M = 0.30  # the top of the head (and a little room) above the neck keypoint
VIEW_TOP_M = 1.80  # the default camera shows up to about this height, from the floor up
VIEW_BOTTOM_M = -0.155  # and down to about this (the feet and a strip of floor)


def frame_top_m(pose: BodyPose) -> float:
    """How high a clip's camera must see, metres: the head's top over most of the clip
    (the neck's 95th percentile height plus ``HEAD_ABOVE_NECK_M``)."""
    return float(np.percentile(pose.keypoints_m[:, KP["neck"], 1], 95)) + HEAD_ABOVE_NECK_M


SIDE_ROOM_M = 0.6  # how far ahead of or behind the pelvis a side view keeps in view unmoved, metres


def frame_floor_m(poses: list[BodyPose]) -> float:
    """The floor a clip's cameras frame, metres up (``body_pose.floor_framed_m``), the lowest of
    ``poses`` (every body drawn in the clip's panels): a file with its origin at the hips was framed
    on Y = 0 and showed the head and the obi."""
    return min(floor_framed_m(p.keypoints_m) for p in poses)


def _about_pelvis_m(keypoints_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, 17, 3) keypoints -> (F, 17) each, their offsets from the pelvis along the body's
    lateral and forward in the floor plane (``floor_axes``), metres."""
    kp = keypoints_m
    lat_ax, fwd_ax, _ = floor_axes(kp[:, KP["hip_l"]], kp[:, KP["hip_r"]])
    rel = kp - kp[:, :1]
    return np.einsum("fkj,fj->fk", rel, lat_ax), np.einsum("fkj,fj->fk", rel, fwd_ax)


def _extent_middle_m(poses: list[BodyPose], axis: int) -> float:
    """0 where the keypoints stay within ``SIDE_ROOM_M`` of the pelvis along the body's lateral
    (``axis`` 0) or forward (1) on all but 1 % of frames, else the middle of their extent, metres."""
    lo, hi = 0.0, 0.0
    for pose in poses:
        along = _about_pelvis_m(pose.keypoints_m)[axis]
        lo = min(lo, float(np.percentile(along.min(axis=1), 1)))
        hi = max(hi, float(np.percentile(along.max(axis=1), 99)))
    return 0.0 if max(-lo, hi) <= SIDE_ROOM_M else 0.5 * (lo + hi)


def frame_ahead_m(poses: list[BodyPose]) -> float:
    """How far ahead of the pelvis a clip's side camera looks, metres along the body's heading
    (``_extent_middle_m``: the front lift's foot, 0.95 m ahead, and its ghost ran off the panel's
    edge). ``poses``: every body drawn in the clip's panels."""
    return _extent_middle_m(poses, 1)


def frame_aside_m(poses: list[BodyPose]) -> float:
    """How far to the body's left of the pelvis a clip's front camera looks, metres along its
    lateral (the side spread's raw foot, out 0.8 m, ran off the front panel's edge)."""
    return _extent_middle_m(poses, 0)


VIEW_DISTANCE_M = 3.4  # the default camera's distance from its target
VIEW_FOV_DEG = 32.0  # and its vertical field of view
VIEW_CENTRE_M = 0.82  # the default camera's target above the floor
EYE_ABOVE_TARGET_M = 0.15  # and its eye above that
FRAME_MARGIN_M = 0.15  # room kept round the drawn keypoints: a limb's radius, a hand, a sleeve's edge
SOLE_MARGIN_M = 0.05  # and below them: a sole under its toe keypoint, a strip of floor


@dataclass(frozen=True)
class ViewFrame:
    """What one view of a clip keeps in view (``clip_framing``), metres.

    Attributes
    ----------
    top_m, bottom_m
        The highest and lowest points kept in view, heights in the world (None: the default
        frame's, ``VIEW_TOP_M`` and ``VIEW_BOTTOM_M`` above the floor).
    half_width_m
        How far either side of the view's target it keeps in view across the frame, at the
        target's depth (0: the default frame's width).
    """

    top_m: float | None = None
    bottom_m: float | None = None
    half_width_m: float = 0.0


@dataclass(frozen=True)
class Framing:
    """One camera frame per view for every panel of a clip (``clip_framing``), so that
    uncorrected and corrected share it; metres.

    Attributes
    ----------
    floor_m
        The floor's height framed (``frame_floor_m``).
    ahead_m, aside_m
        How far ahead of the pelvis the side view looks, and how far to its left the front view
        (``frame_ahead_m``, ``frame_aside_m``).
    views
        ``VIEWS`` name -> its ``ViewFrame`` (a view not named: the default frame).
    """

    floor_m: float = 0.0
    ahead_m: float = 0.0
    aside_m: float = 0.0
    views: Mapping[str, ViewFrame] = field(default_factory=dict)

    def camera(self, view: str, keypoints_m: np.ndarray, width_px: int, height_px: int, t_s: float = 0.0) -> Camera:
        """``view_camera`` for ``view`` on the (17, 3) pose ``keypoints_m`` (metres) at ``t_s``
        seconds into the clip (the orbit's clock), in this frame."""
        vf = self.views.get(view, ViewFrame())
        return view_camera(view, keypoints_m, width_px, height_px, t_s, top_m=vf.top_m, ahead_m=self.ahead_m,
                           floor_m=self.floor_m, aside_m=self.aside_m, half_width_m=vf.half_width_m,
                           bottom_m=vf.bottom_m)


def clip_framing(poses: list[BodyPose], ghosts: list[BodyPose | None] | None = None) -> Framing:
    """The frame that keeps every drawn body of a clip in view on every frame, in each view.

    The head's top over most of the clip sets the height (``frame_top_m``), the side and front
    views look off the pelvis where the body reaches far (``frame_ahead_m``, ``frame_aside_m``),
    and each view's camera then moves back where a keypoint, ``FRAME_MARGIN_M`` round it
    (``SOLE_MARGIN_M`` below), would leave its frame: the jete's split feet, the arabesque's
    hands over its head and the leg above hip's raw foot, raised toward the front camera, ran
    off their panels. A keypoint nearer the camera than the target is enlarged as the default
    camera (``VIEW_DISTANCE_M`` away) sees it; once moved back the camera sees it smaller,
    and one behind a little larger than that, which the margin takes. The orbit view, turning
    round the pelvis, keeps each keypoint's whole distance from it across the floor.

    Parameters
    ----------
    poses
        The panels' bodies, F frames each (they set the floor and the head's height).
    ghosts
        For each pose, the raw legs drawn over it (raised to its pelvis, as the panel draws
        them; its frames past the pose's never drawn), or None; None: no ghosts.

    Returns
    -------
    Framing
        One ``ViewFrame`` for each of ``VIEWS``.
    """
    ghosts = [None] * len(poses) if ghosts is None else list(ghosts)
    if len(ghosts) != len(poses):
        raise ValueError(f"one ghost (or None) for each of the {len(poses)} poses, got {len(ghosts)}")
    shown = list(poses)  # every body drawn, ghosts cut to their pose's frames
    drawn = [p.keypoints_m for p in poses]
    for pose, ghost in zip(poses, ghosts, strict=True):
        if ghost is not None:  # on its pose's pelvis
            ghost = ghost.first(min(pose.n_frames, ghost.n_frames))
            kp = ghost.keypoints_m.copy()
            kp[..., 1] += (pose.keypoints_m[: len(kp), KP["pelvis"], 1] - kp[:, KP["pelvis"], 1])[:, None]
            shown.append(ghost)
            drawn.append(kp)
    floor_m = frame_floor_m(list(poses))
    ahead_m, aside_m = frame_ahead_m(shown), frame_aside_m(shown)
    head_m = max(frame_top_m(p) for p in poses)
    eye_y = floor_m + VIEW_CENTRE_M + EYE_ABOVE_TARGET_M  # the default camera's eye
    top = dict.fromkeys(VIEWS, head_m)
    low: dict[str, float | None] = dict.fromkeys(VIEWS, None)
    half = dict.fromkeys(VIEWS, 0.0)
    for kp in drawn:
        lat, fwd = _about_pelvis_m(kp)
        # the orbit's: a point out r from the pelvis across the floor is, at some angle of the turn,
        # straight toward its camera (enlarged the most), and at another seen widest across,
        # r / sqrt(1 - (r / D)^2), where its angle's cosine is r / D
        out = np.minimum(np.hypot(lat, fwd), VIEW_DISTANCE_M - 0.5)
        orbit_across = out / np.sqrt(1.0 - (out / VIEW_DISTANCE_M) ** 2)
        # each view: across the frame from its target as the default camera sees it, and toward its
        # camera (the side's is on the right)
        for view, across, toward in (("front", lat - aside_m, fwd), ("side", fwd - ahead_m, -lat),
                                     ("orbit", None, out)):
            grow = VIEW_DISTANCE_M / np.maximum(VIEW_DISTANCE_M - toward, 0.5)  # nearer: larger
            seen = orbit_across if across is None else np.abs(across) * grow
            half[view] = max(half[view], float(seen.max()) + FRAME_MARGIN_M)
            seen_y = eye_y + (kp[..., 1] - eye_y) * grow  # where it looks to be at the target's depth
            top[view] = max(top[view], float(seen_y.max()) + FRAME_MARGIN_M)
            lowest = float(seen_y.min()) - SOLE_MARGIN_M
            lowest_yet = low[view]
            if lowest < floor_m + VIEW_BOTTOM_M and (lowest_yet is None or lowest < lowest_yet):
                low[view] = lowest
    return Framing(floor_m, ahead_m, aside_m, {v: ViewFrame(top[v], low[v], half[v]) for v in VIEWS})


def view_camera(view: str, keypoints_m: np.ndarray, width_px: int, height_px: int, t_s: float = 0.0,
                distance_m: float = VIEW_DISTANCE_M, fov_deg: float = VIEW_FOV_DEG, top_m: float | None = None,
                ahead_m: float = 0.0, floor_m: float = 0.0, aside_m: float = 0.0, half_width_m: float = 0.0,
                bottom_m: float | None = None) -> Camera:
    """A camera on the body: ``front`` (facing it), ``side`` (from its right) or ``orbit`` (turning 20°/s),
    about the body's heading in the floor plane (the eye at one height whatever the hips' roll).

    ``top_m``: the highest point to keep in view (``frame_top_m``; None: ``VIEW_TOP_M`` above
    the floor). A body taller than the default view (``VIEW_TOP_M``, a 1.8 m head) is framed
    floor to head by moving back; the frame of a shorter one is the default. ``ahead_m``: the side view looks this far ahead of
    the pelvis (``frame_ahead_m``), the front view this far to its left (``aside_m``,
    ``frame_aside_m``). ``floor_m``: the height of the floor framed
    (``frame_floor_m``); ``top_m`` is a height in the world, as the keypoints'. ``half_width_m``:
    how far either side of the target, across the frame at its depth, to keep in view; the
    camera moves back where the frame is narrower (``Framing``, ``clip_framing``); ``bottom_m``
    likewise the lowest point to keep in view, a height in the world (None: ``VIEW_BOTTOM_M``
    above the floor).
    """
    kp = keypoints_m
    # the body's heading in the floor plane: the hips' own axis rolls (35 deg on the leg above hip),
    # and the side camera's eye went up and down with it, from -2.6 to 3.0 m over the shared clips
    lat, fwd, _ = floor_axes(kp[..., KP["hip_l"], :], kp[..., KP["hip_r"], :])
    centre_y = VIEW_CENTRE_M
    top_m = VIEW_TOP_M if top_m is None else top_m - floor_m  # above the floor
    bottom_m = VIEW_BOTTOM_M if bottom_m is None else bottom_m - floor_m
    if top_m > VIEW_TOP_M or bottom_m < VIEW_BOTTOM_M:
        top_m, bottom_m = max(top_m, VIEW_TOP_M), min(bottom_m, VIEW_BOTTOM_M)
        centre_y = 0.5 * (top_m + bottom_m)
        distance_m *= (top_m - bottom_m) / (VIEW_TOP_M - VIEW_BOTTOM_M)
    across = math.tan(math.radians(fov_deg) / 2.0) * width_px / height_px  # half width seen per metre away
    distance_m = max(distance_m, half_width_m / across)
    target = np.array([kp[0, 0], floor_m + centre_y, kp[0, 2]])
    if view == "front":
        d = fwd
        target = target + aside_m * lat
    elif view == "side":
        d = -lat
        target = target + ahead_m * fwd
    elif view == "orbit":
        ang = math.radians(20.0 * t_s)
        d = math.cos(ang) * fwd - math.sin(ang) * lat
    else:
        raise ValueError(f"view must be one of {', '.join(VIEWS)}, got {view!r}")
    eye = target + distance_m * d + np.array([0.0, EYE_ABOVE_TARGET_M, 0.0])
    return Camera.look_at(Intrinsics.from_fov(width_px, height_px, math.radians(fov_deg)), eye, target)
