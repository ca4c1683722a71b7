"""BVH reader: hierarchy, channels and frames into a Motion in metres.

Written here rather than taken from a library: on the shared clips bvhio 1.5.4
needs 1.2 s for the 1,317-frame Daz clip and `bvh` 0.3 needs 3.9 s for 200 of
its frames, against ~0.1 s for this numpy parser (see README, "Motion model and BVH").
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from kitsuke.core.body_pose import find_upper_joints
from kitsuke.core.lower_body import floor_axes
from kitsuke.core.mapping import LowerBodyMapping, find_mapping, leg_length_m
from kitsuke.core.motion import Motion
from kitsuke.core.skeleton import Skeleton
from kitsuke.core.units import check_given_units, infer_units, scale_for
from kitsuke.errors import KitsukeInputError

_AXES = {"x": 0, "y": 1, "z": 2}
CHANNEL_NAMES = frozenset(f"{a}{k}" for a in "xyz" for k in ("position", "rotation"))
HIERARCHY_WORDS = frozenset({"ROOT", "JOINT", "END", "OFFSET", "CHANNELS", "{", "}", "MOTION"})
# A frame rate outside 1 to 10,000 frames a second is a wrong header: past 1 s a frame the
# cloth would take minutes a frame (its substeps follow the frame time).
MIN_FRAME_TIME_S = 1e-4
MAX_FRAME_TIME_S = 1.0
MAX_POSITION_M = 1000.0  # a root further than this from the origin is a broken value, not a motion
MAX_ROTATION_DEG = 1e5  # an angle past this is a broken value: a spun root winds up a few thousand degrees
# The legs' hip-to-ankle direction's median up share (its Y, unit length) below which the clip is not
# Y up: the eight shared clips read 0.90-1.00 (a kick's or a leap's frames lower it), the CMU walk
# turned Z up -0.09.
MIN_LEG_UP = 0.5
# Frames with both feet pointing backward of the body's forward, over which a clip is noted as
# having its left and right the other way round: the shared clips 0-1.1 %, one with them swapped 86 %.
BACKWARD_FEET_SHARE = 0.5
# Numbers as BVH writers print them: Python's float and int also take 1_0 (as 10), '٣' and
# 'infinity', and int a sign on a channel count (CHANNELS -6 ran the columns backwards)
_DECIMAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
_NON_FINITE = frozenset({"nan", "inf", "infinity"})  # read, to be refused as non-finite by name
_WHOLE = re.compile(r"[+-]?\d+", re.ASCII)
_COUNT = re.compile(r"\d+", re.ASCII)


def _header_float(token: str) -> float:
    """A header number (OFFSET, Frame Time) as BVH writes it: decimal, optional exponent, or a
    spelt-out nan/inf (returned, for the caller to refuse as non-finite); ValueError otherwise."""
    if _DECIMAL.fullmatch(token) or token.lower().lstrip("+-") in _NON_FINITE:
        return float(token)
    raise ValueError(f"not a number: {token!r}")


@dataclass(frozen=True)
class JointChannels:
    """Where one joint's channels sit in a frame line.

    Attributes
    ----------
    start
        Column of the joint's first channel.
    names
        Channel names as in the file, e.g. ("Zrotation", "Xrotation", "Yrotation").
    """

    start: int
    names: tuple[str, ...]

    @property
    def rotation_columns(self) -> list[int]:
        """MOTION columns of this joint's rotation channels, in file order."""
        return [self.start + i for i, n in enumerate(self.names) if n.lower().endswith("rotation")]

    @property
    def euler_order(self) -> str:
        """Intrinsic scipy order, e.g. 'ZXY' (empty when the joint has no rotation)."""
        return "".join(n[0].upper() for n in self.names if n.lower().endswith("rotation"))

    @property
    def position_columns(self) -> list[tuple[int, int]]:
        """(column, axis) for each position channel."""
        return [
            (self.start + i, _AXES[n[0].lower()])
            for i, n in enumerate(self.names)
            if n.lower().endswith("position")
        ]


