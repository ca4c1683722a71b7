"""A simulated clip's files: the npz, the meshes (OBJ, PLY, glTF), the preview PNG, the summary."""

from __future__ import annotations

import dataclasses
import gc
import json

import imageio.v3 as iio
import numpy as np
import pytest
import trimesh
from PIL import Image

from kitsuke.cloth.garment import load_garment
from kitsuke.cloth.mesh import PIECE_NAMES
from kitsuke.cloth.run import corrected_pose, simulate_pose
from kitsuke.core.mapping import find_mapping
from kitsuke.experiment.paper_motions import paper_motion
from kitsuke.sink.cloth_files import write_mesh, write_npz, write_preview, write_summary


@pytest.fixture(scope="module")
def run():
    """Three frames of the komon on the raw side spread (30 fps)."""
    m = paper_motion("side_spread")
    pose = corrected_pose(m, find_mapping(m.skeleton, "side_spread"), None)
    return simulate_pose(load_garment("komon"), pose, max_frames=3)


def test_npz_holds_every_array_without_pickles(run, tmp_path):
    write_npz(run, tmp_path / "v.npz")
    data = np.load(tmp_path / "v.npz", allow_pickle=False)  # would refuse an object array
    m, d = run.sim.mesh, run.diagnostics
    assert data["positions_m"].dtype == np.float32 and data["positions_m"].shape == (3, m.n_vertices, 3)
    np.testing.assert_array_equal(data["positions_m"], run.positions_m)
    np.testing.assert_array_equal(data["source_frames"], run.frames)
    np.testing.assert_array_equal(data["faces"], m.faces())
    # each frame's faces wound outward, as the meshes are: the layout's, a turned sleeve's reversed
    assert data["sleeve_turned"].dtype == bool and data["sleeve_turned"].shape == (3, 2)
    owner = data["piece_of_vertex"][data["faces"][:, 0]]
    for f, x in enumerate(run.positions_m):
        out = data["faces"].copy()
        for side, turned in zip("lr", data["sleeve_turned"][f]):
            rows = owner == PIECE_NAMES.index(f"sleeve_{side}")
            out[rows] = out[rows][:, ::-1] if turned else out[rows]
        normals = np.cross(x[out[:, 1]] - x[out[:, 0]], x[out[:, 2]] - x[out[:, 0]])
        want = m.outward_faces(x)
        np.testing.assert_allclose(normals, np.cross(x[want[:, 1]] - x[want[:, 0]], x[want[:, 2]] - x[want[:, 0]]),
                                   rtol=1e-4, atol=1e-9)  # float32 corners, taken in another order
    assert data["uv_m"].dtype == np.float32 and data["uv_m"].shape == (m.n_vertices, 2)
    np.testing.assert_array_equal(data["piece_of_vertex"], m.piece_of_vertex)
    assert tuple(data["piece_names"]) == PIECE_NAMES
    for key in ("max_strain", "sleeve_strain", "leg_outside_m", "reset"):
        np.testing.assert_array_equal(data[key], [getattr(x, key) for x in d])
    assert data["reset"].dtype == bool
    assert [p.name for p in tmp_path.iterdir()] == ["v.npz"]


def test_npz_strain_is_that_of_its_own_frames_vertices(run, tmp_path):
    # Recomputed from the written vertices: the skirt's structural edges, length / rest - 1.
    write_npz(run, tmp_path / "v.npz")
    data = np.load(tmp_path / "v.npz")
    m = run.sim.mesh
    skirt = (m.edge_kind == 0) & (m.piece_of_vertex[m.edges[:, 0]] == 0)
    a, b = m.edges[skirt, 0], m.edges[skirt, 1]
    for f, x in enumerate(data["positions_m"].astype(np.float64)):
        strain = np.linalg.norm(x[a] - x[b], axis=1) / m.edge_rest_m[skirt] - 1.0
        assert data["max_strain"][f] == pytest.approx(strain.max(), abs=1e-4)  # float32 vertices


