"""BVH export: round trip, only corrected channels rewritten, atomic writes."""

import json

import numpy as np
import pytest

from kitsuke.core.lower_body import lower_body_from_motion
from kitsuke.correction.apply import apply_to_motion, corrected_joints, floor_fix_for
from kitsuke.correction.paper import PaperCorrector
from kitsuke.correction.profile import load_profile
from kitsuke.experiment.paper_motions import paper_motion
from kitsuke.sink.bvh import (
    bvh_text,
    corrected_document,
    document_for,
    full_translations,
    write_bvh,
)
from kitsuke.source.bvh import read_bvh
from tests.paths import CLIPS, MOCAP


def _corrected(clip):
    lower = lower_body_from_motion(clip.motion, clip.mapping)
    result = PaperCorrector(load_profile()).correct(lower)
    fixed = apply_to_motion(clip.motion, clip.mapping, result, floor_fix_for(clip.motion, clip.mapping, result))
    doc = corrected_document(clip.document, clip.motion, clip.mapping, result, clip.scale_m)
    return result, fixed, doc


def _written(clip, result):
    """(F,) bool: the frames the export may rewrite (corrected, raised or a foot turned)."""
    fix = floor_fix_for(clip.motion, clip.mapping, result)
    return result.changed | fix.lifted | fix.turned.any(axis=1)


@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
def test_round_trip_within_50_nm(path, tmp_path):
    """import(export(m)) equals m in joint positions: the issue asks 1e-6 m; measured 2.94e-8 m at worst (the CMU walk)."""
    clip = read_bvh(path)
    result, fixed, doc = _corrected(clip)
    out = tmp_path / "out.bvh"
    write_bvh(out, doc)
    back = read_bvh(out, units=clip.units)
    assert back.motion.n_frames == clip.motion.n_frames
    assert np.abs(back.motion.positions_m() - fixed.positions_m()).max() < 5e-8
    # Untouched frames are byte-identical lines; the hierarchy is verbatim.
    text = out.read_text().splitlines()
    assert text[: len(clip.document.hierarchy_lines)] == clip.document.hierarchy_lines
    lines = back.document.frame_lines
    for i in np.flatnonzero(~_written(clip, result)):
        assert lines[i] == clip.document.frame_lines[i]


@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
def test_positions_written_as_full_translations_read_back_the_same(path, tmp_path):
    """For Blender and most tools: a Character Creator root's displacements written as OFFSET plus them."""
    clip = read_bvh(path)
    _, fixed, doc = _corrected(clip)
    full = full_translations(doc, clip.motion.skeleton.offsets_m / clip.scale_m, clip.additive_positions)
    write_bvh(tmp_path / "full.bvh", full)
    back = read_bvh(tmp_path / "full.bvh", units=clip.units)
    assert not back.additive_positions.any()  # now read as full translations, as the other tools do
    assert np.abs(back.motion.positions_m() - fixed.positions_m()).max() < 5e-8
    if not clip.additive_positions.any():
        assert full is doc
    else:  # only the position columns of those joints changed, and by their OFFSET
        j = int(np.flatnonzero(clip.additive_positions)[0])
        col, axis = clip.document.channels[j].position_columns[1]
        written = np.array([float(line.split()[col]) for line in doc.frame_lines])  # lifted where raised
        delta = back.document.values[:, col] - written
        assert np.allclose(delta, clip.motion.skeleton.offsets_m[j, axis] / clip.scale_m, atol=2e-6)
        assert back.document.hierarchy_lines == clip.document.hierarchy_lines


@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
def test_a_clip_written_back_uncorrected_is_the_same_bytes(path, tmp_path):
    """Header, line endings (the Daz clip mixes LF and CRLF) and every frame as read."""
    clip = read_bvh(path)
    write_bvh(tmp_path / "out.bvh", clip.document)
    assert (tmp_path / "out.bvh").read_bytes() == path.read_bytes().removeprefix(b"\xef\xbb\xbf")