@dataclass(frozen=True)
class BvhDocument:
    """The file as read, kept so that export changes only what was corrected.

    Attributes
    ----------
    path
        Where it was read from.
    hierarchy_lines
        The HIERARCHY section verbatim, up to (not including) MOTION.
    channels
        Per joint, its channel layout.
    frame_time_token
        The Frame Time value as written.
    frame_lines
        One text line of channel values per frame, verbatim.
    values
        (F, C) channel values in file units (degrees for rotations).
    header_lines
        The MOTION, Frames and Frame Time lines verbatim (written back as
        they were while the frame count is theirs); empty for a made document.
    line_ends
        Each line's ending as written (``"\n"``, ``"\r\n"``, or ``""`` on a
        last line without one), hierarchy, header and frames in file order;
        written back the same. Empty for a made document (``"\n"``).
    """

    path: str
    hierarchy_lines: list[str]
    channels: list[JointChannels]
    frame_time_token: str
    frame_lines: list[str]
    values: np.ndarray = field(repr=False)
    header_lines: tuple[str, ...] = ()
    line_ends: tuple[str, ...] = ()

    @property
    def n_channels(self) -> int:
        """Channels per MOTION line, over every joint."""
        return sum(len(c.names) for c in self.channels)


@dataclass(frozen=True)
class BvhClip:
    """A BVH file read into kitsuke: the motion in metres and how it was read.

    Attributes
    ----------
    motion
        The motion, metres, Y up.
    document
        The file's text and channel layout, for export.
    mapping
        The lower-body joint mapping found (or given).
    units
        Unit name (see ``kitsuke.core.units.UNITS_M``).
    scale_m
        Metres per file unit.
    units_inferred
        True when the unit came from the leg length, False when given.
    additive_positions
        (J,) bool, joints whose position channels add to their OFFSET.
    notes
        What the reader found doubtful but read (left and right seemingly swapped), one line each.
    """

    motion: Motion
    document: BvhDocument
    mapping: LowerBodyMapping
    units: str
    scale_m: float
    units_inferred: bool
    additive_positions: np.ndarray
    notes: tuple[str, ...] = ()


class _Tokens:
    """(line number, token) of the hierarchy's lines, braces their own tokens; ``peek_line``: the
    next token's line when it is a word (not a brace) on the same line, else None."""

    def __init__(self, lines: list[str], stop: int) -> None:
        self._items = [(no + 1, tok) for no in range(stop)
                       for tok in lines[no].replace("{", " { ").replace("}", " } ").split()]
        self._at = 0

    def __iter__(self) -> _Tokens:
        return self

    def __next__(self) -> tuple[int, str]:
        if self._at >= len(self._items):
            raise StopIteration
        self._at += 1
        return self._items[self._at - 1]

    def peek_line(self) -> int | None:
        if self._at >= len(self._items) or self._items[self._at][1] in ("{", "}"):
            return None
        return self._items[self._at][0]


