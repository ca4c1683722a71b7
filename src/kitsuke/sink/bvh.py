"""BVH writer: the corrected motion on the source's own skeleton.

Only the rotation channels of the joints the correction rotated (the hips'
and knees' joints), and only on the frames it changed, are rewritten, with
the root's Y position where the floor lift raised the frame (under a root with no channels
at all, its children's: ``_root_y_columns``; ``correction.floor``); every other byte of the hierarchy and of the frame
lines is copied as read (but by ``full_translations``, below, on request), line endings too (blank lines after the last frame
are dropped). On request (``full_translations``) the position channels that
the source wrote as a displacement from OFFSET are written as full
translations, the way Blender reads them. A motion that was not read from a file (the paper's generated
motions) gets a fresh document first (``document_for``).
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from kitsuke.core.mapping import LowerBodyMapping
from kitsuke.core.motion import Motion
from kitsuke.correction.apply import apply_to_motion, corrected_joints, floor_fix_for
from kitsuke.correction.floor import FloorFix
from kitsuke.correction.result import CorrectionResult
from kitsuke.errors import KitsukeInputError
from kitsuke.sink.atomic import write_text_atomic
from kitsuke.source.bvh import BvhDocument, JointChannels

ANGLE_FORMAT = "{:.6f}"  # 1e-6 degree: < 2e-8 m at the end of a 1 m leg
POSITION_FORMAT = "{:.6f}"  # 1e-6 file unit: 1e-8 m in centimetres


def euler_degrees(rotations: np.ndarray, order: str) -> np.ndarray:
    """(N, 3, 3) rotation matrices -> (N, 3) intrinsic Euler angles in ``order``, degrees."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: angles stay valid
        return Rotation.from_matrix(rotations).as_euler(order, degrees=True)


def nearest_equivalent_deg(angles_deg: np.ndarray, near_deg: np.ndarray) -> np.ndarray:
    """(3,) Euler angles (three distinct axes, any order), degrees, as the equivalent triple
    nearest (3,) ``near_deg``: each angle moved by whole turns, on whichever of the two branches
    (a, b, c) and (a + 180, 180 - b, c + 180), the same rotation, lands nearer in all.

    scipy gives each angle within ±180 whatever the frame before: an arabesque's thigh, written
    at 237-240° in its source, read -179.6 then 179.5 across one corrected frame, a turn for any
    tool that interpolates the channels.
    """
    best, best_cost = angles_deg, math.inf
    for branch in (angles_deg, angles_deg * [1.0, -1.0, 1.0] + [180.0, 180.0, 180.0]):
        turned = branch + 360.0 * np.round((near_deg - branch) / 360.0)
        cost = float(np.abs(turned - near_deg).sum())
        if cost < best_cost:
            best, best_cost = turned, cost
    return best


def _turn_where_the_source_turns(written: dict[int, np.ndarray], source_deg: np.ndarray) -> None:
    """In place: a rewritten run (consecutive frames of ``written``, frame -> (3,) degrees) that
    ends whole turns away from the source's next frame ((F, 3) ``source_deg``) takes those turns
    where the source's own channel turns inside the run, so that the written file turns there
    too, not at the run's end (the Bandai walk's thighs stepped 361° at frame 215, the source
    having turned at a frame inside the run). The rotations are the same."""
    frames = sorted(written)
    n = source_deg.shape[0]
    start = 0
    while start < len(frames):
        end = start
        while end + 1 < len(frames) and frames[end + 1] == frames[end] + 1:
            end += 1
        first, last = frames[start], frames[end]
        if last + 1 < n:
            turns = np.round((source_deg[last + 1] - written[last]) / 360.0)
            for c in np.flatnonzero(turns):
                steps = np.abs(np.diff(source_deg[first:last + 1, c])) > 180.0
                if steps.any():  # the source's own turn, the first inside the run
                    at = first + 1 + int(np.argmax(steps))
                    for i in range(at, last + 1):
                        written[i][c] += 360.0 * turns[c]
        start = end + 1