def test_only_hip_and_knee_rotation_tokens_change(tmp_path):
    """And the root's height, where the corrected feet would go under the floor, and an
    ankle's rotation on the frames its foot is turned toe up."""
    clip = read_bvh(CLIPS[[p.name for p in CLIPS].index("bandai_kick_normal_001.bvh")])
    result, _fixed, doc = _corrected(clip)
    turned = floor_fix_for(clip.motion, clip.mapping, result).turned
    assert turned.any()  # this clip's pointed feet swing into the floor
    allowed = {col for col, axis in clip.document.channels[0].position_columns if axis == 1}
    for j in corrected_joints(clip.mapping).values():
        allowed |= set(clip.document.channels[j].rotation_columns)
    ankles = [set(clip.document.channels[clip.mapping.joints[f"ankle_{s}"]].rotation_columns) for s in "lr"]
    for i in np.flatnonzero(_written(clip, result)):
        a = clip.document.frame_lines[i].split()
        b = doc.frame_lines[i].split()
        diff = {c for c, (x, y) in enumerate(zip(a, b)) if x != y}
        assert diff <= allowed.union(*(ankles[n] for n in range(2) if turned[i, n]))


@pytest.mark.parametrize("stem", ["cmu_135_04_front_kick_daz", "cmu_05_05_leg_above_hip_cc", "bandai_walk_feminine_001"])
def test_corrected_feet_stay_above_the_floor_and_inside_the_regions(stem, tmp_path):
    """The corrected stance's straightened legs under a low pelvis put the feet 4-17 cm under the
    floor; the written clip is raised instead, and its knees and ankles are where the corrector
    put them across the floor (E, K and the reach unchanged). A toe the corrector swung into the
    floor is turned up at the ankle: the written toes stay above the floor the raw toes stood on."""
    from kitsuke.core.lower_body import ANKLE, HEEL, TOE
    from kitsuke.correction.floor import ankle_floor_m
    from kitsuke.correction.foot_turn import toe_floor_m as floor_for_toes
    from kitsuke.correction.metrics import outside_m

    path = next(p for p in CLIPS if p.stem == stem)
    clip = read_bvh(path)
    result, _fixed, doc = _corrected(clip)
    write_bvh(tmp_path / "out.bvh", doc)
    back = read_bvh(tmp_path / "out.bvh", units=clip.units)
    raw = lower_body_from_motion(clip.motion, clip.mapping).positions_m
    got = lower_body_from_motion(back.motion, back.mapping).positions_m
    ankles = [ANKLE["l"], ANKLE["r"]]
    floor_m = ankle_floor_m(raw, clip.motion.frame_time_s)
    assert (result.positions_m[:, ankles, 1].min(axis=1) < floor_m - 0.03).any()  # the corrector alone: under
    assert got[:, ankles, 1].min(axis=1).min() > (floor_m - 1e-6).min()
    assert np.all(got[:, ankles, 1].min(axis=1) >= floor_m - 1e-6)
    fix = floor_fix_for(clip.motion, clip.mapping, result)
    np.testing.assert_allclose(got, fix.apply(result.positions_m), atol=1e-6)  # lifted and turned, nothing else
    legs = [j for j in range(got.shape[1]) if j not in (HEEL["l"], HEEL["r"], TOE["l"], TOE["r"])]
    np.testing.assert_allclose(got[:, legs][:, :, [0, 2]], result.positions_m[:, legs][:, :, [0, 2]], atol=1e-6)
    toes = [TOE[s] for s in "lr" if f"toe_{s}" in clip.mapping.joints]
    if toes:
        toe_floor_m = floor_for_toes(raw, lower_body_from_motion(clip.motion, clip.mapping).present, clip.motion.frame_time_s)
        assert (result.positions_m[:, toes, 1].min(axis=1) + fix.lift_m < toe_floor_m - 0.03).any()  # lifted alone: under
        assert np.all(got[:, toes, 1].min(axis=1) >= toe_floor_m - 1e-6)
    assert outside_m(got, load_profile()).max() <= 0.01


def test_generated_motion_document_reads_back(tmp_path):
    motion = paper_motion("front_lift")
    doc = document_for(motion)
    write_bvh(tmp_path / "m.bvh", doc)
    back = read_bvh(tmp_path / "m.bvh")
    assert back.units == "cm"
    assert back.mapping.family == "cgspeed/mixamo"
    assert np.abs(back.motion.positions_m() - motion.positions_m()).max() < 1e-6


