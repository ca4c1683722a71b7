"""The "tube-and-legs" cloth benchmark scene, in plain numpy.

One scene for every cloth solver the benchmark compares (the project's own
and the reference peers): a cylinder of cloth open at both ends (a kimono's
skirt reduced to a tube), its top ring pinned to a waist that follows the
pelvis, and two capsule legs; the right leg swings out and back.

Conventions as in the rest of kitsuke: metres, seconds, Y up, right-handed,
floor plane X-Z. The body's lateral axis runs from the right hip to the left
(+X), forward = lateral x up (+Z). A direction in the floor plane is an angle
measured from lateral toward forward.

Motion (``leg_capsules``): standing for 0.5 s, then the right leg swings about
its hip by up to ``swing_max_rad`` (35 deg) toward ``swing_heading_rad``
(135 deg: halfway between forward and the right side) over 1 s, back over 1 s
(cosine ease in and out), then stands again; 3 s in all, frames of 1/30 s.
The pelvis, and so the waist, stays still; ``pelvis_m`` is the hook for a
moving one.

Metrics (``metrics``): the largest edge strain (length / rest - 1) and the
deepest cloth vertex inside a capsule (capsule radius - distance to the
capsule's segment, at least 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Leg order in ``leg_capsules``: index 0 is the left leg (+X), 1 the right leg (-X).
LEGS = ("left", "right")


@dataclass(frozen=True)
class TubeScene:
    """The tube-and-legs scene: cloth tube, fabric, legs and their motion.

    Parameters
    ----------
    around : int
        Vertices around each ring (48).
    rings : int
        Rings from top to bottom (40), both ends included.
    radius_m : float
        Tube radius at rest.
    top_y_m, bottom_y_m : float
        Heights of the top (pinned) and bottom rings.
    mass_per_area_kg_m2 : float
        Fabric mass per area.
    stretch_limit : float
        Largest edge strain the fabric is meant to reach (0.03 = 3 %).
    friction : float
        Coulomb friction between cloth and legs.
    gravity_m_s2 : tuple of float
        Gravity vector.
    leg_radius_m : float
        Capsule radius of each leg (thigh and shank as one capsule).
    hip_half_width_m : float
        Lateral distance of each hip joint from the pelvis centre.
    hip_y_m, ankle_y_m : float
        Heights of the capsule's end points (hip and ankle joints) at rest.
    stand_s, swing_s, return_s, duration_s : float
        The motion's phases: standing, swing out, swing back; total length.
    swing_max_rad : float
        Largest swing of the right leg about its hip.
    swing_heading_rad : float
        Floor-plane direction of the swing, from lateral (+X) toward forward (+Z).
    fps : float
        Frames per second of the motion (a frame is ``1 / fps`` seconds).

    Attributes
    ----------
    rest_vertices_m : ndarray, (V, 3) float64
        Rest positions, ``V = around * rings``; vertex ``r * around + k`` is
        ring ``r`` (0 = top) at angle ``2 pi k / around`` from +X toward +Z.
    triangles : ndarray, (T, 3) int32
        ``T = 2 * around * (rings - 1)``, wound so normals point outward.
    edges : ndarray, (E, 2) int32
        Every triangle edge once (rings, verticals and one diagonal per quad), ``i < j``.
    rest_lengths_m : ndarray, (E,) float64
        Rest length of each edge.
    top_ring : ndarray, (around,) int32
        Indices of the pinned top ring.
    """

    around: int = 48
    rings: int = 40
    radius_m: float = 0.17
    top_y_m: float = 0.95
    bottom_y_m: float = 0.15
    mass_per_area_kg_m2: float = 0.25
    stretch_limit: float = 0.03
    friction: float = 0.3
    gravity_m_s2: tuple[float, float, float] = (0.0, -9.81, 0.0)
    leg_radius_m: float = 0.065
    hip_half_width_m: float = 0.09
    hip_y_m: float = 0.90
    ankle_y_m: float = 0.08
    stand_s: float = 0.5
    swing_s: float = 1.0
    return_s: float = 1.0
    duration_s: float = 3.0
    swing_max_rad: float = float(np.deg2rad(35.0))
    swing_heading_rad: float = float(np.deg2rad(135.0))
    fps: float = 30.0

    rest_vertices_m: np.ndarray = field(init=False, repr=False, compare=False)
    triangles: np.ndarray = field(init=False, repr=False, compare=False)
    edges: np.ndarray = field(init=False, repr=False, compare=False)
    rest_lengths_m: np.ndarray = field(init=False, repr=False, compare=False)
    top_ring: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.around < 3 or self.rings < 2:
            raise ValueError(f"tube needs around >= 3 and rings >= 2, got {self.around}, {self.rings}")
        if not self.top_y_m > self.bottom_y_m:
            raise ValueError("top_y_m must be above bottom_y_m")
        a, r = self.around, self.rings
        phi = 2.0 * np.pi * np.arange(a) / a
        y = np.linspace(self.top_y_m, self.bottom_y_m, r)
        verts = np.empty((r, a, 3))
        verts[:, :, 0] = self.radius_m * np.cos(phi)
        verts[:, :, 1] = y[:, None]
        verts[:, :, 2] = self.radius_m * np.sin(phi)
        verts = verts.reshape(-1, 3)

        ring = np.arange(r - 1)[:, None] * a
        k = np.arange(a)[None, :]
        k1 = (k + 1) % a
        v00 = (ring + k).ravel()  # upper ring, angle k
        v01 = (ring + k1).ravel()  # upper ring, angle k + 1
        v10 = (ring + a + k).ravel()  # lower ring, angle k
        v11 = (ring + a + k1).ravel()  # lower ring, angle k + 1
        # Angle grows from +X toward +Z, i.e. clockwise seen from above (+Y);
        # (v00, v01, v10) then has its normal pointing away from the axis.
        tris = np.concatenate(
            [np.stack([v00, v01, v10], 1), np.stack([v01, v11, v10], 1)]
        ).astype(np.int32)
        e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
        e = np.unique(np.sort(e, axis=1), axis=0).astype(np.int32)
        rest = np.linalg.norm(verts[e[:, 1]] - verts[e[:, 0]], axis=1)

        for name, value in (
            ("rest_vertices_m", verts),
            ("triangles", tris),
            ("edges", e),
            ("rest_lengths_m", rest),
            ("top_ring", np.arange(a, dtype=np.int32)),
        ):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    # ---- sizes and time -------------------------------------------------------------

    @property
    def n_vertices(self) -> int:
        """Number of cloth vertices, ``around * rings``."""
        return self.around * self.rings

    @property
    def frame_dt_s(self) -> float:
        """Length of one frame, ``1 / fps`` seconds."""
        return 1.0 / self.fps

    def n_frames(self, seconds: float | None = None) -> int:
        """Frames simulated for the first ``seconds`` of the motion (all of it by default)."""
        s = self.duration_s if seconds is None else min(float(seconds), self.duration_s)
        return round(s * self.fps)

    # ---- fabric ---------------------------------------------------------------------

    def triangle_areas_m2(self, vertices_m: np.ndarray | None = None) -> np.ndarray:
        """Triangle areas, (T,) float64, of ``vertices_m`` (V, 3) or of the rest tube."""
        v = self.rest_vertices_m if vertices_m is None else np.asarray(vertices_m, float)
        t = self.triangles
        return 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1)

    def vertex_masses_kg(self) -> np.ndarray:
        """Lumped vertex masses, (V,) float64: a third of each adjacent triangle's mass."""
        m = np.zeros(self.n_vertices)
        tri_m = self.triangle_areas_m2() * self.mass_per_area_kg_m2 / 3.0
        for c in range(3):
            np.add.at(m, self.triangles[:, c], tri_m)
        return m

    # ---- motion ---------------------------------------------------------------------

    def pelvis_m(self, t_s: float) -> np.ndarray:
        """Pelvis centre at time ``t_s``, (3,): still, on the axis at hip height."""
        return np.array([0.0, self.hip_y_m, 0.0])

    def waist_m(self, t_s: float) -> np.ndarray:
        """Pinned top-ring positions at time ``t_s``, (around, 3): the rest ring moved with the pelvis."""
        shift = self.pelvis_m(t_s) - self.pelvis_m(0.0)
        return self.rest_vertices_m[self.top_ring] + shift

    def swing_rad(self, t_s: float) -> float:
        """Right-leg swing angle at time ``t_s``: 0, cosine up to the maximum, cosine back, 0."""
        t = float(t_s) - self.stand_s
        if t <= 0.0:
            return 0.0
        if t < self.swing_s:
            return 0.5 * self.swing_max_rad * (1.0 - np.cos(np.pi * t / self.swing_s))
        t -= self.swing_s
        if t < self.return_s:
            return 0.5 * self.swing_max_rad * (1.0 + np.cos(np.pi * t / self.return_s))
        return 0.0

    def leg_capsules(self, t_s: float) -> np.ndarray:
        """Capsule end points of both legs at time ``t_s``.

        Returns
        -------
        ndarray, (2, 2, 3) float64
            ``[leg, end]``: leg 0 left, 1 right (``LEGS``); end 0 the hip, 1 the ankle.
        """
        pelvis = self.pelvis_m(t_s)
        out = np.empty((2, 2, 3))
        length_m = self.hip_y_m - self.ankle_y_m
        for leg, side in enumerate((1.0, -1.0)):
            hip = pelvis + np.array([side * self.hip_half_width_m, 0.0, 0.0])
            out[leg, 0] = hip
            out[leg, 1] = hip + np.array([0.0, -length_m, 0.0])
        a = self.swing_rad(t_s)
        if a:
            h = self.swing_heading_rad
            d = np.array([np.cos(h), 0.0, np.sin(h)])  # horizontal swing direction
            out[1, 1] = out[1, 0] + length_m * (np.sin(a) * d + np.array([0.0, -np.cos(a), 0.0]))
        return out

    def leg_capsules_many(self, times_s: np.ndarray) -> np.ndarray:
        """``leg_capsules`` at each time, (F, 2, 2, 3)."""
        return np.stack([self.leg_capsules(t) for t in np.asarray(times_s, float).ravel()])