def patched_document(
    doc: BvhDocument, motion: Motion, joints: list[int], frames: np.ndarray,
    lift_units: np.ndarray | None = None,
) -> BvhDocument:
    """``doc`` with the rotation channels of ``joints`` rewritten from ``motion`` on ``frames``.

    Parameters
    ----------
    doc
        The document read from the source file.
    motion
        The corrected motion (same skeleton and frame count).
    joints
        Joint indices whose rotations changed.
    frames
        (F,) bool, the frames that changed.
    lift_units
        (F,) how far the root was raised, in file units, added to its Y position channel
        (frames with a lift are among ``frames``); None: none.
    """
    lines = list(doc.frame_lines)
    idx = np.flatnonzero(frames)
    if idx.size:
        tokens = {i: lines[i].split() for i in idx.tolist()}
        if lift_units is not None:
            y_cols = [col for cols in _root_y_columns(doc, motion) for col in cols]
            for i in idx[lift_units[idx] != 0.0].tolist():
                for col in y_cols:
                    tokens[i][col] = POSITION_FORMAT.format(doc.values[i, col] + lift_units[i])
        for j in joints:
            ch = doc.channels[j]
            if len(ch.rotation_columns) != 3:
                raise ValueError(f"joint {motion.skeleton.names[j]} has no 3 rotation channels to write")
            angles = euler_degrees(motion.local_rotations[idx, j], ch.euler_order)
            cols = list(ch.rotation_columns)
            written: dict[int, np.ndarray] = {}
            for row, i in enumerate(idx.tolist()):
                # continued from the frame before as written (a source frame where it was not
                # rewritten), so that the channels wind on as the source's do
                before = written.get(i - 1, doc.values[max(i - 1, 0), cols])
                written[i] = nearest_equivalent_deg(angles[row], before)
            _turn_where_the_source_turns(written, doc.values[:, cols])
            for i, values in written.items():
                for col, v in zip(cols, values):
                    tokens[i][col] = ANGLE_FORMAT.format(v)
        for i, toks in tokens.items():
            lines[i] = " ".join(toks)
    return replace(doc, frame_lines=lines)


def full_translations(doc: BvhDocument, offsets_units: np.ndarray, additive: np.ndarray) -> BvhDocument:
    """``doc`` with the position channels of the ``additive`` joints written as full translations.

    Character Creator's exports write a root's position channels as a
    displacement from its OFFSET; Blender's importer, like most tools, reads
    them as the full translation and puts such a clip a metre under the floor
    (``benchmarks/blender_check.py``). Here every frame's value becomes OFFSET
    plus displacement, which both readings agree on (kitsuke's, from the
    data, then finds the channels full); the hierarchy is unchanged.

    Parameters
    ----------
    doc
        The document to write (its frame lines may already be patched).
    offsets_units
        (J, 3) each joint's OFFSET, in file units.
    additive
        (J,) bool, the joints whose channels are displacements (``BvhClip.additive_positions``).
    """
    cols = [(col, float(offsets_units[j, axis])) for j in np.flatnonzero(additive)
            for col, axis in doc.channels[j].position_columns]
    if not cols:
        return doc
    lines = []
    for line in doc.frame_lines:
        toks = line.split()
        for col, off in cols:
            toks[col] = POSITION_FORMAT.format(float(toks[col]) + off)
        lines.append(" ".join(toks))
    return replace(doc, frame_lines=lines)


def check_exportable(doc: BvhDocument, skeleton_names: Sequence[str], mapping: LowerBodyMapping) -> None:
    """Refuse, before correcting, a file whose hips or knees cannot take the corrected rotations.

    Raises
    ------
    KitsukeInputError
        Naming the joint: the correction rewrites three rotation channels at each hip and knee.
    """
    for j in corrected_joints(mapping).values():
        n = len(doc.channels[j].rotation_columns)
        if n != 3:
            raise KitsukeInputError(f"{doc.path}: joint {skeleton_names[j]}",
                                    f"has {n} rotation channel{'' if n == 1 else 's'}; a corrected hip or knee "
                                    "is written as 3")


