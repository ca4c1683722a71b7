"""The tube-and-legs scene in Newton's Style3D cloth solver (NVIDIA Warp, CPU backend here).

Newton (``pip install newton``) is NVIDIA's physics engine on Warp; its
``SolverStyle3D`` is a projective-dynamics cloth solver (implicit Euler, PCG).
Here:

- the tube is one Style3D cloth mesh whose rest shape (its "panel") is the
  tube unrolled: ``u`` round the tube (weft), ``v`` down it (warp), so the
  seam where ring index 47 meets 0 is sewn in 3-D and open only in the panel;
- the top ring's particles are made inactive (kinematic) and written to
  ``scene.waist_m(t)`` before every substep;
- each leg is a kinematic capsule body whose pose is set before every
  substep (``state_in`` at t, ``state_out`` at t + dt, which the solver's
  body contact reads as the body's motion over the step); particle-capsule
  contacts are regenerated each substep;
- cloth self-collision is off (``self_collision=False``), as in the MuJoCo
  peer: a single-layer tube round two legs has little to self-collide and the
  benchmark compares stretch against penetration.

Usage: ``run(scene, seconds)`` -> a dict for ``benchmarks.peers.PeerResult``.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from benchmarks.peers.scene import TubeScene, metrics


@dataclass(frozen=True)
class Style3DSettings:
    """Solver settings of the Newton Style3D peer.

    Parameters
    ----------
    substeps : int
        Solver steps per 1/30 s frame.
    iterations : int
        Non-linear (projective dynamics) iterations per step.
    linear_iterations : int
        PCG iterations per non-linear iteration.
    stretch_ke_n_m : float
        Membrane stiffness along weft and warp (N/m: force per width per unit strain).
    shear_ke_n_m : float
        In-plane shear stiffness (N/m).
    bend_ke : float
        Bending stiffness (Style3D's ``edge_aniso_ke``, N m).
    contact_ke_n_m : float
        Particle-capsule penalty stiffness.
    contact_kd : float
        Particle-capsule contact damping.
    particle_radius_m : float
        Contact radius of each cloth particle.
    contact_gap_m : float
        Extra detection distance for particle-capsule contacts.
    self_collision : bool
        Keep Style3D's cloth-cloth contacts (vertex-face, edge-edge, untangling).
    """

    substeps: int = 5
    iterations: int = 8
    linear_iterations: int = 10
    stretch_ke_n_m: float = 2.0e3
    shear_ke_n_m: float = 2.0e2
    bend_ke: float = 1.0e-5
    contact_ke_n_m: float = 2.0e3
    contact_kd: float = 1.0e-5
    particle_radius_m: float = 2.0e-3
    contact_gap_m: float = 1.0e-2
    self_collision: bool = False


def _capsule_transform(wp, hip_m: np.ndarray, ankle_m: np.ndarray):
    """Pose of a capsule body whose local Z runs from ``hip_m`` (3,) to ``ankle_m`` (3,)."""
    axis = ankle_m - hip_m
    axis = axis / np.linalg.norm(axis)
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ axis)
    v = np.cross(z, axis)
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        q = wp.quat_identity() if c > 0 else wp.quat_from_axis_angle(wp.vec3(1.0, 0.0, 0.0), np.pi)
    else:
        q = wp.quat_from_axis_angle(wp.vec3(*(v / s)), float(np.arctan2(s, c)))
    return wp.transform(wp.vec3(*(0.5 * (hip_m + ankle_m))), q)


def _body_poses(wp, scene: TubeScene, t_s: float) -> np.ndarray:
    """Body poses of both legs at ``t_s`` as a (2, 7) float32 array (p, q xyzw)."""
    caps = scene.leg_capsules(t_s)
    return np.array([list(_capsule_transform(wp, a, b)) for a, b in caps], dtype=np.float32)


def run(scene: TubeScene, seconds: float, settings: Style3DSettings | None = None) -> dict:
    """Simulate the first ``seconds`` of the scene in Newton Style3D.

    Parameters
    ----------
    scene : TubeScene
    seconds : float
        Length of motion to simulate (capped at ``scene.duration_s``).
    settings : Style3DSettings, optional

    Returns
    -------
    dict
        ``ms_per_frame`` (mean wall time of frames 2..N, ms per 1/30 s frame),
        ``warmup_s`` (wall time of frame 1, kernel compilation included),
        ``max_strain``, ``penetration_m`` (max over frames), ``frames``,
        ``per_frame`` (list of dicts: ``ms``, ``max_strain``, ``penetration_m``),
        ``notes``, ``versions``, ``settings``.
    """
    import warp as wp

    wp.config.quiet = True  # before newton's import initialises warp
    import newton
    from newton.solvers import SolverStyle3D, style3d

    cfg = settings or Style3DSettings()
    wp.init()
    wp.config.quiet = True  # again: newton's import may have reset it
    wp.config.verbose = False
    device = "cpu"
    t_build = time.perf_counter()

    builder = newton.ModelBuilder(up_axis=newton.Axis.Y, gravity=tuple(scene.gravity_m_s2))
    SolverStyle3D.register_custom_attributes(builder)

    # Panel: the tube unrolled; a seam column (index `around`) closes the last quads.
    a, r = scene.around, scene.rings
    arc_m = 2.0 * np.pi * scene.radius_m / a
    drop_m = (scene.top_y_m - scene.bottom_y_m) / (r - 1)
    u = np.arange(a + 1) * arc_m
    v = np.arange(r) * drop_m
    panel = np.stack(np.meshgrid(u, v), -1).reshape(-1, 2)  # (r * (a + 1), 2), index ring * (a+1) + k
    tri = scene.triangles
    ring_of = tri // a
    k_of = tri % a
    # A triangle touching the seam has angles {a - 1, 0}: its 0s become column `a` in the panel.
    seam = (k_of == 0) & (k_of.max(1, keepdims=True) == a - 1)
    panel_tri = ring_of * (a + 1) + np.where(seam, a, k_of)

    style3d.add_cloth_mesh(
        builder,
        pos=wp.vec3(0.0, 0.0, 0.0),
        rot=wp.quat_identity(),
        vel=wp.vec3(0.0, 0.0, 0.0),
        vertices=scene.rest_vertices_m.tolist(),
        indices=tri.ravel().tolist(),
        panel_verts=panel.tolist(),
        panel_indices=panel_tri.ravel().tolist(),
        density=scene.mass_per_area_kg_m2,
        tri_aniso_ke=wp.vec3(cfg.stretch_ke_n_m, cfg.stretch_ke_n_m, cfg.shear_ke_n_m),
        edge_aniso_ke=wp.vec3(cfg.bend_ke, cfg.bend_ke, cfg.bend_ke),
        particle_radius=cfg.particle_radius_m,
    )
    half_height_m = 0.5 * (scene.hip_y_m - scene.ankle_y_m)
    shape_cfg = newton.ModelBuilder.ShapeConfig(mu=scene.friction)
    poses0 = _body_poses(wp, scene, 0.0)
    for leg in range(2):
        body = builder.add_body(xform=wp.transform(*poses0[leg]), is_kinematic=True, label=f"leg{leg}")
        builder.add_shape_capsule(body, radius=scene.leg_radius_m, half_height=half_height_m, cfg=shape_cfg)
    model = builder.finalize(device=device)

    pinned = scene.top_ring
    flags = model.particle_flags.numpy()
    flags[pinned] &= ~int(newton.ParticleFlags.ACTIVE)
    model.particle_flags = wp.array(flags, dtype=model.particle_flags.dtype, device=device)
    model.soft_contact_ke = cfg.contact_ke_n_m
    model.soft_contact_kd = cfg.contact_kd
    model.soft_contact_mu = scene.friction  # mixed with the shape's mu as sqrt(mu_a mu_b)

    solver = SolverStyle3D(
        model,
        config=SolverStyle3D.Config(iterations=cfg.iterations, linear_iterations=cfg.linear_iterations),
    )
    if not cfg.self_collision:
        solver.collision.stiff_vf = solver.collision.stiff_ee = solver.collision.stiff_ef = 0.0
    pipeline = newton.CollisionPipeline(model, soft_contact_gap=cfg.contact_gap_m)
    contacts = pipeline.contacts()
    state_0, state_1 = model.state(), model.state()
    control = model.control()
    build_s = time.perf_counter() - t_build

    frame_dt = scene.frame_dt_s
    dt = frame_dt / cfg.substeps
    n_frames = scene.n_frames(seconds)
    per_frame = []
    t_s = 0.0
    for _ in range(n_frames):
        t0 = time.perf_counter()
        for _ in range(cfg.substeps):
            # Views on CPU arrays: writing them writes the simulation state.
            state_0.body_q.numpy()[:] = _body_poses(wp, scene, t_s)
            state_1.body_q.numpy()[:] = _body_poses(wp, scene, t_s + dt)
            q = state_0.particle_q.numpy()
            q[pinned] = scene.waist_m(t_s + dt)
            state_0.particle_qd.numpy()[pinned] = 0.0
            pipeline.collide(state_0, contacts)
            state_0.clear_forces()
            solver.step(state_0, state_1, control, contacts, dt)
            state_0, state_1 = state_1, state_0
            t_s += dt
        wp.synchronize()
        ms = (time.perf_counter() - t0) * 1e3
        x = state_0.particle_q.numpy().astype(np.float64)
        if not np.all(np.isfinite(x)):
            raise FloatingPointError(f"Newton Style3D: non-finite positions at t = {t_s:.3f} s")
        m = metrics(scene, x, t_s)
        per_frame.append({"ms": ms, **m})

    timed = [f["ms"] for f in per_frame[1:]] or [per_frame[0]["ms"]]
    return {
        "ms_per_frame": float(np.mean(timed)),
        "warmup_s": per_frame[0]["ms"] / 1e3 + build_s,
        "max_strain": max(f["max_strain"] for f in per_frame),
        "penetration_m": max(f["penetration_m"] for f in per_frame),
        "frames": n_frames,
        "per_frame": per_frame,
        "final_vertices_m": state_0.particle_q.numpy().astype(np.float64),
        "notes": (
            f"Newton {newton.__version__} SolverStyle3D on warp {wp.__version__} {device}; "
            f"{cfg.substeps} substeps x {cfg.iterations} PD iterations x {cfg.linear_iterations} PCG; "
            f"kinematic capsules, contacts each substep; self-collision {'on' if cfg.self_collision else 'off'}; "
            f"warm-up = model build + solver set-up + first frame (kernel compilation, cached after the first run)"
        ),
        "versions": {"newton": newton.__version__, "warp": wp.__version__},
        "settings": asdict(cfg),
    }