def _parse_hierarchy(lines: list[str], motion_at: int, where: str):
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[JointChannels] = []
    end_sites: dict[int, np.ndarray] = {}
    stack: list[int] = []  # joint indices; -2 marks an End Site block
    pending: str | None = None  # "joint" or "end" awaiting its '{'
    column = 0
    toks = _Tokens(lines, motion_at)

    def need(n: int, line: int) -> list[str]:
        out = []
        for _ in range(n):
            try:
                out.append(next(toks)[1])
            except StopIteration:
                raise KitsukeInputError(f"{where}:{line}", "hierarchy ends in the middle of a statement") from None
        return out

    def number(tok: str, line: int) -> float:
        try:
            v = _header_float(tok)
        except ValueError:
            raise KitsukeInputError(f"{where}:{line}", f"expected a number, got {tok!r}") from None
        if not math.isfinite(v):
            raise KitsukeInputError(f"{where}:{line}", f"non-finite number {tok!r} in the hierarchy")
        return v

    last_line = 1
    for line, tok in toks:
        last_line = line
        up = tok.upper()
        if up == "HIERARCHY":
            continue
        if up in ("ROOT", "JOINT"):
            if up == "ROOT" and stack:
                raise KitsukeInputError(f"{where}:{line}", "ROOT inside another joint")
            if up == "JOINT" and (not stack or stack[-1] < 0):
                raise KitsukeInputError(f"{where}:{line}", "JOINT outside a joint")
            (name,) = need(1, line)
            while toks.peek_line() == line:  # the rest of the line: 3ds Max's "Bip01 L Thigh"
                name += " " + next(toks)[1]
            if up == "ROOT" and names:
                raise KitsukeInputError(f"{where}:{line}", "more than one ROOT is not supported")
            names.append(name)
            parents.append(stack[-1] if stack else -1)
            offsets.append([0.0, 0.0, 0.0])
            channels.append(JointChannels(column, ()))
            pending = "joint"
        elif up == "END":
            (site,) = need(1, line)
            if site.upper() != "SITE" or not stack or stack[-1] < 0:
                raise KitsukeInputError(f"{where}:{line}", "misplaced End Site")
            pending = "end"
            end_sites[stack[-1]] = np.zeros(3)
        elif tok == "{":
            if pending == "joint":
                stack.append(len(names) - 1)
            elif pending == "end":
                stack.append(-2 - stack[-1])  # encodes the owner joint
            else:
                raise KitsukeInputError(f"{where}:{line}", "unexpected '{'")
            pending = None
        elif tok == "}":
            if not stack:
                raise KitsukeInputError(f"{where}:{line}", "unbalanced '}'")
            stack.pop()
        elif up == "OFFSET":
            vals = [number(t, line) for t in need(3, line)]
            if not stack:
                raise KitsukeInputError(f"{where}:{line}", "OFFSET outside a joint")
            if stack[-1] >= 0:
                offsets[stack[-1]] = vals
            else:
                end_sites[-2 - stack[-1]] = np.array(vals)
        elif up == "CHANNELS":
            if not stack or stack[-1] < 0:
                raise KitsukeInputError(f"{where}:{line}", "CHANNELS outside a joint")
            (count,) = need(1, line)
            if not _COUNT.fullmatch(count):
                raise KitsukeInputError(f"{where}:{line}", f"bad channel count {count!r}")
            n = int(count)
            chan = tuple(need(n, line))
            for k, c in enumerate(chan):
                if c.lower() not in CHANNEL_NAMES:
                    short = c.upper() in HIERARCHY_WORDS  # the count ran past the names into the next statement
                    raise KitsukeInputError(f"{where}:{line}", f"CHANNELS {n} but {k} channel names before {c!r}"
                                            if short else f"unknown channel {c!r}")
            for kind in ("position", "rotation"):
                axes = [c[0].lower() for c in chan if c.lower().endswith(kind)]
                if len(axes) != len(set(axes)):
                    raise KitsukeInputError(f"{where}:{line}", f"a {kind} axis given twice: {' '.join(chan)}")
            j = stack[-1]
            channels[j] = JointChannels(column, chan)
            column += n
        else:
            raise KitsukeInputError(f"{where}:{line}", f"unexpected {tok!r} in HIERARCHY")
    if stack:
        raise KitsukeInputError(f"{where}:{last_line}", "hierarchy not closed before MOTION")
    if not names:
        raise KitsukeInputError(where, "no ROOT joint")
    return names, parents, offsets, channels, end_sites, column


def _decimals(token: str) -> int:
    """Digits after the point in ``token`` (a number as written), before any exponent."""
    mantissa = token.lower().split("e")[0]
    return len(mantissa) - mantissa.index(".") - 1 if "." in mantissa else 0