def corrected_document(
    doc: BvhDocument, motion: Motion, mapping: LowerBodyMapping, result: CorrectionResult, scale_m: float,
    fix: FloorFix | None = None,
) -> BvhDocument:
    """``doc`` with ``result`` applied: the hips' and knees' rotations rewritten on the frames it
    changed, the root's height where the corrected ankles would go under the floor, and the
    ankles' rotations where a foot is turned toe up out of it (``correction.floor.floor_fix``;
    ``written_floor_fix``: no lift for a root without a Y position channel, unless it has no
    channels at all and each child has one (``_root_y_columns``), no turn for an
    ankle without three rotation channels).

    Parameters
    ----------
    doc
        The source's document (``BvhClip.document``, or ``document_for(motion, scale_m)``).
    motion, mapping
        The raw motion the correction was computed from, and its lower-body mapping.
    result
        The correction of ``motion``'s lower body (the same frames).
    scale_m
        Metres per unit of ``doc``'s numbers: ``BvhClip.scale_m`` for the clip's own document,
        the ``scale_m`` given to ``document_for`` for a made one.
    fix
        The floor fix the clip needs (``floor_fix_for``), when the caller has it; None: computed.
    """
    fix = written_floor_fix(doc, motion, mapping, result, fix)
    fixed = apply_to_motion(motion, mapping, result, fix)
    out = patched_document(doc, fixed, list(corrected_joints(mapping).values()), result.changed | fix.lifted,
                           fix.lift_m / scale_m)
    for n, side in enumerate("lr"):  # an ankle on the frames its foot turned only
        if fix.turned[:, n].any():
            out = patched_document(out, fixed, [mapping.joints[f"ankle_{side}"]], fix.turned[:, n])
    return out


def _y_columns(doc: BvhDocument, joint: int) -> list[int]:
    return [col for col, axis in doc.channels[joint].position_columns if axis == 1]


def _root_y_columns(doc: BvhDocument, motion: Motion) -> list[list[int]]:
    """Per root joint, the frame-line columns where its subtree's floor lift is written: its Y
    position channel; or, for a root with no channels at all (an unmoving reference whose frame
    is the world's, shifted), each child's Y position channel where every child has one (a
    Bandai-like rig under a channel-less root was left unraised, its ankles 4 cm under the
    floor). Empty where neither."""
    parents = motion.skeleton.parents
    out = []
    for root in np.flatnonzero(parents < 0):
        own = _y_columns(doc, root)
        ch = doc.channels[root]
        children = np.flatnonzero(parents == root)
        if not own and not ch.position_columns and not ch.rotation_columns and children.size:
            below = [_y_columns(doc, c) for c in children]
            own = [col for cols in below for col in cols] if all(below) else []
        out.append(own)
    return out


def can_lift(doc: BvhDocument, motion: Motion) -> bool:
    """Whether every root of ``doc`` has a Y position channel, or under a channel-less root
    every child has one (``_root_y_columns``), where the floor lift is written."""
    return all(_root_y_columns(doc, motion))


def written_floor_fix(
    doc: BvhDocument, motion: Motion, mapping: LowerBodyMapping, result: CorrectionResult,
    fix: FloorFix | None = None,
) -> FloorFix:
    """The floor fix ``corrected_document`` writes: ``fix`` (None: ``floor_fix_for``'s), without
    the lift for a root without a Y position channel (a skeleton under a rotation-only
    reference root) and without the turn of an ankle that has not three rotation channels."""
    fix = fix if fix is not None else floor_fix_for(motion, mapping, result)
    liftable = can_lift(doc, motion)
    lift = fix.lift_m if liftable else np.zeros_like(fix.lift_m)
    turns = fix.foot_rotvec_rad.copy()
    if not liftable and fix.lifted.any():
        # the turns were planned on the lifted body: on the body written, unlifted, they left
        # toes under the floor (the Bandai kick under a rotation-only root: 315 frames, 9.9 cm)
        from kitsuke.core.lower_body import lower_body_from_motion
        from kitsuke.correction.foot_turn import foot_turn_rotvec_rad

        raw = lower_body_from_motion(motion, mapping)
        turns = foot_turn_rotvec_rad(raw.positions_m, result.positions_m, raw.present, raw.frame_time_s)
    for n, side in enumerate("lr"):
        if len(doc.channels[mapping.joints[f"ankle_{side}"]].rotation_columns) != 3:
            turns[:, n] = 0.0
    return FloorFix(lift, turns)