def capsule_penetration_m(points_m: np.ndarray, capsules_m: np.ndarray, radius_m: float) -> np.ndarray:
    """Depth of each point inside the nearest capsule.

    Parameters
    ----------
    points_m : ndarray, (V, 3)
    capsules_m : ndarray, (C, 2, 3)
        Segment end points of each capsule.
    radius_m : float
        Capsule radius.

    Returns
    -------
    ndarray, (V,) float64
        ``max over capsules of (radius - distance to the segment)``, at least 0.
    """
    p = np.asarray(points_m, float)
    caps = np.asarray(capsules_m, float)
    depth = np.zeros(len(p))
    for a, b in caps:
        ab = b - a
        t = np.clip((p - a) @ ab / max(float(ab @ ab), 1e-30), 0.0, 1.0)
        d = np.linalg.norm(p - (a + t[:, None] * ab), axis=1)
        depth = np.maximum(depth, radius_m - d)
    return depth


def edge_strain(scene: TubeScene, vertices_m: np.ndarray) -> np.ndarray:
    """Strain of each edge, (E,): ``length / rest_length - 1``, of ``vertices_m`` (V, 3)."""
    v = np.asarray(vertices_m, float)
    e = scene.edges
    return np.linalg.norm(v[e[:, 1]] - v[e[:, 0]], axis=1) / scene.rest_lengths_m - 1.0


