"""BVH reading: the 8 real clips, and malformed files that must fail clearly."""

import math

import numpy as np
import pytest

from kitsuke.core.lower_body import ANKLE, TOE, lower_body_from_motion
from kitsuke.core.mapping import leg_length_m
from kitsuke.errors import KitsukeInputError
from kitsuke.source.bvh import parse_bvh, read_bvh


def test_real_clip_reads(read_clip, clip_info, clip_stem):
    stem = clip_stem
    fps, frames, units, _ = clip_info[stem]
    clip = read_clip(stem)
    m = clip.motion
    assert m.n_frames == frames
    assert m.fps == pytest.approx(fps, rel=1e-3)
    assert clip.document.values.shape == (frames, clip.document.n_channels)
    assert len(clip.document.frame_lines) == frames
    assert clip.units == units
    leg = leg_length_m(m.skeleton, clip.mapping.joints)
    assert 0.7 <= leg <= 1.1, leg
    pos = m.positions_m()
    assert np.all(np.isfinite(pos))
    # feet near the floor (Y up, floor at 0): the lowest ankle/toe of each frame
    lb = lower_body_from_motion(m, clip.mapping)
    feet = lb.positions_m[:, [ANKLE["l"], TOE["l"], ANKLE["r"], TOE["r"]], 1].min(axis=1)
    assert -0.05 <= np.median(feet) <= 0.15, np.median(feet)
    assert feet.min() > -0.1
    # the pelvis stands about a leg length above it in most frames
    assert np.median(lb.positions_m[:, 0, 1]) > 0.6 * leg


def test_real_clip_frame_lines_round_trip(read_clip):
    doc = read_clip("bandai_bow_normal_001").document
    again = np.array([l.split() for l in doc.frame_lines], dtype=float)
    np.testing.assert_array_equal(again, doc.values)
    assert doc.hierarchy_lines[0].strip() == "HIERARCHY"


# ---------------------------------------------------------------- malformed files

N = 24  # channels of the small file below: 6 at the root, 3 per leg joint

