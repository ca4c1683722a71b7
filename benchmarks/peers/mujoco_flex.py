"""The tube-and-legs scene in MuJoCo's flex cloth (``pip install mujoco``).

The MJCF is written here from the scene's mesh:

- the tube is one 2-D ``flexcomp type="direct"`` (the scene's vertices and
  triangles as given); every vertex is a body with three slide joints;
- the fabric's stretch limit is MuJoCo's edge equality constraint
  (``<edge equality="true">``: every mesh edge held at its rest length by a
  soft constraint, ``solref`` below), MuJoCo's stable choice for cloth at
  large time steps; there is no bending stiffness;
- vertex masses are set after compilation to the scene's lumped masses
  (``TubeScene.vertex_masses_kg``);
- the top ring is pinned (``<pin>``) to the world body. The scene's pelvis
  is still, so the waist is too; ``run`` refuses a scene whose waist moves
  (a moving waist would need the flexcomp inside a mocap body);
- each leg is a capsule geom on a mocap body whose pose is set before
  every step; friction ``scene.friction``, condim 3;
- cloth self-collision is off (``selfcollide="none"``), as in the Newton peer.

Usage: ``run(scene, seconds)`` -> a dict for ``benchmarks.peers.PeerResult``.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from benchmarks.peers.scene import TubeScene, metrics


@dataclass(frozen=True)
class FlexSettings:
    """Solver settings of the MuJoCo flex peer.

    Parameters
    ----------
    substeps : int
        ``mj_step`` calls per 1/30 s frame (time step ``1 / (30 substeps)``).
    solver : str
        MuJoCo constraint solver (``CG``; ``Newton`` factors a dense
        ``nv x nv`` matrix, 5,616 dofs here).
    iterations : int
        Constraint solver iterations per step.
    integrator : str
        ``implicitfast`` (stable with the damping of the vertex joints).
    edge_solref : tuple of float
        (time constant s, damping ratio) of the edge equality constraints.
    edge_solimp : tuple of float
        (dmin, dmax, width) impedance of the edge constraints (MuJoCo's default 0.9 0.95 0.001).
    contact_solref : tuple of float
        (time constant s, damping ratio) of cloth-leg contacts.
    contact_solimp : tuple of float
        (dmin, dmax, width) impedance of cloth-leg contacts.
    vertex_radius_m : float
        Collision radius of each flex vertex.
    edge_damping : float
        Damping of the passive edge forces (MuJoCo `edge damping`).
    """

    substeps: int = 10
    solver: str = "CG"
    iterations: int = 60
    integrator: str = "implicitfast"
    edge_solref: tuple[float, float] = (0.0067, 1.0)
    edge_solimp: tuple[float, float, float] = (0.95, 0.99, 0.001)
    contact_solref: tuple[float, float] = (0.0067, 1.0)
    contact_solimp: tuple[float, float, float] = (0.99, 0.999, 0.001)
    vertex_radius_m: float = 2.0e-3
    edge_damping: float = 1.0e-3


def _capsule_pose(hip_m: np.ndarray, ankle_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre (3,) and MuJoCo quaternion (4,) w x y z of a capsule whose local Z runs hip to ankle."""
    axis = (ankle_m - hip_m) / np.linalg.norm(ankle_m - hip_m)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, axis)
    s = float(np.linalg.norm(v))
    c = float(z @ axis)
    if s < 1e-12:
        q = np.array([1.0, 0.0, 0.0, 0.0]) if c > 0 else np.array([0.0, 1.0, 0.0, 0.0])
    else:
        half = 0.5 * np.arctan2(s, c)
        q = np.concatenate([[np.cos(half)], np.sin(half) * v / s])
    return 0.5 * (hip_m + ankle_m), q


def build_mjcf(scene: TubeScene, settings: FlexSettings) -> str:
    """MJCF of the scene: the flex tube, its pinned top ring and two mocap capsule legs."""
    cfg = settings
    pts = " ".join(f"{x:.7g}" for x in scene.rest_vertices_m.ravel())
    els = " ".join(str(i) for i in scene.triangles.ravel())
    pins = " ".join(str(i) for i in scene.top_ring)
    dt = scene.frame_dt_s / cfg.substeps
    g = " ".join(f"{x:g}" for x in scene.gravity_m_s2)
    half_m = 0.5 * (scene.hip_y_m - scene.ankle_y_m)
    legs = []
    for leg, (hip, ankle) in enumerate(scene.leg_capsules(0.0)):
        pos, quat = _capsule_pose(hip, ankle)
        legs.append(
            f'<body name="leg{leg}" mocap="true" pos="{pos[0]:g} {pos[1]:g} {pos[2]:g}" '
            f'quat="{quat[0]:g} {quat[1]:g} {quat[2]:g} {quat[3]:g}">'
            f'<geom type="capsule" size="{scene.leg_radius_m:g} {half_m:g}" '
            f'friction="{scene.friction:g} 0.005 0.0001" condim="3"/></body>'
        )
    es, ed = cfg.edge_solref
    cs, cd = cfg.contact_solref
    ei = " ".join(f"{x:g}" for x in cfg.edge_solimp)
    ci = " ".join(f"{x:g}" for x in cfg.contact_solimp)
    return f"""<mujoco model="kitsuke-tube-and-legs">
  <option timestep="{dt:.9g}" gravity="{g}" solver="{cfg.solver}" iterations="{cfg.iterations}"
          integrator="{cfg.integrator}" cone="pyramidal"/>
  <size memory="200M"/>
  <worldbody>
    {"".join(legs)}
    <flexcomp name="tube" type="direct" dim="2" radius="{cfg.vertex_radius_m:g}"
              mass="{scene.vertex_masses_kg().sum():.9g}" point="{pts}" element="{els}">
      <edge equality="true" solref="{es:g} {ed:g}" solimp="{ei}" damping="{cfg.edge_damping:g}"/>
      <contact condim="3" friction="{scene.friction:g} 0.005 0.0001" selfcollide="none"
               solref="{cs:g} {cd:g}" solimp="{ci}"/>
      <pin id="{pins}"/>
    </flexcomp>
  </worldbody>
</mujoco>
"""