def document_for(motion: Motion, scale_m: float = 0.01, order: str = "ZXY") -> BvhDocument:
    """A fresh BVH document for ``motion``: root with 6 channels, others with 3 rotations.

    Lengths are written in file units of ``scale_m`` metres (default cm), to 1e-8 m
    (6 decimals of a centimetre, 8 of a metre), angles to 1e-6 degree. Joints other
    than the root must keep their rest offsets.
    """
    sk = motion.skeleton
    rest = np.broadcast_to(sk.offsets_m, motion.local_translations_m.shape)
    if not np.allclose(motion.local_translations_m[:, 1:], rest[:, 1:], atol=1e-9):
        raise ValueError("document_for needs translations equal to the rest offsets below the root")
    rot_names = tuple(f"{a}rotation" for a in order)
    hierarchy = ["HIERARCHY"]
    channels: list[JointChannels] = []
    column = 0

    # six decimals of metres were 1.6e-6 m off on read-back, over the 1e-6 m the round trip keeps
    places = max(6, math.ceil(8.0 + math.log10(scale_m) - 1e-9))

    def fmt(v) -> str:
        return " ".join(f"{x / scale_m:.{places}f}" for x in v)

    def emit(j: int, depth: int) -> None:
        nonlocal column
        if j != len(channels):
            raise ValueError("document_for needs joints in depth-first order (as BVH lists them)")
        pad = "  " * depth
        hierarchy.append(f"{pad}{'ROOT' if j == 0 else 'JOINT'} {sk.names[j]}")
        hierarchy.append(pad + "{")
        hierarchy.append(f"{pad}  OFFSET {fmt(sk.offsets_m[j])}")
        names = (("Xposition", "Yposition", "Zposition") if j == 0 else ()) + rot_names
        hierarchy.append(f"{pad}  CHANNELS {len(names)} {' '.join(names)}")
        channels.append(JointChannels(column, names))
        column += len(names)
        kids = sk.children(j)
        for c in kids:
            emit(c, depth + 1)
        if not kids:
            site = sk.end_sites_m.get(j, np.zeros(3))
            hierarchy.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET {fmt(site)}", pad + "  }"])
        hierarchy.append(pad + "}")

    emit(0, 0)
    if len(channels) != sk.n_joints:
        raise ValueError("document_for needs a single-rooted skeleton")
    values = np.empty((motion.n_frames, column))
    length = np.zeros(column, bool)
    for j, ch in enumerate(channels):
        cols = ch.rotation_columns
        values[:, cols] = euler_degrees(motion.local_rotations[:, j], order)
        for col, axis in ch.position_columns:
            values[:, col] = motion.local_translations_m[:, j, axis] / scale_m
            length[col] = True
    lines = [" ".join(f"{v:.{places if is_length else 6}f}" for v, is_length in zip(row, length)) for row in values]
    return BvhDocument("<generated>", hierarchy, channels, f"{motion.frame_time_s:.8f}", lines, values)


def bvh_text(doc: BvhDocument) -> str:
    """The whole file's text, each line ending as it was read (a read document).

    The MOTION header is the source's own lines while their frame count is
    the document's (a correction keeps every frame), else written anew, and
    then every line ends in ``"\n"``.
    """
    header = [*doc.header_lines]
    lines = [*doc.hierarchy_lines, *header, *doc.frame_lines]
    if len(header) == 3 and header[1].partition(":")[2].strip() == str(len(doc.frame_lines)) \
            and len(doc.line_ends) == len(lines):
        return "".join(line + end for line, end in zip(lines, doc.line_ends))
    header = ["MOTION", f"Frames: {len(doc.frame_lines)}", f"Frame Time: {doc.frame_time_token}"]
    return "".join(line + "\n" for line in [*doc.hierarchy_lines, *header, *doc.frame_lines])


def write_bvh(path: str | os.PathLike, doc: BvhDocument) -> None:
    """Write ``doc`` to ``path`` atomically (complete or absent)."""
    write_text_atomic(path, bvh_text(doc))