@pytest.mark.parametrize(("scale_m", "units"), [(1.0, "m"), (0.0254, "in"), (0.001, "mm")])
def test_generated_motion_in_other_units_reads_back_to_a_micrometre(tmp_path, read_clip, scale_m, units):
    """Six decimals of the file's unit are 1e-6 m in metres: the CMU walk read back 1.6e-6 m off."""
    motion = read_clip("cmu_02_01_walk").motion
    write_bvh(tmp_path / "m.bvh", document_for(motion, scale_m=scale_m))
    back = read_bvh(tmp_path / "m.bvh", units=units)
    assert np.abs(back.motion.positions_m() - motion.positions_m()).max() < 1e-7


def test_write_is_atomic_on_failure(tmp_path):
    motion = paper_motion("side_spread")
    doc = document_for(motion)
    target = tmp_path / "x.bvh"
    bad = doc.__class__(doc.path, doc.hierarchy_lines, doc.channels, doc.frame_time_token, None, doc.values)
    with pytest.raises(TypeError):
        write_bvh(target, bad)
    assert list(tmp_path.iterdir()) == []
    assert bvh_text(doc).count("\n") > len(doc.frame_lines)


def test_document_for_needs_depth_first_order():
    """BVH lists joints depth first; a skeleton in another order (parents still first) is refused,
    not written with its channels under the wrong joints."""
    from kitsuke.core.motion import Motion
    from kitsuke.core.skeleton import Skeleton

    offsets = np.array([[0, 1, 0], [0.1, 0, 0], [-0.1, 0, 0], [0, -0.4, 0]], dtype=float)
    rot = np.broadcast_to(np.eye(3), (2, 4, 3, 3)).copy()
    breadth = Skeleton(("root", "a", "b", "a_child"), np.array([-1, 0, 0, 1]), offsets)
    moved = np.broadcast_to(offsets, (2, 4, 3)).copy()
    with pytest.raises(ValueError, match="depth-first order"):
        document_for(Motion(breadth, rot, moved, 1 / 30))
    depth = Skeleton(("root", "a", "a_child", "b"), np.array([-1, 0, 1, 0]), offsets[[0, 1, 3, 2]])
    doc = document_for(Motion(depth, rot, np.broadcast_to(depth.offsets_m, (2, 4, 3)).copy(), 1 / 30))
    assert [ln.split()[-1] for ln in doc.hierarchy_lines if ln.split()[0] in ("ROOT", "JOINT")] == list(depth.names)


def test_a_root_with_no_y_position_is_not_raised_and_correct_says_so(tmp_path):
    """The Daz kick under a rotation-only Reference root: nothing can carry the lift, so the BVH is
    written as corrected and ``correct`` names the ankles left under the floor (on stderr)."""
    import subprocess
    import sys

    from kitsuke.sink.bvh import can_lift, written_floor_fix

    src = next(p for p in CLIPS if p.stem == "cmu_135_04_front_kick_daz")
    lines = src.read_text().splitlines()
    m = lines.index("MOTION")
    head = ["HIERARCHY", "ROOT Reference", "{", "  OFFSET 0 0 0", "  CHANNELS 3 Zrotation Xrotation Yrotation"]
    body = [line.replace("ROOT hip", "JOINT hip") for line in lines[1:m]] + ["}"]
    frames = lines[m + 3:m + 3 + 300]
    path = tmp_path / "reference_root.bvh"
    path.write_text("\n".join([*head, *body, "MOTION", "Frames: 300", lines[m + 2], *("0 0 0 " + f for f in frames)]) + "\n")
    clip = read_bvh(path)
    result, _, _ = _corrected(clip)
    assert not can_lift(clip.document, clip.motion)
    assert not written_floor_fix(clip.document, clip.motion, clip.mapping, result).lifted.any()
    assert floor_fix_for(clip.motion, clip.mapping, result).lift_m.max() > 0.05  # it would have needed raising
    r = subprocess.run([sys.executable, "-m", "kitsuke", "correct", str(path), "-o", str(tmp_path / "out.bvh"),
                        "--report", str(tmp_path / "r.json")], check=False, capture_output=True, text=True)
    assert r.returncode == 0 and "raised" not in r.stdout
    assert "not raised: the root has no Y position channel, so the corrected ankles go up to" in r.stderr
    floor = json.loads((tmp_path / "r.json").read_text())["floor"]  # the report says so too
    assert floor["raised_frames"] == 0 and floor["not_raised_largest_m"] > 0.05


