"""Write a simulated clip: vertices per frame (.npz), textured meshes (OBJ or glTF; PLY bare), a preview PNG.

Every file is written to a temporary name and renamed when complete.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from kitsuke.cloth.mesh import PIECE_NAMES
from kitsuke.cloth.run import ClothRun
from kitsuke.core.body_pose import floor_framed_m
from kitsuke.signals import held
from kitsuke.sink.atomic import atomic_path, write_bytes_atomic, write_json_atomic

if TYPE_CHECKING:
    import trimesh

    from kitsuke.render.scene import Look


#: Each piece's name and colour in the preview's panels and its legend, by ``PIECE_NAMES``.
PREVIEW_COLOURS = {
    "skirt": ("skirt (simulated)", "#2b4c7e"),
    "sleeve_l": ("sleeves (simulated)", "#6a8caf"),
    "sleeve_r": ("sleeves (simulated)", "#6a8caf"),
    "upper": ("upper body and collar (skinned)", "#b0a890"),
    "obi": ("obi (skinned)", "#b8860b"),
}

def write_npz(run: ClothRun, path: str | Path) -> None:
    """Vertices (F, N, 3) float32, faces, UVs, piece per vertex and diagnostics; no pickles.

    ``faces`` (T, 3) are the layout's, one topology for every frame; ``sleeve_turned`` (F, 2)
    bool says, per frame, whether the left and right sleeve's layout faces into its bag there
    (reverse those triangles for normals out, as the OBJ and glTF meshes are wound:
    ``GarmentMesh.outward_faces``; how the arm places a sleeve decides it).
    """
    m = run.sim.mesh
    d = run.diagnostics
    arrays = {
        "positions_m": run.positions_m,
        "source_frames": run.frames,
        "faces": m.faces(),
        "sleeve_turned": np.array([[m.sleeve_turned(x, f"sleeve_{s}") for s in "lr"] for x in run.positions_m],
                                  dtype=bool).reshape(-1, 2),
        "uv_m": m.uv_m.astype(np.float32),
        "piece_of_vertex": m.piece_of_vertex,
        "piece_names": np.array(PIECE_NAMES),
        "max_strain": np.array([x.max_strain for x in d]),
        "sleeve_strain": np.array([x.sleeve_strain for x in d]),
        "leg_outside_m": np.array([x.leg_outside_m for x in d]),
        "reset": np.array([x.reset for x in d]),
    }
    # np.savez_compressed's archive, written member by member as it writes them (numpy's .npy
    # format, deflated): savez leaves its ZipFile open when a write fails (a full disk), and the
    # ZipFile's finaliser then wrote on the closed file, a traceback after kitsuke's line. A
    # signal waits for the archive to close; the temporary file goes all the same.
    with atomic_path(path) as tmp, held(), zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, value in arrays.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)


def texture_uv(uv_m: np.ndarray, uv_scale: float | tuple[float, float], image_shape: tuple[int, ...]) -> np.ndarray:
    """(N, 2) fabric coordinates (metres) as texture coordinates the renderer's way: times the
    material's ``uv_scale`` (tiles per metre), v also times the image's width over its height
    (a tile's texels square on the cloth), and v negated: the renderer puts the image's top row
    at v = 0, OBJ and trimesh its bottom row (the pattern repeats, so -v is 1 - v)."""
    h, w = image_shape[:2]
    su, sv = np.broadcast_to(np.asarray(uv_scale, dtype=float), (2,))
    return np.stack([uv_m[:, 0] * su, -uv_m[:, 1] * sv * w / h], axis=1)


def mesh_scene(run: ClothRun, index: int, look: Look | None = None, pbr: bool = False) -> trimesh.Scene:
    """Frame ``index`` of the run as a ``trimesh.Scene``: one geometry per piece (``PIECE_NAMES``),
    each with its UVs, textured as the renderer draws it (``texture_uv``; a plain garment a
    one-pixel texture of its colour).

    ``look``: the garment's (``render.scene.Look.of``), made here when None. ``pbr``: glTF's
    material (cloth: not metallic, fully rough, both sides drawn, as the renderer draws them),
    else a plain diffuse one (OBJ's).
    """
    import trimesh
    from PIL import Image
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import PBRMaterial, SimpleMaterial

    from kitsuke.render.patterns import parse_colour
    from kitsuke.render.scene import Look

    m = run.sim.mesh
    look = look or Look.of(run.sim.garment)
    materials = {}
    for key, mat in (("kimono", look.kimono), ("obi", look.obi)):
        image = mat.pattern if mat.pattern is not None else np.array([[parse_colour(mat.colour)]], dtype=np.uint8)
        texture = Image.fromarray(image)
        made = (PBRMaterial(name=key, baseColorTexture=texture, metallicFactor=0.0, roughnessFactor=1.0,
                            doubleSided=True) if pbr
                else SimpleMaterial(image=texture, diffuse=(255, 255, 255, 255), name=key))
        materials[key] = (made, mat.uv_scale, image.shape)
    geometry: dict[str, trimesh.Geometry] = {}
    for name, piece in m.pieces.items():
        material, uv_scale, shape = materials["obi" if name == "obi" else "kimono"]
        uv = texture_uv(m.uv_m[piece.start:piece.stop], uv_scale, shape)
        faces = m.outward_faces(run.positions_m[index], name)  # a sleeve's way out follows its pose
        geometry[name] = trimesh.Trimesh(run.positions_m[index, piece.start:piece.stop], faces - piece.start,
                                         visual=TextureVisuals(uv=uv, material=material), process=False)
    return trimesh.Scene(geometry)


def write_mesh(run: ClothRun, index: int, path: str | Path, look: Look | None = None) -> list[Path]:
    """Frame ``index`` of the run as a mesh file (format from the suffix); the files written.

    ``.obj``: one object per piece with normals and UVs, its ``.mtl`` and the textures
    (``kimono.png``, ``obi.png``) beside it; ``.glb``: the same, textures inside; ``.ply``:
    the whole garment as one mesh, positions and faces only (PLY has no materials).
    """
    import trimesh
    from trimesh.exchange.obj import export_obj

    path = Path(path)
    suffix = path.suffix.lstrip(".").lower()
    if suffix == "ply":
        m = run.sim.mesh
        data = trimesh.Trimesh(run.positions_m[index], m.outward_faces(run.positions_m[index]),
                               process=False).export(file_type="ply")
        files = {path.name: data}
    elif suffix == "obj":
        text, textures = export_obj(mesh_scene(run, index, look), include_normals=True, return_texture=True,
                                    mtl_name=f"{path.stem}.mtl")
        files = {path.name: text.encode("utf-8"), **textures}
    else:
        # glTF writes no normals unless asked: viewers then shade each face flat, or from its own guess
        files = {path.name: mesh_scene(run, index, look, pbr=True).export(file_type=suffix, include_normals=True)}
    written = []
    for name, data in files.items():
        if not isinstance(data, bytes):  # trimesh's export gives bytes for these formats
            raise TypeError(f"{name}: the exporter gave a {type(data).__name__}, not bytes")
        write_bytes_atomic(path.parent / name, data)
        written.append(path.parent / name)
    return written


def write_preview(
    run: ClothRun, path: str | Path, n: int = 4, picks: list[int] | None = None,
    keypoints_m: np.ndarray | None = None, title: str = "",
) -> None:
    """Front and side views of simulated frames, each titled with its strain and legs outside.

    ``title`` heads the picture (the clip and method), after the garment's name.

    Parameters
    ----------
    run
        The simulated clip.
    n
        How many frames, spread over the clip, when ``picks`` is None (no more than the clip
        has), and with them the frame of the worst legs outside and that of the worst strain
        (where above 0), titled as such; one column each, the front view above the side view.
    picks
        Simulated-frame indices (30 fps, as ``--mesh-frames``) to show instead, in that
        order; each title gives the index and the source frame it was.
    keypoints_m
        (F, 17, 3) the dressed pose's keypoints by source frame, metres: each leg is drawn
        over the cloth (left green, right red), hip to toe.
    """
    from matplotlib.lines import Line2D

    from kitsuke.viz.plots import cloth_panel, draw_legs, new_figure, save_png, suptitle

    m = run.sim.mesh
    # the floor the feet stand on, as a render frames it: a clip with its origin at the hips had
    # its skirt squashed against the bottom of a 0-1.7 m axis
    floor_m = 0.0 if keypoints_m is None else floor_framed_m(keypoints_m)
    worst: dict[int, list[str]] = {}  # frame -> what it is the worst of, for the default picks' titles
    if picks is None:  # spread over the clip, and the frames the summary's worst figures are of
        picks = np.linspace(0, len(run.frames) - 1, min(n, len(run.frames))).round().astype(int).tolist()
        s = run.summary()
        for key, what, value in (("max_leg_outside_frame", "legs out", s["max_leg_outside_m"]),
                                 ("max_strain_frame", "strain", s["max_strain"])):
            if s[key] is not None and value > 0.0:
                worst.setdefault(s[key], []).append(what)
        picks = sorted(set(picks) | set(worst))
    bad = [k for k in picks if not 0 <= k < len(run.frames)]
    if bad:
        raise ValueError(f"write_preview: frames {bad} outside 0..{len(run.frames) - 1}")
    with new_figure(2, len(picks), figsize=(3.2 * len(picks), 6.4), squeeze=False) as (fig, axes):
        colours = np.array([PREVIEW_COLOURS[name][1] for name in PIECE_NAMES])[m.piece_of_vertex]
        for j, k in enumerate(picks):
            x = run.positions_m[k]
            d = run.diagnostics[k]
            centre = x.mean(axis=0)
            for row, (a, label, across) in enumerate(((0, "front", "X (m)"), (2, "side", "Z (m)"))):
                ax = axes[row, j]
                mark = f" - worst {' and '.join(worst[k])}" if k in worst else ""
                panel = (f"frame {k} (source {run.frames[k]}), {label}{mark}\n"
                         f"strain {d.max_strain * 100:.1f} %, legs out {d.leg_outside_m * 100:.1f} cm")
                cloth_panel(ax, x[:, a] - centre[a], x[:, 1], colours, panel, 0.7, 1.7, 8, across, floor_m)
                if keypoints_m is not None:
                    draw_legs(ax, keypoints_m[run.frames[k]], a, centre[a], legend=(row, j) == (0, 0))
        g = run.sim.garment
        suptitle(fig, f"{g.name}{': ' + title if title else ''} (fabric strain limit {g.stretch_limit * 100:.0f} %)")
        # the pieces' colours, which only the legs' legend left to guess (the two sleeves share one)
        pieces = list(dict.fromkeys(PREVIEW_COLOURS[name] for name in PIECE_NAMES))
        fig.legend([Line2D([], [], ls="", marker="o", ms=4, color=c) for _, c in pieces], [n for n, _ in pieces],
                   loc="lower center", ncol=len(pieces), fontsize=7, frameon=False)
        fig.tight_layout(rect=(0.0, 0.03, 1.0, 1.0))
        save_png(fig, path, dpi=90)


def write_summary(run: ClothRun, path: str | Path, extra: dict | None = None) -> None:
    """The run's summary figures as JSON."""
    write_json_atomic(path, {**(extra or {}), **run.summary()})