def _cut_short(split: list[list[str]]) -> bool:
    """Whether the last frame's last value has fewer decimals than that column's value on each
    other frame, which all have the same number: a file written in a fixed format (CMU's six
    decimals) and cut inside its last number. Files written as ``%g`` (Bandai) never are."""
    if len(split) < 2:
        return False
    written = {_decimals(toks[-1]) for toks in split[:-1]}
    return len(written) == 1 and _decimals(split[-1][-1]) < written.pop()


def parse_bvh(path: str | os.PathLike) -> tuple[BvhDocument, Skeleton]:
    """Read a BVH file's structure and values (file units, not yet scaled).

    Raises
    ------
    KitsukeInputError
        Naming the file and line for any malformed content.
    """
    where = str(path)
    try:
        with open(path, encoding="utf-8", errors="replace", newline="") as f:  # line endings as written
            text = f.read()
    except OSError as exc:
        raise KitsukeInputError(where, f"cannot read: {exc.strerror or exc}") from None
    text = text.removeprefix("\ufeff")  # a UTF-8 byte-order mark is not content
    pieces = text.splitlines(keepends=True)
    lines = text.splitlines()
    start = next((i for i, l in enumerate(lines) if l.strip()), None)
    if start is None:
        raise KitsukeInputError(where, "empty file, not a BVH")
    if lines[start].split()[0].upper() != "HIERARCHY":
        head = lines[start].strip()[:40]
        text_like = head.replace("\t", " ").isprintable() and "\ufffd" not in head  # not undecodable bytes
        seen = repr(head) if text_like else "with binary data"
        raise KitsukeInputError(f"{where}:{start + 1}", f"not a BVH file: it starts {seen}, not HIERARCHY")
    motion_at = next((i for i, l in enumerate(lines) if l.strip().upper() == "MOTION"), None)
    if motion_at is None:
        raise KitsukeInputError(where, "no MOTION section (truncated?)")
    names, parents, offsets, channels, end_sites, n_channels = _parse_hierarchy(lines, motion_at, where)

    def header_value(i: int, key: str) -> str:
        if i >= len(lines):
            raise KitsukeInputError(f"{where}:{i + 1}", f"missing '{key}' (truncated?)")
        k, sep, v = lines[i].partition(":")
        if not lines[i].strip():  # said as "got ''"
            raise KitsukeInputError(f"{where}:{i + 1}", f"a blank line where '{key}: value' goes")
        if not sep or " ".join(k.split()).lower() != key.lower() or not v.strip():
            raise KitsukeInputError(f"{where}:{i + 1}", f"expected '{key}: value', got {lines[i].strip()!r}")
        return v.strip()

    frames_tok = header_value(motion_at + 1, "Frames")
    time_tok = header_value(motion_at + 2, "Frame Time")
    if not _WHOLE.fullmatch(frames_tok):
        raise KitsukeInputError(f"{where}:{motion_at + 2}", f"bad Frames value {frames_tok!r}")
    n_frames = int(frames_tok)
    try:
        frame_time = _header_float(time_tok)
    except ValueError:
        raise KitsukeInputError(f"{where}:{motion_at + 3}", f"bad Frame Time value {time_tok!r}") from None
    if n_frames < 1:
        raise KitsukeInputError(f"{where}:{motion_at + 2}", f"Frames: {n_frames}, no frames")
    if not (frame_time > 0 and math.isfinite(frame_time)):
        raise KitsukeInputError(f"{where}:{motion_at + 3}", f"Frame Time {time_tok} is not positive")
    if not MIN_FRAME_TIME_S <= frame_time <= MAX_FRAME_TIME_S:
        raise KitsukeInputError(
            f"{where}:{motion_at + 3}",
            f"Frame Time {time_tok} s is outside {MIN_FRAME_TIME_S:g}-{MAX_FRAME_TIME_S:g} s "
            f"({1 / MAX_FRAME_TIME_S:g} to {1 / MIN_FRAME_TIME_S:,.0f} frames a second)",
        )
    first = motion_at + 3
    body = lines[first:]
    while body and not body[-1].strip():
        body.pop()
    blank = next((i for i, line in enumerate(body) if not line.strip()), None)
    if blank is not None:  # else the frame count is off by one, named at the last line
        raise KitsukeInputError(f"{where}:{first + blank + 1}", "a blank line inside the motion data")
    if len(body) < n_frames:
        raise KitsukeInputError(
            f"{where}:{first + len(body)}", f"truncated: {n_frames} frames declared, {len(body)} found"
        )
    if len(body) > n_frames:
        raise KitsukeInputError(
            f"{where}:{first + n_frames + 1}", f"{len(body)} frame lines, but Frames: {n_frames}"
        )
    split = [l.split() for l in body]
    for i, toks in enumerate(split):
        if len(toks) != n_channels:
            raise KitsukeInputError(
                f"{where}:{first + i + 1}", f"{len(toks)} values, expected {n_channels} channels"
            )
    under = next((i for i, line in enumerate(body) if "_" in line), None)
    if under is not None:  # Python's float reads 1_000 as 1000; no BVH writer puts _ in a number
        tok = next(t for t in split[under] if "_" in t)
        raise KitsukeInputError(f"{where}:{first + under + 1}", f"not a number: {tok!r}")
    if len(pieces) == first + len(body) and not pieces[-1][len(body[-1]):] and _cut_short(split):
        raise KitsukeInputError(
            f"{where}:{first + len(body)}",
            f"truncated in its last value {split[-1][-1]!r}: the file ends there, with no line break, "
            f"and that column has {_decimals(split[0][-1])} decimals on every other frame",
        )
    try:
        values = np.array(split, dtype=np.float64).reshape(n_frames, n_channels)
    except ValueError:
        for i, toks in enumerate(split):
            for t in toks:
                try:
                    float(t)
                except ValueError:
                    raise KitsukeInputError(f"{where}:{first + i + 1}", f"not a number: {t!r}") from None
        raise
    bad = ~np.isfinite(values)
    if bad.any():
        i, c = np.argwhere(bad)[0]
        raise KitsukeInputError(f"{where}:{first + i + 1}", f"non-finite value {split[i][c]!r} in column {c + 1}")
    doc = BvhDocument(
        path=where,
        hierarchy_lines=lines[:motion_at],
        channels=channels,
        frame_time_token=time_tok,
        frame_lines=body,
        values=values,
        header_lines=tuple(lines[motion_at:first]),
        line_ends=tuple(piece[len(line):] for line, piece in zip(lines[: first + len(body)], pieces)),
    )
    skeleton = Skeleton(tuple(names), np.array(parents), np.array(offsets), end_sites)
    return doc, skeleton