def test_npz_failing_midway_leaves_the_old_file(run, tmp_path):
    # A diagnostic that cannot be pickled: savez fails after writing the arrays before it.
    path = tmp_path / "v.npz"
    write_npz(run, path)
    before = path.read_bytes()
    bad = dataclasses.replace(run, diagnostics=[dataclasses.replace(x, sleeve_strain=lambda: 0.0)
                                                for x in run.diagnostics])
    with pytest.raises(Exception, match="pickle"):
        write_npz(bad, path)
    gc.collect()
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["v.npz"]


def test_ply_is_that_frames_vertices_and_faces(run, tmp_path):
    path = tmp_path / "frame_1.ply"
    assert write_mesh(run, 1, path) == [path]
    loaded = trimesh.load(path, process=False, force="mesh")
    np.testing.assert_array_equal(loaded.vertices, run.positions_m[1])
    np.testing.assert_array_equal(loaded.faces, run.sim.mesh.outward_faces(run.positions_m[1]))
    assert not np.allclose(run.positions_m[1], run.positions_m[0], atol=1e-6)  # a frame of its own


@pytest.mark.parametrize("suffix", ["obj", "glb"])
def test_mesh_has_each_piece_with_its_frames_vertices_uvs_and_texture(run, tmp_path, suffix):
    """One object per piece, its vertices and faces those of the frame, its UVs the fabric's
    coordinates in pattern tiles, textured with the renderer's pattern; an OBJ's material file
    and textures beside it."""
    from kitsuke.render.scene import PATTERN_TILE_M

    path = tmp_path / f"frame_1.{suffix}"
    written = write_mesh(run, 1, path)
    expect = {path.name} | ({"frame_1.mtl", "kimono.png", "obi.png"} if suffix == "obj" else set())
    assert {p.name for p in written} == expect == {p.name for p in tmp_path.iterdir()}
    m = run.sim.mesh
    if suffix == "obj":  # read as written: trimesh's OBJ loader renames and reorders the objects
        blocks = path.read_text().split("\no ")[1:]
        pieces = {}
        for block in blocks:
            lines = block.splitlines()
            rows = {k: np.array([ln.split()[1:] for ln in lines if ln.startswith(k + " ")], dtype=float)
                    for k in ("v", "vt", "vn")}
            pieces[lines[0]] = (rows, next(ln.split()[1] for ln in lines if ln.startswith("usemtl")))
        assert list(pieces) == list(m.pieces)
        images = {n: Image.open(tmp_path / f"{n}.png") for n in ("kimono", "obi")}
    else:
        scene = trimesh.load(path, process=False)
        assert list(scene.geometry) == list(m.pieces)
        import json
        import struct

        raw = path.read_bytes()  # the glTF JSON chunk: each mesh carries its normals (it had none)
        gltf = json.loads(raw[20:20 + struct.unpack("<I", raw[12:16])[0]])
        assert all("NORMAL" in prim["attributes"] for mesh in gltf["meshes"] for prim in mesh["primitives"])
    for name, piece in m.pieces.items():
        per_m = 1.0 / 0.08 if name == "obi" else 1.0 / PATTERN_TILE_M
        if suffix == "obj":
            rows, material = pieces[name]
            assert material == ("obi" if name == "obi" else "kimono") and len(rows["vn"]) == len(rows["v"])
            vertices, uv_read, image = rows["v"], rows["vt"], images[material]
            tol = 1e-7  # text with 8 decimals
        else:
            g = scene.geometry[name]
            np.testing.assert_array_equal(g.faces, m.outward_faces(run.positions_m[1], name) - piece.start)
            mat = g.visual.material
            vertices, uv_read, image = g.vertices, g.visual.uv, mat.baseColorTexture
            assert (mat.metallicFactor, mat.doubleSided) == (0.0, True)  # cloth, both sides, as rendered
            tol = 1e-6  # float32
        np.testing.assert_allclose(vertices, run.positions_m[1, piece.start:piece.stop], rtol=0, atol=tol)
        assert image is not None and min(image.size) > 1
        assert np.asarray(image.convert("RGB"), dtype=float).std() > 10  # the komon's patterns, not a flat colour
        # the renderer's tiling: u times the tiles per metre, v that times the image's width over its
        # height, and v negated (the renderer's v = 0 is the image's top row, OBJ's its bottom)
        w, h = image.size
        fabric = m.uv_m[piece.start:piece.stop]  # a sleeve whose layout faced in at build mirrored
        np.testing.assert_allclose(uv_read, np.stack([fabric[:, 0] * per_m, -fabric[:, 1] * per_m * w / h], 1),
                                   rtol=0, atol=1e-5)