def _bvh(
    names=("Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot"),
    knee_offset="0.0 -42.0 0.0",
    frames=3,
    frame_lines=None,
    motion=True,
) -> list[str]:
    """A small valid BVH (cm) with two legs; returns its lines."""
    root, lhip, lknee, lfoot, rhip, rknee, rfoot = names
    lines = ["HIERARCHY", f"ROOT {root}", "{", "  OFFSET 0.0 0.0 0.0",
             "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for hip, knee, foot, x in ((lhip, lknee, lfoot, 10.0), (rhip, rknee, rfoot, -10.0)):
        lines += [
            f"  JOINT {hip}", "  {", f"    OFFSET {x} 0.0 0.0", "    CHANNELS 3 Zrotation Xrotation Yrotation",
            f"    JOINT {knee}", "    {", f"      OFFSET {knee_offset}", "      CHANNELS 3 Zrotation Xrotation Yrotation",
            f"      JOINT {foot}", "      {", "        OFFSET 0.0 -42.0 0.0", "        CHANNELS 3 Zrotation Xrotation Yrotation",
            "        End Site", "        {", "          OFFSET 0.0 -5.0 12.0", "        }",
            "      }", "    }", "  }",
        ]
    lines.append("}")
    if motion:
        if frame_lines is None:
            frame_lines = [" ".join(["0.0", "90.0", "0.0"] + ["0.0"] * 21) for _ in range(frames)]
        lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.033333"] + frame_lines
    return lines


def _write(tmp_path, lines, name="clip.bvh"):
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n")
    return p


def _line_of(lines, prefix, start=0):
    """1-based number of the first line from ``start`` that starts with ``prefix`` (stripped)."""
    return next(i + 1 for i in range(start, len(lines)) if lines[i].strip().startswith(prefix))


def test_synthetic_valid_file_reads(tmp_path):
    p = _write(tmp_path, _bvh())
    clip = read_bvh(p)
    assert clip.units == "cm" and clip.mapping.family == "cgspeed/mixamo"
    assert clip.motion.n_frames == 3
    pos = clip.motion.positions_m()
    np.testing.assert_allclose(pos[0, 3], [0.1, 0.06, 0.0], atol=1e-12)  # LeftFoot, metres
    assert clip.motion.frame_time_s == pytest.approx(0.033333)


def _raises(path, *needles):
    with pytest.raises(KitsukeInputError) as e:
        read_bvh(path)
    msg = str(e.value)
    assert str(path) in msg
    for n in needles:
        assert n in msg, (n, msg)
    return e.value


def test_truncated_frames(tmp_path):
    lines = _bvh(frames=5, frame_lines=[" ".join(["0"] * N)] * 3)
    p = _write(tmp_path, lines)
    err = _raises(p, "truncated", "5 frames declared, 3 found")
    assert err.where == f"{p}:{len(lines)}"  # the last line there is


def test_truncated_real_clip(tmp_path, mocap_dir):
    lines = (mocap_dir / "cmu_02_01_walk.bvh").read_text().splitlines()
    assert lines[185].startswith("Frames: 343")
    p = _write(tmp_path, lines[:300], "cut.bvh")
    err = _raises(p, "343 frames declared, 113 found")
    assert err.where == f"{p}:300"


def test_a_clip_cut_inside_its_last_number_is_refused(tmp_path, mocap_dir):
    """Cut one digit into its last value, the CMU walk had every frame and every value, and read
    as a clip whose last frame's right toe was 3.3779 where the capture wrote 3.377900."""
    text = (mocap_dir / "cmu_02_01_walk.bvh").read_bytes().rstrip()  # ends "... 3.377900 \r\n"
    assert text.endswith(b"3.377900")
    p = tmp_path / "cut.bvh"
    p.write_bytes(text[:-2])
    err = _raises(p, "truncated in its last value '3.3779'", "6 decimals on every other frame")
    assert err.where == f"{p}:530"
    whole = tmp_path / "whole.bvh"  # the same clip ended without a line break is whole, and reads
    whole.write_bytes(text)
    np.testing.assert_array_equal(read_bvh(whole).document.values,
                                  read_bvh(mocap_dir / "cmu_02_01_walk.bvh").document.values)


def test_a_clip_written_as_g_ends_where_it_ends(tmp_path, mocap_dir):
    """Bandai writes its values as %g (8.58687e-06, -16.5852): a shorter last value is no sign of
    a cut, and the clip ended without a line break reads as it is; cut inside its last value it
    read with nothing said, where the line's ending tells (a note)."""
    text = (mocap_dir / "bandai_bow_normal_001.bvh").read_bytes().rstrip()
    p = tmp_path / "bow.bvh"
    p.write_bytes(text[:-1])
    clip = read_bvh(p)
    assert clip.document.values[-1, -1] == pytest.approx(-16.585)
    # read, but said: every other frame line ends with a space, this one with neither it nor a line break
    assert clip.notes == (("the last frame line ends with neither a line break nor the space every other ends "
                          "with: cut inside its last value? (read as -16.585)"),)
    whole = (mocap_dir / "bandai_bow_normal_001.bvh").read_bytes()
    p.write_bytes(whole.rstrip(b"\r\n"))  # ended after its last space, no line break: nothing to say
    assert read_bvh(p).notes == () and read_bvh(mocap_dir / "bandai_bow_normal_001.bvh").notes == ()


def test_more_frame_lines_than_declared(tmp_path):
    lines = _bvh(frames=2, frame_lines=[" ".join(["0"] * N)] * 4)
    p = _write(tmp_path, lines)
    motion_line = _line_of(lines, "MOTION")
    err = _raises(p, "4 frame lines, but Frames: 2")
    assert err.where == f"{p}:{motion_line + 5}"  # the first line past the declared frames


def test_a_blank_line_inside_the_motion_is_named_where_it_is(tmp_path):
    """It made the frame lines one more than declared, named at the last line of the file."""
    frame = " ".join(["0"] * N)
    lines = _bvh(frames=3, frame_lines=[frame, "", frame, frame])
    p = _write(tmp_path, lines)
    err = _raises(p, "a blank line inside the motion data")
    assert err.where == f"{p}:{_line_of(lines, 'MOTION') + 4}"  # the blank line, after the first frame


def test_a_blank_line_where_frames_goes_says_so(tmp_path):
    """It read "expected 'Frames: value', got ''"."""
    lines = _bvh()
    at = _line_of(lines, "MOTION")
    lines.insert(at, "")  # after MOTION (its 1-based line number is the blank's index)
    p = _write(tmp_path, lines)
    err = _raises(p, "a blank line where 'Frames: value' goes")
    assert err.where == f"{p}:{at + 1}"


def test_frame_line_with_wrong_value_count(tmp_path):
    fl = [" ".join(["0"] * N)] * 4
    fl[2] = " ".join(["0"] * (N - 1))
    lines = _bvh(frames=4, frame_lines=fl)
    p = _write(tmp_path, lines)
    bad_line = _line_of(lines, "Frame Time") + 3
    err = _raises(p, f"{N - 1} values, expected {N} channels")
    assert err.where == f"{p}:{bad_line}"


@pytest.mark.parametrize("token", ["nan", "NaN", "inf", "-inf"])
def test_non_finite_value(tmp_path, token):
    fl = [" ".join(["0"] * N)] * 3
    fl[1] = " ".join(["0"] * 7 + [token] + ["0"] * (N - 8))
    lines = _bvh(frames=3, frame_lines=fl)
    p = _write(tmp_path, lines)
    err = _raises(p, "non-finite", "column 8")
    assert err.where == f"{p}:{_line_of(lines, 'Frame Time') + 2}"


@pytest.mark.parametrize(("value", "frame"), [("x1", 0), ("1_0", 1)])  # Python's float reads 1_0 as 10
def test_non_numeric_value(tmp_path, value, frame):
    fl = [" ".join(["0"] * N)] * 3
    fl[frame] = " ".join(["0"] * (N - 1) + [value])
    lines = _bvh(frames=3, frame_lines=fl)
    p = _write(tmp_path, lines)
    err = _raises(p, f"not a number: {value!r}")
    assert err.where == f"{p}:{_line_of(lines, 'Frame Time') + 1 + frame}"


def test_bad_number_in_offset_names_line(tmp_path):
    lines = _bvh(knee_offset="0.0 -4x2 0.0")
    p = _write(tmp_path, lines)
    err = _raises(p, "'-4x2'")
    assert err.where == f"{p}:{_line_of(lines, 'OFFSET 0.0 -4x2')}"


@pytest.mark.parametrize(("find", "bad", "expect"), [
    ("OFFSET 0.0 -42.0", "OFFSET 0.0 -4_2.0 0.0", "expected a number, got '-4_2.0'"),  # float(): -42.0
    ("OFFSET 0.0 -42.0", "OFFSET 0.0 -\u0664\u0662 0.0", "expected a number, got '-\u0664\u0662'"),  # Arabic-Indic 42
    ("Frames:", "Frames: 1_0", "bad Frames value '1_0'"),
    ("Frame Time", "Frame Time: 0.033_3", "bad Frame Time value '0.033_3'"),
    ("CHANNELS 3", "CHANNELS 0_3 Zrotation Xrotation Yrotation", "bad channel count '0_3'"),
    ("CHANNELS 3", "CHANNELS -3 Zrotation Xrotation Yrotation", "bad channel count '-3'"),  # ran columns back
    ("CHANNELS 3", "CHANNELS +3 Zrotation Xrotation Yrotation", "bad channel count '+3'"),
])
def test_a_header_number_not_as_bvh_writes_it_names_its_line(tmp_path, find, bad, expect):
    """Python's float and int take 1_0, other scripts' digits and a sign on a count; no BVH
    writer prints them, and read as Python does they made a different file."""
    lines = _bvh()
    i = _line_of(lines, find) - 1
    lines[i] = lines[i][: len(lines[i]) - len(lines[i].lstrip())] + bad
    p = _write(tmp_path, lines)
    assert _raises(p, expect).where == f"{p}:{i + 1}"


@pytest.mark.parametrize("key", ["Frame\tTime", "Frame  Time", "frame time"])
def test_the_frame_time_key_reads_with_any_spacing(tmp_path, key):
    lines = _bvh()
    i = _line_of(lines, "Frame Time") - 1
    lines[i] = lines[i].replace("Frame Time", key)
    clip = read_bvh(_write(tmp_path, lines))
    assert clip.motion.n_frames == 3 and clip.motion.frame_time_s > 0


def test_no_leg_joints(tmp_path):
    names = ("Hips", "Spine", "Chest", "Neck", "LeftArm", "LeftForeArm", "LeftHand")
    p = _write(tmp_path, _bvh(names=names))
    _raises(p, "no leg joints", "hip_l", "knee_r")


def test_zero_length_thigh(tmp_path):
    p = _write(tmp_path, _bvh(knee_offset="0 0 0"))
    err = _raises(p, "LeftLeg", "zero-length")
    assert err.where == str(p)


@pytest.mark.parametrize("text, expect", [
    ("hello world\n", "1: not a BVH file: it starts 'hello world', not HIERARCHY"),
    ("\n\n  \n", "empty file, not a BVH"),
    ("\n\xff\xd8\xff\xe0 JFIF\n", "2: not a BVH file: it starts"),
])
def test_a_file_that_is_not_a_bvh_says_so(tmp_path, text, expect):
    p = tmp_path / "x.bvh"
    p.write_text(text, encoding="latin-1")
    _raises(p, expect)


def test_missing_motion_section(tmp_path):
    p = _write(tmp_path, _bvh(motion=False))
    _raises(p, "no MOTION section")


def test_missing_frames_header(tmp_path):
    lines = _bvh()
    i = _line_of(lines, "Frames:") - 1
    lines[i] = "Frame count 3"
    p = _write(tmp_path, lines)
    err = _raises(p, "Frames")
    assert err.where == f"{p}:{i + 1}"


def test_unclosed_hierarchy(tmp_path):
    lines = _bvh()
    i = _line_of(lines, "MOTION") - 1
    del lines[i - 1]  # the root's closing brace
    p = _write(tmp_path, lines)
    _raises(p, "not closed")


def test_unreadable_file(tmp_path):
    p = tmp_path / "absent.bvh"
    with pytest.raises(KitsukeInputError) as e:
        parse_bvh(p)
    assert str(p) in str(e.value) and "cannot read" in str(e.value)


def test_additive_position_channels_detected(tmp_path):
    # CC-style: root position channels near zero while the OFFSET holds the height
    lines = _bvh()
    lines[3] = "  OFFSET 0.0 90.0 0.0"
    fl = [" ".join(["1.0", "0.5", "0.0"] + ["0.0"] * 21)] * 3
    i = _line_of(lines, "Frame Time")
    lines[i:] = fl
    clip = read_bvh(_write(tmp_path, lines))
    assert clip.additive_positions[0]
    np.testing.assert_allclose(clip.motion.positions_m()[0, 0], [0.01, 0.905, 0.0], atol=1e-12)
    assert math.isclose(clip.scale_m, 0.01)


def test_a_rotation_axis_given_twice_names_its_line(tmp_path):
    lines = _bvh()
    i = _line_of(lines, "CHANNELS 3", 0) - 1
    lines[i] = lines[i].replace("Zrotation Xrotation Yrotation", "Zrotation Zrotation Xrotation")
    p = _write(tmp_path, lines)
    err = _raises(p, "a rotation axis given twice: Zrotation Zrotation Xrotation")
    assert err.where == f"{p}:{i + 1}"


@pytest.mark.parametrize("token", ["1e-300", "0.00001", "1.5", "100", "1e300"])
def test_a_frame_time_outside_1_to_10000_fps_is_refused(tmp_path, token):
    lines = _bvh()
    i = _line_of(lines, "Frame Time") - 1
    lines[i] = f"Frame Time: {token}"
    p = _write(tmp_path, lines)
    err = _raises(p, f"Frame Time {token} s is outside 0.0001-1 s")
    assert err.where == f"{p}:{i + 1}"


def test_a_frame_time_word_names_the_frame_time_line(tmp_path):
    lines = _bvh()
    i = _line_of(lines, "Frame Time") - 1
    lines[i] = "Frame Time: fast"
    p = _write(tmp_path, lines)
    assert _raises(p, "bad Frame Time value 'fast'").where == f"{p}:{i + 1}"


def test_a_root_a_kilometre_away_names_its_frame_line(tmp_path):
    lines = _bvh()
    first = _line_of(lines, "Frame Time")  # the frames start on the next line
    lines[first + 1] = lines[first + 1].replace("0.0 90.0", "0.0 1e9", 1)  # the second frame, 10,000 km up
    p = _write(tmp_path, lines)
    assert _raises(p, "a position 1e+07 m from the origin").where == f"{p}:{first + 2}"


@pytest.mark.parametrize("angle, said", [("1e300", "1e+300°"), ("-2e5", "2e+05°")])
def test_a_rotation_past_any_motions_names_its_frame_line(tmp_path, angle, said):
    """1e300° read as some angle and changed the figures (the kick's v corr 0.33 to 0.54);
    the shared clips' largest is 861° (a Character Creator twist joint wound up)."""
    lines = _bvh()
    first = _line_of(lines, "Frame Time")
    words = lines[first + 2].split()
    words[7] = angle  # the third frame's left hip, about X
    lines[first + 2] = " ".join(words)
    p = _write(tmp_path, lines)
    assert _raises(p, f"a rotation of {said} (more than 100,000°)").where == f"{p}:{first + 3}"


def test_a_position_near_the_float_limit_is_one_line_and_no_warning(tmp_path):
    """1e308 cm: squaring it for its length overflowed, and numpy's RuntimeWarning came before
    the one line."""
    import warnings

    lines = _bvh()
    lines[3] = "  OFFSET 0.0 90.0 0.0"  # a root with an OFFSET: its channels are weighed against it
    first = _line_of(lines, "Frame Time")
    lines[first + 1] = lines[first + 1].replace("0.0 90.0", "0.0 1e308", 1)
    p = _write(tmp_path, lines)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _raises(p, "a position 1e+306 m from the origin").where == f"{p}:{first + 2}"


@pytest.mark.parametrize("root_turn, along", [("0.0 90.0 0.0", "-Z"), ("90.0 0.0 0.0", "+X"), ("0.0 180.0 0.0", "+Y")])
def test_a_clip_that_is_not_y_up_is_refused(tmp_path, root_turn, along):
    """A Z-up export (3ds Max's) was read as a body lying down: corrected on every frame,
    raised 62 cm, dressed seen from above, exit 0. The root turned 90 degrees about X hangs the
    legs along -Z; about Z, along +X; upside down, +Y."""
    lines = _bvh(frame_lines=[f"0.0 0.0 90.0 {root_turn} " + " ".join(["0.0"] * 18)] * 3)
    p = _write(tmp_path, lines)
    err = _raises(p, f"the legs hang along {along} (hip to ankle, on most frames), not -Y")
    assert ("a Z-up file?" in err.problem) == (along == "-Z")
    upright = _bvh()[-1]  # on most frames upright (two lying down, as a fall would): read
    turned = f"0.0 90.0 0.0 {root_turn} " + " ".join(["0.0"] * 18)
    p = _write(tmp_path, _bvh(frames=5, frame_lines=[turned, turned, upright, upright, upright]), "most.bvh")
    assert read_bvh(p).motion.n_frames == 5


def test_a_clip_sitting_with_its_legs_out_ahead_is_y_up_by_its_trunk(tmp_path):
    """Judged by the legs alone, a Y-up clip sitting on the floor, legs straight out ahead, was
    refused as not Y up; its trunk stands up. ``inspect`` reads a clip that is not, with a note."""
    from kitsuke.cli import main

    lines = _bvh(frames=1, frame_lines=[" ".join(["0.0"] * (N + 6))])
    root_end = len(lines) - 1 - lines[::-1].index("}")  # the ROOT's closing brace
    lines[root_end:root_end] = ["  JOINT Spine1", "  {", "    OFFSET 0.0 20.0 0.0",
                                "    CHANNELS 3 Zrotation Xrotation Yrotation", "    JOINT Neck1", "    {",
                                "      OFFSET 0.0 30.0 0.0", "      CHANNELS 3 Zrotation Xrotation Yrotation",
                                "      End Site", "      {", "        OFFSET 0.0 10.0 0.0", "      }", "    }", "  }"]
    sitting = ["0.0"] * (N + 6)
    sitting[1], sitting[7], sitting[16] = "10.0", "-90.0", "-90.0"  # both thighs turned forward about X
    lines[-1] = " ".join(sitting)
    p = _write(tmp_path, lines, "sitting.bvh")
    clip = read_bvh(p)
    legs = clip.motion.positions_m()[0][[3, 0]]  # the left ankle ahead of the hips, at their height
    assert abs(legs[0, 1] - legs[1, 1]) < 1e-9 and legs[0, 2] - legs[1, 2] > 0.5
    assert clip.notes == ()
    lying = _bvh(frame_lines=["0.0 0.0 90.0 0.0 90.0 0.0 " + " ".join(["0.0"] * 18)] * 3)
    q = _write(tmp_path, lying, "lying.bvh")
    assert "the legs hang along -Z" in read_bvh(q, require_y_up=False).notes[0]
    assert main(["inspect", str(q)]) == 0


def test_a_joint_name_with_spaces_is_the_rest_of_its_line(tmp_path):
    """3ds Max's Biped writes "JOINT Bip01 L Thigh": read as a joint "Bip01" and then "unexpected
    'L' in HIERARCHY". A brace on the same line ends the name."""
    names = ("Bip01 Pelvis", "Bip01 L Thigh", "Bip01 L Calf", "Bip01 L Foot",
             "Bip01 R Thigh", "Bip01 R Calf", "Bip01 R Foot")
    lines = _bvh(names=names)
    lines[lines.index("  JOINT Bip01 L Thigh") + 1] = "  {"
    lines[lines.index("  JOINT Bip01 R Thigh")] = "  JOINT Bip01 R Thigh {"
    del lines[lines.index("  JOINT Bip01 R Thigh {") + 1]
    clip = read_bvh(_write(tmp_path, lines))
    assert clip.motion.skeleton.names[:4] == names[:4] and clip.mapping.family == "3dsmax-biped"
    assert clip.mapping.names(clip.motion.skeleton)["hip_r"] == "Bip01 R Thigh"


def test_a_rig_with_left_and_right_swapped_is_read_with_a_note(tmp_path):
    """The CMU walk with its Left and Right joints' names swapped was corrected differently (its
    body read as facing back, E and the reach mirrored: step x 1.32 against 1.10) and said nothing."""
    from tests.paths import MOCAP

    text = (MOCAP / "cmu_02_01_walk.bvh").read_text()
    swapped = tmp_path / "swapped.bvh"
    swapped.write_text(text.replace("Left", "@").replace("Right", "Left").replace("@", "Right"))
    (note,) = read_bvh(swapped).notes
    import re

    from kitsuke.source.bvh import BACKWARD_FEET_SHARE

    share = re.match(r"both feet point backward on (\d+) % of the frames", note)
    assert share and int(share[1]) > 100 * BACKWARD_FEET_SHARE, note  # the note's own "most frames"
    assert "left and right the other way round" in note
    assert read_bvh(MOCAP / "cmu_02_01_walk.bvh").notes == ()


def test_a_byte_order_mark_is_not_content(tmp_path):
    p = tmp_path / "bom.bvh"
    p.write_bytes("\ufeff".encode() + ("\n".join(_bvh()) + "\n").encode())
    assert read_bvh(p).motion.n_frames == 3


def test_a_message_is_one_line_of_bounded_length(tmp_path):
    lines = _bvh()
    lines.insert(2, "\x00" * 5000)  # a binary token in the hierarchy
    p = _write(tmp_path, lines)
    err = _raises(p, "unexpected")
    assert "\n" not in str(err)
    assert len(err.problem) <= 240 and str(err) == f"{p}:3: {err.problem}"


def test_a_second_root_is_refused_where_it_starts(tmp_path):
    """A file with two skeletons, the second ROOT after the first closed, is not read as one."""
    lines = _bvh()
    at = _line_of(lines, "MOTION") - 1
    lines[at:at] = ["ROOT Prop", "{", "  OFFSET 0.0 0.0 0.0", "  CHANNELS 0", "}"]
    p = _write(tmp_path, lines)
    assert _raises(p, "more than one ROOT").where == f"{p}:{at + 1}"


def test_each_end_site_belongs_to_the_joint_it_closes(tmp_path):
    """The two feet's End Sites (0, -5, 12) in the file's units, on the feet (joints 3 and 6), not
    on the joints before them."""
    from kitsuke.source.bvh import parse_bvh

    _, skel = parse_bvh(_write(tmp_path, _bvh()))
    assert sorted(skel.end_sites_m) == [3, 6]
    for j in (3, 6):
        np.testing.assert_array_equal(skel.end_sites_m[j], [0.0, -5.0, 12.0])


def test_frames_zero_is_no_frames(tmp_path):
    p = _write(tmp_path, _bvh(frames=0, frame_lines=[]))
    _raises(p, "Frames: 0, no frames")


def test_one_frame_line_more_than_declared(tmp_path):
    lines = _bvh(frames=2, frame_lines=[" ".join(["0"] * N)] * 3)
    p = _write(tmp_path, lines)
    assert _raises(p, "3 frame lines, but Frames: 2").where == f"{p}:{_line_of(lines, 'MOTION') + 5}"


def test_a_frame_time_of_one_second_reads(tmp_path):
    """1 s a frame is the slowest accepted (MAX_FRAME_TIME_S), not refused."""
    lines = _bvh()
    lines[_line_of(lines, "Frame Time") - 1] = "Frame Time: 1"
    assert read_bvh(_write(tmp_path, lines)).motion.frame_time_s == 1.0


def test_a_root_two_kilometres_away_is_refused(tmp_path):
    """MAX_POSITION_M is 1 km: a root 2 km up (200,000 cm) is a broken value, 100 m up is not."""
    lines = _bvh()
    first = _line_of(lines, "Frame Time")
    lines[first] = lines[first].replace("0.0 90.0", "0.0 10000.0", 1)  # 100 m up: read
    read_bvh(_write(tmp_path, lines, "near.bvh"))
    lines[first] = lines[first].replace("0.0 10000.0", "0.0 200000.0", 1)
    p = _write(tmp_path, lines)
    assert _raises(p, "a position 2e+03 m from the origin").where == f"{p}:{first + 1}"