def motion_from_values(
    skeleton_file_units: Skeleton,
    channels: list[JointChannels],
    values: np.ndarray,
    frame_time_s: float,
    scale_m: float,
    additive: np.ndarray | None = None,
) -> Motion:
    """Build a Motion in metres from channel values (file units, degrees).

    ``additive`` (J,) bool marks joints whose position channels add to the
    rest offset rather than replace it (see ``position_channels_add``).
    """
    f = values.shape[0]
    j = skeleton_file_units.n_joints
    rot = np.broadcast_to(np.eye(3), (f, j, 3, 3)).copy()
    trans = np.broadcast_to(skeleton_file_units.offsets_m * scale_m, (f, j, 3)).copy()
    for k, ch in enumerate(channels):
        order = ch.euler_order
        if order:
            rot[:, k] = Rotation.from_euler(order, values[:, ch.rotation_columns], degrees=True).as_matrix()
        add = additive is not None and additive[k]
        for col, axis in ch.position_columns:
            base = trans[:, k, axis] if add else 0.0
            trans[:, k, axis] = base + values[:, col] * scale_m
    skeleton_m = Skeleton(
        skeleton_file_units.names,
        skeleton_file_units.parents,
        skeleton_file_units.offsets_m * scale_m,
        {k: v * scale_m for k, v in skeleton_file_units.end_sites_m.items()},
    )
    return Motion(skeleton_m, rot, trans, frame_time_s)