def test_feet_turned_under_a_root_that_cannot_be_raised_keep_the_toes_above_the_floor(tmp_path):
    """The Bandai kick under a rotation-only root: the feet's turns had been planned on the
    lifted body, which is not what is written, and the written toes went 9.9 cm under the
    floor the raw toes stood on (315 frames) while ``correct`` said they stayed above it."""
    from kitsuke.core.lower_body import TOE
    from kitsuke.correction.foot_turn import toe_floor_m
    from kitsuke.sink.bvh import write_bvh

    src = next(p for p in CLIPS if p.stem == "bandai_kick_normal_001")
    lines = src.read_text().splitlines()
    m = lines.index("MOTION")
    head = ["HIERARCHY", "ROOT Reference", "{", "  OFFSET 0 0 0", "  CHANNELS 3 Zrotation Xrotation Yrotation"]
    body = [line.replace("ROOT joint_Root", "JOINT joint_Root") for line in lines[1:m]] + ["}"]
    frames = lines[m + 3:]
    path = tmp_path / "reference_root.bvh"
    path.write_text("\n".join([*head, *body, "MOTION", f"Frames: {len(frames)}", lines[m + 2],
                               *("0 0 0 " + f for f in frames)]) + "\n")
    clip = read_bvh(path)
    result, _, _ = _corrected(clip)
    write_bvh(tmp_path / "out.bvh", corrected_document(clip.document, clip.motion, clip.mapping, result, clip.scale_m))
    raw = lower_body_from_motion(clip.motion, clip.mapping)
    back = read_bvh(tmp_path / "out.bvh", units=clip.units)
    written = lower_body_from_motion(back.motion, back.mapping).positions_m
    toes = written[:, [TOE["l"], TOE["r"]], 1].min(axis=1)
    assert (toe_floor_m(raw.positions_m, raw.present, raw.frame_time_s) - toes).max() < 1e-3


def test_equivalent_angles_are_the_same_rotation_nearest_the_frame_before():
    """On either branch and any number of turns away, the triple written is the same rotation,
    each angle within half a turn of the one it continues (all six orders)."""
    from scipy.spatial.transform import Rotation

    from kitsuke.sink.bvh import nearest_equivalent_deg

    rng = np.random.default_rng(7)
    for order in ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"):
        for _ in range(100):
            folded, near = rng.uniform(-180.0, 180.0, 3), rng.uniform(-900.0, 900.0, 3)
            got = nearest_equivalent_deg(folded, near)
            same = Rotation.from_euler(order, got, degrees=True).inv() * Rotation.from_euler(order, folded, degrees=True)
            assert same.magnitude() < 1e-9
            assert (np.abs(got - near) <= 180.0 + 1e-9).all(), (order, folded, near, got)
    # the other branch where it is nearer in all: (0, 10, 0) continuing (175, 165, 185) is
    # written (180, 170, 180), not (0, 10, 0) or (360, 10, 360)
    np.testing.assert_allclose(nearest_equivalent_deg(np.array([0.0, 10.0, 0.0]), np.array([175.0, 165.0, 185.0])),
                               [180.0, 170.0, 180.0])


def test_corrected_channels_wind_on_as_the_source_does(read_clip, clip_stem, tmp_path):
    """A rewritten hip or knee channel steps by more than half a turn from one frame to the next
    only where the source's does: folded into ±180 frame by frame, the arabesque's thighs (237-240°
    in the source) made 13 such steps, the leg above hip 31, the Bandai kick 26; continued from
    the frame before alone, a turn the source makes inside a rewritten run came at its end (the
    Bandai walk's thighs, 361° at frame 215)."""
    clip = read_clip(clip_stem)
    _, _, doc = _corrected(clip)
    out = tmp_path / "out.bvh"
    write_bvh(out, doc)
    back = read_bvh(out, units=clip.units).document
    cols = [c for j in corrected_joints(clip.mapping).values() for c in clip.document.channels[j].rotation_columns]
    half_turns = lambda v: np.abs(np.diff(v[:, cols], axis=0)) > 180.0
    new = half_turns(back.values) & ~half_turns(clip.document.values)
    assert not new.any(), np.argwhere(new)[:5]