def metrics(
    scene: TubeScene,
    vertices_m: np.ndarray,
    t_s: float = 0.0,
    capsules_m: np.ndarray | None = None,
) -> dict[str, float]:
    """Largest edge strain and deepest penetration of one cloth state.

    Parameters
    ----------
    scene : TubeScene
    vertices_m : ndarray, (V, 3)
        Cloth vertex positions.
    t_s : float
        Time of the state; the legs are taken at ``scene.leg_capsules(t_s)``.
    capsules_m : ndarray, (2, 2, 3), optional
        Leg capsules to test against instead of those at ``t_s``.

    Returns
    -------
    dict
        ``max_strain``: max over edges of ``length / rest - 1`` (negative if
        every edge is compressed); ``penetration_m``: max over vertices of
        ``leg_radius_m - distance to a capsule segment``, at least 0.
    """
    v = np.asarray(vertices_m, float)
    if v.shape != (scene.n_vertices, 3):
        raise ValueError(f"vertices_m must be ({scene.n_vertices}, 3), got {v.shape}")
    caps = scene.leg_capsules(t_s) if capsules_m is None else capsules_m
    return {
        "max_strain": float(edge_strain(scene, v).max()),
        "penetration_m": float(capsule_penetration_m(v, caps, scene.leg_radius_m).max()),
    }