def position_channels_add(skeleton: Skeleton, channels: list[JointChannels], values: np.ndarray) -> np.ndarray:
    """Per joint, whether its position channels add to its OFFSET.

    BVH writers disagree: most (and Blender's importer) take position channels
    as the joint's full translation, some (Character Creator exports among
    them) as a displacement from the OFFSET. Decided per joint from the data:
    channels that stay nearer to zero than to the OFFSET are displacements.

    Returns
    -------
    (J,) bool
    """
    out = np.zeros(skeleton.n_joints, dtype=bool)
    for k, ch in enumerate(channels):
        cols = ch.position_columns
        if not cols or not np.any(skeleton.offsets_m[k]):
            continue
        v = np.zeros((values.shape[0], 3))
        for col, axis in cols:
            v[:, axis] = values[:, col]
        off = skeleton.offsets_m[k]
        with np.errstate(over="ignore"):  # a broken 1e308 reads as inf here; read_bvh names it after
            to_offset = np.median(np.linalg.norm(v - off, axis=1))
            to_zero = np.median(np.linalg.norm(v, axis=1))
        out[k] = to_zero < to_offset
    return out


def read_bvh(
    path: str | os.PathLike,
    units: str | None = None,
    joint_map: dict[str, str] | None = None,
    require_y_up: bool = True,
) -> BvhClip:
    """Read a BVH file into metres, with its lower-body mapping.

    Parameters
    ----------
    path
        The file.
    units
        Force a unit (``m dm cm mm in cmu ft``); by default found from the leg length.
    joint_map
        Role -> joint name overrides (see ``kitsuke.core.mapping``).
    require_y_up
        Refuse a clip whose legs and trunk do not point along Y on most frames (a Z-up export);
        False: read it, with a note (``kitsuke inspect``, there to say what a file is).

    Raises
    ------
    KitsukeInputError
        Malformed file, no leg joints, zero-length leg bones, unknown units, not Y up.
    """
    doc, skel = parse_bvh(path)
    mapping = find_mapping(skel, doc.path, joint_map)
    if units is None:
        units_name, inferred = infer_units(leg_length_m(skel, mapping.joints), doc.path), True
    else:
        units_name, inferred = units, False
        check_given_units(leg_length_m(skel, mapping.joints), units, doc.path)
    scale = scale_for(units_name)
    columns = [c for ch in doc.channels for c in ch.rotation_columns]
    turned = np.abs(doc.values[:, columns]).max(axis=1) if columns and len(doc.values) else np.zeros(1)
    if turned.max() > MAX_ROTATION_DEG:  # 1e300 degrees read as some angle, silently
        i = int(np.argmax(turned > MAX_ROTATION_DEG))
        raise KitsukeInputError(f"{doc.path}:{len(doc.hierarchy_lines) + 4 + i}",
                                f"a rotation of {turned[i]:.3g}° (more than {MAX_ROTATION_DEG:,.0f}°)")
    additive = position_channels_add(skel, doc.channels, doc.values)
    motion = motion_from_values(
        skel, doc.channels, doc.values, float(doc.frame_time_token), scale, additive
    )
    far = np.abs(motion.local_translations_m).max(axis=(1, 2))
    if far.max() > MAX_POSITION_M:
        i = int(np.argmax(far > MAX_POSITION_M))
        raise KitsukeInputError(f"{doc.path}:{len(doc.hierarchy_lines) + 4 + i}",
                                f"a position {far[i]:.3g} m from the origin (more than {MAX_POSITION_M:g} m)")
    p = motion.positions_m() if motion.n_frames else np.zeros((0, len(skel.names), 3))
    lying = _not_y_up(p, mapping, find_upper_joints(skel))
    if lying and require_y_up:
        raise KitsukeInputError(doc.path, lying)
    notes = ((lying,) if lying else _side_notes(p, mapping)) + _end_notes(doc)  # a lying body's forward says nothing
    return BvhClip(motion, doc, mapping, units_name, scale, inferred, additive, notes)