def test_a_channel_less_root_is_raised_through_its_child(read_clip, tmp_path):
    """The Bandai walk under a root with no channels (its six, all zero, dropped) was left unraised,
    its ankles 4.0 cm under the floor on 166 frames, though its Hips child has a Y position: the
    lift now goes there, and every joint but that empty root is written as the walk's own."""
    from kitsuke.sink.bvh import can_lift

    clip = read_clip("bandai_walk_feminine_001")
    assert not clip.document.values[:, :6].any()  # the root stands still at the origin
    text = (MOCAP / "bandai_walk_feminine_001.bvh").read_text().removeprefix("\ufeff")
    head, motion = text.split("MOTION", 1)
    head = head.replace("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation", "CHANNELS 0", 1)
    lines = motion.strip("\r\n").splitlines()
    frames = [" ".join(line.split()[6:]) for line in lines[2:]]
    bare = tmp_path / "bare.bvh"
    bare.write_text(head + "MOTION\n" + lines[0] + "\n" + lines[1] + "\n" + "\n".join(frames) + "\n")
    moved = read_bvh(bare)
    assert moved.document.channels[0].names == () and can_lift(moved.document, moved.motion)
    out = {}
    for name, c in (("own", clip), ("bare", moved)):
        _, _, doc = _corrected(c)
        write_bvh(tmp_path / f"{name}.bvh", doc)
        back = read_bvh(tmp_path / f"{name}.bvh", units=c.units)
        out[name] = back.motion.positions_m()[:, 1:]  # but the root
    np.testing.assert_allclose(out["bare"], out["own"], atol=1e-6)


