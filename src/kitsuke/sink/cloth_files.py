"""Write a simulated clip: vertices per frame (.npz), meshes (OBJ or glTF), a preview PNG.

Every file is written to a temporary name and renamed when complete.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kitsuke.cloth.mesh import PIECE_NAMES
from kitsuke.cloth.run import ClothRun
from kitsuke.sink.atomic import atomic_path, write_json_atomic


def write_npz(run: ClothRun, path: str | Path) -> None:
    """Vertices (F, N, 3) float32, faces, UVs, piece per vertex and diagnostics; no pickles."""
    m = run.sim.mesh
    d = run.diagnostics
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(
            fh,
            positions_m=run.positions_m,
            source_frames=run.frames,
            faces=m.faces(),
            uv_m=m.uv_m.astype(np.float32),
            piece_of_vertex=m.piece_of_vertex,
            piece_names=np.array(PIECE_NAMES),
            max_strain=np.array([x.max_strain for x in d]),
            sleeve_strain=np.array([x.sleeve_strain for x in d]),
            leg_outside_m=np.array([x.leg_outside_m for x in d]),
            reset=np.array([x.reset for x in d]),
        )


def write_mesh(run: ClothRun, index: int, path: str | Path) -> None:
    """Frame ``index`` of the run as a mesh (trimesh; format from the suffix: .obj, .glb, .ply)."""
    import trimesh

    m = run.sim.mesh
    mesh = trimesh.Trimesh(run.positions_m[index], m.faces(), process=False)
    path = Path(path)
    with atomic_path(path) as tmp:
        mesh.export(tmp, file_type=path.suffix.lstrip("."))


_LEGS = {"l": ("hip_l", "knee_l", "ankle_l", "toe_l"), "r": ("hip_r", "knee_r", "ankle_r", "toe_r")}
_LEG_COLOURS = {"l": "#27ae60", "r": "#c0392b"}  # green and red: apart from the cloth's blues


def write_preview(
    run: ClothRun, path: str | Path, n: int = 4, picks: list[int] | None = None,
    keypoints_m: np.ndarray | None = None,
) -> None:
    """Front and side views of simulated frames, each titled with its strain and legs outside.

    Parameters
    ----------
    run
        The simulated clip.
    n
        How many frames, spread over the clip, when ``picks`` is None (no more than the clip
        has); one column each, the front view above the side view.
    picks
        Simulated-frame indices (30 fps, as ``--mesh-frames``) to show instead, in that
        order; each title gives the index and the source frame it was.
    keypoints_m
        (F, 17, 3) the dressed pose's keypoints by source frame, metres: each leg is drawn
        over the cloth (left green, right red), hip to toe.
    """
    from kitsuke.core.body_pose import KP
    from kitsuke.viz.plots import cloth_panel, new_figure, save_png

    m = run.sim.mesh
    if picks is None:
        picks = np.linspace(0, len(run.frames) - 1, min(n, len(run.frames))).round().astype(int).tolist()
    bad = [k for k in picks if not 0 <= k < len(run.frames)]
    if bad:
        raise ValueError(f"write_preview: frames {bad} outside 0..{len(run.frames) - 1}")
    with new_figure(2, len(picks), figsize=(3.2 * len(picks), 6.4), squeeze=False) as (fig, axes):
        colours = np.array(["#2b4c7e", "#6a8caf", "#6a8caf", "#b0a890", "#b8860b"])[m.piece_of_vertex]
        for j, k in enumerate(picks):
            x = run.positions_m[k]
            d = run.diagnostics[k]
            centre = x.mean(axis=0)
            for row, (a, label) in enumerate(((0, "front (X-Y)"), (2, "side (Z-Y)"))):
                ax = axes[row, j]
                title = (f"frame {k} (source {run.frames[k]}) {label}\n"
                         f"strain {d.max_strain:.3f} out {d.leg_outside_m * 100:.1f} cm")
                cloth_panel(ax, x[:, a] - centre[a], x[:, 1], colours, title, 0.7, 1.7, 8)
                if keypoints_m is not None:
                    kp = keypoints_m[run.frames[k]]
                    for side, names in _LEGS.items():
                        leg = kp[[KP[nm] for nm in names]]
                        ax.plot(leg[:, a] - centre[a], leg[:, 1], "-o", color=_LEG_COLOURS[side], lw=1.5, ms=2)
        fig.tight_layout()
        save_png(fig, path, dpi=90)


def write_summary(run: ClothRun, path: str | Path, extra: dict | None = None) -> None:
    """The run's summary figures as JSON."""
    write_json_atomic(path, {**(extra or {}), **run.summary()})