def _end_notes(doc: BvhDocument) -> tuple[str, ...]:
    """A note when the last frame line ends without the line break and without the space that
    every other frame line ends with: a %g writer's file (Bandai) cut inside its last number
    reads whole (its last value short by a digit), and only that ending tells. Not refused: a
    whole file trimmed of its trailing white space ends so too."""
    lines = doc.frame_lines
    if len(lines) < 2 or not doc.line_ends or doc.line_ends[-1] != "":
        return ()
    if all(line[-1:].isspace() for line in lines[:-1]) and not lines[-1][-1:].isspace():
        return ((f"the last frame line ends with neither a line break nor the space every other ends with: "
                f"cut inside its last value? (read as {lines[-1].split()[-1]})"),)
    return ()


def _side_notes(p: np.ndarray, mapping: LowerBodyMapping) -> tuple[str, ...]:
    """A note when both feet point backward on most frames, (F, J, 3) world joint positions: the
    body's forward is (right hip to left hip) x up, so a rig whose Left and Right are the other
    way round reads as facing back, and the directional E and reach are read mirrored."""
    j = mapping.joints
    if p.shape[0] == 0 or "toe_l" not in j or "toe_r" not in j:
        return ()
    _, fwd, back = floor_axes(p[:, j["hip_l"]], p[:, j["hip_r"]])  # hips level in plan: not counted
    for s in "lr":
        back &= np.einsum("fj,fj->f", p[:, j[f"toe_{s}"]] - p[:, j[f"ankle_{s}"]], fwd) < 0.0
    if back.mean() <= BACKWARD_FEET_SHARE:
        return ()
    note = (f"both feet point backward on {100 * back.mean():.0f} % of the frames (toe behind ankle, forward "
            "being right hip to left hip x up): are the rig's left and right the other way round? (--map)")
    return (note,)


def _not_y_up(p: np.ndarray, mapping: LowerBodyMapping, upper: dict[str, int]) -> str:
    """What is wrong when a clip is not Y up, "" when it is: the legs (hip to ankle) hang along
    another axis than -Y on most frames, and so does the trunk (pelvis to neck) where the rig has
    one. (F, J, 3) world joint positions. A Z-up export was read as a body lying down, corrected
    on every frame and dressed seen from above; a clip sitting, its legs out ahead, is Y up by
    its trunk."""
    if p.shape[0] == 0:
        return ""

    def median_unit(v: np.ndarray) -> np.ndarray:
        n = np.linalg.norm(v, axis=1)
        return np.median(v[n > 0] / n[n > 0, None], axis=0) if (n > 0).any() else np.array([0.0, 1.0, 0.0])

    j = mapping.joints
    legs = median_unit(np.concatenate([p[:, j[f"hip_{s}"]] - p[:, j[f"ankle_{s}"]] for s in "lr"]))
    top = upper.get("neck", upper.get("chest"))
    pelvis = 0.5 * (p[:, j["hip_l"]] + p[:, j["hip_r"]])
    trunk = median_unit(p[:, top] - pelvis) if top is not None else legs
    if legs[1] >= MIN_LEG_UP or trunk[1] >= MIN_LEG_UP:
        return ""
    k = int(np.argmax(np.abs(legs)))
    along = ("-" if legs[k] > 0 else "+") + "XYZ"[k]
    hint = "a Z-up file? " if along == "-Z" else ""
    return (f"the legs hang along {along} (hip to ankle, on most frames), not -Y"
            f"{', and the trunk stands no nearer +Y' if top is not None else ''}: "
            f"{hint}kitsuke reads BVH with Y up; turn the clip to Y up and try again")