def _rig(tmp_path, prop_channels="CHANNELS 3 Zrotation Xrotation Yrotation", foot_channels=3, frames=4):
    """A small BVH (cm) under a channel-less reference root with two children: Hips (six channels,
    two legs) and a Prop (``prop_channels``); each foot with ``foot_channels`` rotations (0 or 3).
    Returns the clip read."""
    foot = "CHANNELS 3 Zrotation Xrotation Yrotation" if foot_channels == 3 else "CHANNELS 0"
    lines = ["HIERARCHY", "ROOT Reference", "{", "  OFFSET 0 0 0", "  CHANNELS 0",
             "  JOINT Hips", "  {", "    OFFSET 0 0 0",
             "    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for side, x in (("Left", 10.0), ("Right", -10.0)):
        lines += [f"    JOINT {side}UpLeg", "    {", f"      OFFSET {x} 0 0", "      CHANNELS 3 Zrotation Xrotation Yrotation",
                  f"      JOINT {side}Leg", "      {", "        OFFSET 0 -42 0", "        CHANNELS 3 Zrotation Xrotation Yrotation",
                  f"        JOINT {side}Foot", "        {", "          OFFSET 0 -42 0", f"          {foot}",
                  "          End Site", "          {", "            OFFSET 0 -5 12", "          }",
                  "        }", "      }", "    }"]
    lines += ["  }", "  JOINT Prop", "  {", "    OFFSET 30 0 0", f"    {prop_channels}",
              "    End Site", "    {", "      OFFSET 0 10 0", "    }", "  }", "}"]
    n_prop = int(prop_channels.split()[1])
    row = ["0", "90", "0", "0", "0", "0"] + ["0"] * (3 * 4 + 2 * foot_channels) + ["0"] * n_prop  # the Hips 90 cm up
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.033333"] + [" ".join(row)] * frames
    path = tmp_path / f"rig_{n_prop}_{foot_channels}.bvh"
    path.write_text("\n".join(lines) + "\n")
    return read_bvh(path)


def test_a_channel_less_root_lifts_through_its_children_only_where_every_child_can_take_it(tmp_path):
    """Under a root with no channels the lift goes to its children's Y positions, all of them or
    none: with a rotation-only Prop beside the Hips, lifting the Hips alone would leave the prop
    where it was, so nothing is raised."""
    from kitsuke.sink.bvh import can_lift

    rotating = _rig(tmp_path)
    assert not can_lift(rotating.document, rotating.motion)
    moving = _rig(tmp_path, "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
    assert can_lift(moving.document, moving.motion)


def _turned_left_foot(clip, frames):
    """A FloorFix that turns only the left foot, 0.2 rad about X, on ``frames``; no lift."""
    from kitsuke.correction.floor import FloorFix

    turns = np.zeros((clip.motion.n_frames, 2, 3))
    turns[frames, 0, 0] = 0.2
    return FloorFix(np.zeros(clip.motion.n_frames), turns)


def test_a_foot_turned_on_one_side_rewrites_that_ankle_only(read_clip):
    """The left foot turned on frames 10-12 of the uncorrected Bandai walk: the left ankle's three
    rotation tokens change on those frames, the right ankle's on none."""
    from kitsuke.correction.baselines import make_corrector

    clip = read_clip("bandai_walk_feminine_001")
    lower = lower_body_from_motion(clip.motion, clip.mapping)
    result = make_corrector("none", load_profile()).correct(lower)
    doc = corrected_document(clip.document, clip.motion, clip.mapping, result, clip.scale_m,
                             fix=_turned_left_foot(clip, [10, 11, 12]))
    changed = np.array([a != b for a, b in zip(doc.frame_lines, clip.document.frame_lines)])
    assert np.flatnonzero(changed).tolist() == [10, 11, 12]
    for side, touched in (("l", True), ("r", False)):
        cols = clip.document.channels[clip.mapping.joints[f"ankle_{side}"]].rotation_columns
        moved = [[a.split()[c] != b.split()[c] for c in cols]
                 for a, b in zip(doc.frame_lines[10:13], clip.document.frame_lines[10:13])]
        assert np.any(moved) == touched, side


def test_a_foot_without_three_rotation_channels_is_not_turned_and_the_rest_is_written(tmp_path):
    """Ankles with no channels cannot take a turn: the export leaves them out rather than fail."""
    from kitsuke.correction.baselines import make_corrector

    clip = _rig(tmp_path, "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation", foot_channels=0)
    lower = lower_body_from_motion(clip.motion, clip.mapping)
    result = make_corrector("none", load_profile()).correct(lower)
    doc = corrected_document(clip.document, clip.motion, clip.mapping, result, clip.scale_m,
                             fix=_turned_left_foot(clip, [1, 2]))
    assert doc.frame_lines == clip.document.frame_lines


def test_document_for_refuses_a_moved_joint_and_a_second_root():
    """A generated document writes rest offsets below the root and one tree: a child translated
    1 cm off its offset, or a skeleton of two roots, is refused rather than written wrong."""
    from kitsuke.core.motion import Motion
    from kitsuke.core.skeleton import Skeleton

    offsets = np.array([[0, 1, 0], [0.1, 0, 0], [0, -0.4, 0]], dtype=float)
    rot = np.broadcast_to(np.eye(3), (2, 3, 3, 3)).copy()
    skel = Skeleton(("root", "a", "a_child"), np.array([-1, 0, 1]), offsets)
    moved = np.broadcast_to(offsets, (2, 3, 3)).copy()
    document_for(Motion(skel, rot, moved.copy(), 1 / 30))  # as rested: written
    moved[1, 2, 0] += 0.01
    with pytest.raises(ValueError, match="rest offsets"):
        document_for(Motion(skel, rot, moved, 1 / 30))
    two = Skeleton(("root", "a", "other_root"), np.array([-1, 0, -1]), offsets)
    with pytest.raises(ValueError, match="single-rooted"):
        document_for(Motion(two, rot, np.broadcast_to(offsets, (2, 3, 3)).copy(), 1 / 30))


def test_a_document_whose_line_ends_do_not_match_its_lines_is_written_whole(read_clip):
    """Line ends kept for fewer lines than the document has: every line is written, each with
    "\\n", rather than the lines past the last end dropped."""
    from dataclasses import replace

    doc = read_clip("cmu_02_01_walk").document
    short = replace(doc, line_ends=doc.line_ends[:-1])
    text = bvh_text(short)
    assert text.count("\n") == len(doc.hierarchy_lines) + 3 + len(doc.frame_lines) and text.endswith("\n")
    assert text.splitlines()[-1] == doc.frame_lines[-1]


def test_a_run_ending_on_the_second_last_frame_turns_where_the_source_turns():
    """A rewritten run of frames 1-4 of six, written 176 to 196°, where the source turns from 175
    to -175° at frame 2 and reads -160° at frame 5: the run takes the turn at frame 2, as the
    source does, not at its end (frame 4 to 5 would step 356°)."""
    from kitsuke.sink.bvh import _turn_where_the_source_turns

    source = np.zeros((6, 3))
    source[:, 0] = [170.0, 175.0, -175.0, -170.0, -165.0, -160.0]
    written = {f: np.array([v, 0.0, 0.0]) for f, v in zip(range(1, 5), (176.0, 186.0, 191.0, 196.0))}
    _turn_where_the_source_turns(written, source)
    assert [written[f][0] for f in range(1, 5)] == [176.0, -174.0, -169.0, -164.0]
