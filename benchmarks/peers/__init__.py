"""Reference cloth peers for the cloth benchmark: the tube-and-legs scene in other solvers.

The project's cloth solver is measured against two peers running the same
scene (``scene.TubeScene``): Newton's Style3D solver (``newton_style3d``)
and MuJoCo's flex cloth (``mujoco_flex``). Both are an optional extra,
``pip install -e '.[peers]'``; ``run_peer`` imports a peer only when asked.

    python -m benchmarks.peers --seconds 3 --out out/bench/peers.json
"""

from __future__ import annotations

from dataclasses import dataclass, field

from benchmarks.peers.scene import TubeScene

#: Peer names accepted by ``run_peer``, with the module that runs each.
PEERS = {
    "kitsuke-xpbd": "benchmarks.peers.kitsuke_xpbd",
    "newton-style3d": "benchmarks.peers.newton_style3d",
    "mujoco-flex": "benchmarks.peers.mujoco_flex",
}


@dataclass
class PeerResult:
    """One peer's run of the scene.

    Attributes
    ----------
    name : str
        Peer name (a key of ``PEERS``).
    ms_per_frame : float
        Mean wall time per 1/30 s frame, ms, first frame excluded.
    warmup_s : float
        Model build and set-up plus the first frame (kernel compilation), s.
    max_strain : float
        Largest edge strain ``length / rest - 1`` over all frames.
    penetration_m : float
        Deepest cloth vertex inside a leg capsule over all frames.
    frames : int
        Frames simulated.
    notes : str
        Solver, settings, versions, anything that qualifies the figures.
    seconds : float
        Motion time simulated (``frames / fps``).
    per_frame : dict of str to list of float
        ``ms``, ``max_strain``, ``penetration_m`` of each frame.
    versions : dict of str to str
        Package versions the peer ran on.
    settings : dict
        The peer's solver settings.
    cpu_ms_per_frame, cpu_ms_per_frame_median : float or None
        Mean and median CPU time (``process_time``) per frame, first frame excluded, where the
        peer is single-threaded and measures it (``kitsuke-xpbd``); else None.
    ms_per_frame_median : float or None
        Median wall time per frame, first frame excluded, where the peer gives it.
    """

    name: str
    ms_per_frame: float
    warmup_s: float
    max_strain: float
    penetration_m: float
    frames: int
    notes: str
    seconds: float = 0.0
    per_frame: dict[str, list[float]] = field(default_factory=dict)
    versions: dict[str, str] = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    cpu_ms_per_frame: float | None = None
    cpu_ms_per_frame_median: float | None = None
    ms_per_frame_median: float | None = None


def run_peer(name: str, scene: TubeScene, seconds: float, settings=None) -> PeerResult:
    """Run the first ``seconds`` of ``scene`` in peer ``name``.

    Parameters
    ----------
    name : str
        ``newton-style3d`` or ``mujoco-flex``.
    scene : TubeScene
    seconds : float
        Motion time to simulate, capped at ``scene.duration_s``.
    settings : optional
        The peer's settings object (``Style3DSettings``, ``FlexSettings``).

    Returns
    -------
    PeerResult

    Raises
    ------
    KeyError
        For an unknown peer.
    ImportError
        When the peer's package is not installed (``pip install -e '.[peers]'``).
    """
    import importlib

    if name not in PEERS:
        raise KeyError(f"unknown peer {name!r}; known: {', '.join(PEERS)}")
    module = importlib.import_module(PEERS[name])
    raw = module.run(scene, seconds) if settings is None else module.run(scene, seconds, settings)
    frames = raw["per_frame"]
    return PeerResult(
        name=name,
        ms_per_frame=raw["ms_per_frame"],
        warmup_s=raw["warmup_s"],
        max_strain=raw["max_strain"],
        penetration_m=raw["penetration_m"],
        frames=raw["frames"],
        notes=raw["notes"],
        seconds=raw["frames"] * scene.frame_dt_s,
        per_frame={k: [f[k] for f in frames] for k in ("ms", "max_strain", "penetration_m")},
        versions=raw["versions"],
        settings=raw["settings"],
        cpu_ms_per_frame=raw.get("cpu_ms_per_frame"),
        cpu_ms_per_frame_median=raw.get("cpu_ms_per_frame_median"),
        ms_per_frame_median=raw.get("ms_per_frame_median"),
    )