def test_mesh_in_an_unknown_format_leaves_nothing(run, tmp_path):
    with pytest.raises(ValueError):
        write_mesh(run, 0, tmp_path / "frame.nosuchformat")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("n", [1, 2, 4])  # at most one column per frame (3 here)
def test_preview_size_is_front_and_side_per_picked_frame(run, tmp_path, n):
    """n spread over the clip and the worst strain's frame with them (the default preview showed
    four frames, each legs out 0.0 cm, of a run that printed 6.0 cm at another)."""
    write_preview(run, tmp_path / "p.png", n=n)
    img = iio.imread(tmp_path / "p.png")
    spread = set(np.linspace(0, 2, min(n, 3)).round().astype(int).tolist())
    columns = len(spread | {run.summary()["max_strain_frame"]})
    assert run.summary()["max_strain"] > 0 and (n > 1 or columns == 2)  # frame 0 alone, the worst beside it
    assert img.shape[:2] == (round(6.4 * 90), round(3.2 * columns * 90))  # figsize x dpi 90
    assert img[..., :3].std() > 10  # something is drawn
    assert [p.name for p in tmp_path.iterdir()] == ["p.png"]


def test_summary_is_the_runs_figures_with_the_extra_fields(run, tmp_path):
    write_summary(run, tmp_path / "s.json", {"input": "side_spread", "garment": "komon"})
    s = json.loads((tmp_path / "s.json").read_text(encoding="utf-8"))
    assert s["input"] == "side_spread" and s["garment"] == "komon"
    assert s["frames"] == len(run.frames) == 3
    assert s["max_strain"] == max(x.max_strain for x in run.diagnostics)
    assert s["max_leg_outside_m"] == max(x.leg_outside_m for x in run.diagnostics)
    assert s["resets"] == sum(x.reset for x in run.diagnostics)
    assert s["strain_limit"] == load_garment("komon").stretch_limit


def test_preview_of_frames_asked_for_with_the_legs_drawn(run, tmp_path):
    m = paper_motion("side_spread")
    pose = corrected_pose(m, find_mapping(m.skeleton, "side_spread"), None)
    red = np.array([0xC0, 0x39, 0x2B])  # the right leg's colour

    def reds(path):
        img = iio.imread(path)[..., :3].astype(int)
        return int((np.abs(img - red).max(axis=2) <= 3).sum())

    write_preview(run, tmp_path / "plain.png", picks=[2, 0])
    write_preview(run, tmp_path / "legs.png", picks=[2, 0], keypoints_m=pose.keypoints_m)
    assert iio.imread(tmp_path / "legs.png").shape[1] == round(3.2 * 2 * 90)  # two columns, as asked
    assert reds(tmp_path / "plain.png") == 0 and reds(tmp_path / "legs.png") > 50


def test_preview_has_a_key_to_the_pieces_colours(run, tmp_path):
    """Only the legs had a legend: the skirt's, sleeves', upper body's and obi's colours were to guess.
    The key sits under the panels, where nothing else is drawn."""
    write_preview(run, tmp_path / "p.png")
    img = iio.imread(tmp_path / "p.png")[..., :3].astype(int)
    foot = img[-round(0.03 * img.shape[0]):]
    for colour in ((0x2B, 0x4C, 0x7E), (0x6A, 0x8C, 0xAF), (0xB0, 0xA8, 0x90), (0xB8, 0x86, 0x0B)):
        assert (np.abs(foot - np.array(colour)).max(axis=2) <= 8).sum() > 3, colour