def run(scene: TubeScene, seconds: float, settings: FlexSettings | None = None) -> dict:
    """Simulate the first ``seconds`` of the scene in MuJoCo flex.

    Parameters
    ----------
    scene : TubeScene
    seconds : float
        Length of motion to simulate (capped at ``scene.duration_s``).
    settings : FlexSettings, optional

    Returns
    -------
    dict
        ``ms_per_frame`` (mean wall time of frames 2..N, ms per 1/30 s frame),
        ``warmup_s`` (MJCF compilation + first frame), ``max_strain``,
        ``penetration_m`` (max over frames), ``frames``, ``per_frame`` (list
        of dicts: ``ms``, ``max_strain``, ``penetration_m``), ``notes``,
        ``versions``, ``settings``.
    """
    import mujoco

    cfg = settings or FlexSettings()
    if not np.allclose(scene.pelvis_m(scene.duration_s), scene.pelvis_m(0.0)) or not np.allclose(
        scene.pelvis_m(0.5 * scene.duration_s), scene.pelvis_m(0.0)
    ):
        raise NotImplementedError("MuJoCo flex peer: the top ring is pinned to the world; the waist must stay still")
    t_build = time.perf_counter()
    model = mujoco.MjModel.from_xml_string(build_mjcf(scene, cfg))
    if model.nflexvert != scene.n_vertices:
        raise RuntimeError(f"flex has {model.nflexvert} vertices, scene {scene.n_vertices}")
    # Lumped masses of the scene on the vertex bodies (pinned ones are the world's).
    vert_body = model.flex_vertbodyid[: model.nflexvert]
    masses = scene.vertex_masses_kg()
    free = vert_body > 0
    model.body_mass[vert_body[free]] = masses[free]
    data = mujoco.MjData(model)
    mocap = [model.body_mocapid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"leg{i}")] for i in range(2)]
    mujoco.mj_forward(model, data)
    build_s = time.perf_counter() - t_build

    dt = model.opt.timestep
    n_frames = scene.n_frames(seconds)
    per_frame = []
    resets = 0
    t_s = 0.0
    for _ in range(n_frames):
        t0 = time.perf_counter()
        for _ in range(cfg.substeps):
            for leg, (hip, ankle) in enumerate(scene.leg_capsules(t_s + dt)):
                pos, quat = _capsule_pose(hip, ankle)
                data.mocap_pos[mocap[leg]] = pos
                data.mocap_quat[mocap[leg]] = quat
            mujoco.mj_step(model, data)
            t_s += dt
        ms = (time.perf_counter() - t0) * 1e3
        resets = int(data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)
        x = np.array(data.flexvert_xpos[: scene.n_vertices], dtype=np.float64)
        if not np.all(np.isfinite(x)):
            raise FloatingPointError(f"MuJoCo flex: non-finite positions at t = {t_s:.3f} s")
        per_frame.append({"ms": ms, **metrics(scene, x, t_s)})

    timed = [f["ms"] for f in per_frame[1:]] or [per_frame[0]["ms"]]
    return {
        "ms_per_frame": float(np.mean(timed)),
        "warmup_s": per_frame[0]["ms"] / 1e3 + build_s,
        "max_strain": max(f["max_strain"] for f in per_frame),
        "penetration_m": max(f["penetration_m"] for f in per_frame),
        "frames": n_frames,
        "per_frame": per_frame,
        "final_vertices_m": np.array(data.flexvert_xpos[: scene.n_vertices], dtype=np.float64),
        "notes": (
            f"MuJoCo {mujoco.__version__} flex (direct mesh, edge equality constraints, no bending); "
            f"{cfg.substeps} steps of {dt * 1e3:.2f} ms a frame, {cfg.solver} x {cfg.iterations}, "
            f"{cfg.integrator}; mocap capsules; self-collision off; single thread"
            + (f"; UNSTABLE: MuJoCo reset the state {resets} time(s) (bad qacc)" if resets else "")
        ),
        "resets": resets,
        "versions": {"mujoco": mujoco.__version__},
        "settings": asdict(cfg),
    }
