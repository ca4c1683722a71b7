"""The kitsuke command, run as a user runs it (a real subprocess)."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import kitsuke
from tests.paths import MOCAP

KICK = MOCAP / "bandai_kick_normal_001.bvh"


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "kitsuke", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=300, check=False)


def test_inspect_names_units_and_mapping():
    r = run("inspect", MOCAP / "cmu_02_01_walk.bvh")
    assert r.returncode == 0, r.stderr
    assert "units       cmu" in r.stdout
    assert "cgspeed/mixamo" in r.stdout
    assert "hip_l    LeftUpLeg" in r.stdout
    assert "343 at 120 fps (Frame Time 0.008333 s; 2.86 s)" in r.stdout  # 1 / 0.008333 is 120.005
    assert "  neck       Neck1\n" in r.stdout and "  wrist_r    RightHand\n" in r.stdout  # what the kimono's top follows
    r = run("inspect", MOCAP / "cmu_135_04_front_kick_daz.bvh")
    assert "  shoulder_l lShldr\n" in r.stdout and "(none: placed from the hips)" not in r.stdout


def test_correct_writes_bvh_report_and_plots(tmp_path):
    out = tmp_path / "k.bvh"
    r = run("correct", KICK, "-o", out, "--report", tmp_path / "r.json", "--plot", tmp_path / "plots")
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 100_000
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["methods"][0]["method"] == "paper"
    assert rep["methods"][0]["violation_frames"] == 0
    assert rep["methods"][0]["raw_violation_frames"] > 100
    floor = rep["floor"]  # what the written BVH carries: the kick raised and its feet turned toe up
    assert floor["raised_frames"] > 100 and 0.05 < floor["largest_lift_m"] < 0.2
    assert floor["turned_frames"] > 100 and 10.0 < floor["largest_turn_deg"] < 90.0
    said = re.search(r"raised on (\d+) frames, by up to ([0-9.]+) cm", r.stdout)
    assert int(said.group(1)) == floor["raised_frames"]
    # the figures are the corrector's, not the written BVH's (which has the lift and turn): said so
    assert "before this lift and turn" in floor["figures"] and "figures before the floor lift and foot turn given after the table" in r.stdout
    for png in ("floor.png", "heights.png", "steps.png"):
        assert (tmp_path / "plots" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| paper |" in r.stdout


def test_correct_writes_full_translations_when_asked(tmp_path):
    from kitsuke.source.bvh import read_bvh

    cc = MOCAP / "cmu_05_03_side_arabesque_cc.bvh"
    r = run("inspect", cc)
    assert "positions   added to OFFSET for CC_Base_Hip" in r.stdout, r.stdout
    for how in ("as-read", "full"):
        assert run("correct", cc, "-o", tmp_path / f"{how}.bvh", "--positions", how).returncode == 0
    as_read, full = (read_bvh(tmp_path / f"{how}.bvh") for how in ("as-read", "full"))
    assert as_read.additive_positions.any() and not full.additive_positions.any()
    assert np.abs(full.motion.positions_m() - as_read.motion.positions_m()).max() < 5e-8


def test_compare_has_every_method():
    r = run("compare", KICK)
    assert r.returncode == 0, r.stderr
    for m in ("paper", "paper-no-reach", "paper-literal", "per-frame", "clamp", "none"):
        assert f"| {m} |" in r.stdout


def test_compare_says_nothing_of_the_clip_where_its_report_cannot_be_written():
    """A folder that refuses a new file though writable by its mode (/proc, as root; refused by
    the mode check as anyone else): the table was printed, then the error, exit 2."""
    r = run("compare", MOCAP / "bandai_bow_normal_001.bvh", "--report", "/proc/kitsuke_report.json")
    assert r.returncode == 2 and r.stdout == "" and r.stderr.count("\n") == 1, (r.stdout, r.stderr)
    assert "/proc/kitsuke_report.json" in r.stderr


def test_compare_with_a_profile_without_reach_lists_paper_once(tmp_path):
    """The provisional profile has no reach: paper-no-reach is paper there, and was a second 'paper' row."""
    provisional = Path(kitsuke.__file__).parent / "correction" / "data" / "provisional_komon_M.json"
    r = run("compare", KICK, "--profile", provisional, "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("| paper |") == 1 and "(no reach: paper-no-reach is paper)" in r.stdout
    names = [m["method"] for m in json.loads((tmp_path / "r.json").read_text())["methods"]]
    assert names == ["paper", "paper-literal", "per-frame", "clamp", "none"]


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT LeftUpLeg
  {
    OFFSET 9 -5 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT LeftLeg
    {
      OFFSET 0 -42 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LeftFoot
      {
        OFFSET 0 -40 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -5 10
        }
      }
    }
  }
  JOINT RightUpLeg
  {
    OFFSET -9 -5 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT RightLeg
    {
      OFFSET 0 -42 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT RightFoot
      {
        OFFSET 0 -40 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -5 10
        }
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.033333
"""
ROW = "0 92 0 0 0 0 " + "0 0 0 " * 6
FIRST = GOOD.count("\n") + 1  # line number of the first frame line


@pytest.mark.parametrize(
    "name, text, expect",
    [
        ("truncated.bvh", GOOD + ROW + "\n", f":{FIRST}: truncated: 2 frames declared, 1 found"),
        ("channels.bvh", GOOD + ROW + "\n" + ROW + " 0\n", f":{FIRST + 1}: 25 values, expected 24 channels"),
        ("nan.bvh", GOOD + ROW + "\n" + ROW.replace("92", "nan", 1) + "\n",
         f":{FIRST + 1}: non-finite value 'nan' in column 2"),
        ("inf.bvh", GOOD.replace("OFFSET 9 -5 0", "OFFSET 9 inf 0", 1) + ROW + "\n" + ROW + "\n",
         ":8: non-finite number 'inf' in the hierarchy"),
        ("count.bvh", GOOD.replace("CHANNELS 3", "CHANNELS 4", 1) + ROW + "\n" + ROW + "\n",
         ":9: CHANNELS 4 but 3 channel names before 'JOINT'"),
        ("nolegs.bvh", GOOD.replace("LeftUpLeg", "Thing1").replace("RightUpLeg", "Thing2") + ROW + "\n" + ROW + "\n",
         "no leg joints found"),
        ("zero.bvh", GOOD.replace("OFFSET 0 -42 0", "OFFSET 0 0 0", 1) + ROW + "\n" + ROW + "\n",
         "zero-length bone"),
    ],
)
def test_bad_input_gives_one_line_exit_2_and_no_output(tmp_path, name, text, expect):
    src = _write(tmp_path, name, text)
    out = tmp_path / "out" / "x.bvh"
    r = run("correct", src, "-o", out, "--report", tmp_path / "out" / "r.json")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert str(src) in lines[0] and expect in lines[0], lines[0]
    assert "Traceback" not in r.stderr
    assert not out.exists() and not (tmp_path / "out" / "r.json").exists()


def test_a_clip_corrected_twice_is_written_the_same(tmp_path):
    # The written BVH read back (angles to 1e-6 degree) starts no new correction, nor a lift.
    once, twice = tmp_path / "once.bvh", tmp_path / "twice.bvh"
    assert run("correct", KICK, "-o", once).returncode == 0
    r = run("correct", once, "-o", twice)
    assert r.returncode == 0 and "raised" not in r.stdout, r.stdout
    assert twice.read_bytes() == once.read_bytes()


def test_a_binary_file_is_not_quoted_back(tmp_path):
    for name, content in (("bin.bvh", bytes(range(256)) * 4), ("png.bvh", b"\x89PNG\r\n\x1a\n" + bytes(64))):
        src = tmp_path / name
        src.write_bytes(content)
        r = run("inspect", src)
        assert r.returncode == 2
        assert r.stderr.strip() == f"kitsuke: {src}:1: not a BVH file: it starts with binary data, not HIERARCHY"
    src = _write(tmp_path, "tabs.bvh", "frame\tx\ty\n1\t2\t3\n")  # text, with tabs: quoted
    assert "it starts 'frame\\tx\\ty', not HIERARCHY" in run("inspect", src).stderr


def test_good_minimal_file_corrects(tmp_path):
    src = _write(tmp_path, "ok.bvh", GOOD + ROW + "\n" + ROW + "\n")
    r = run("correct", src, "-o", tmp_path / "ok_out.bvh")
    assert r.returncode == 0, r.stderr
    from kitsuke.source.bvh import read_bvh

    assert read_bvh(tmp_path / "ok_out.bvh").motion.n_frames == 2


def test_missing_file(tmp_path):
    r = run("inspect", tmp_path / "nope.bvh")
    assert r.returncode == 2 and "cannot read" in r.stderr


@pytest.mark.slow  # over 10 s
def test_demo_writes_the_experiment(tmp_path):
    """The demo's report, plots, video and both BVHs per motion. Its corrected.bvh, read back, is
    the corrected motion: no frame with a knee or ankle outside K, where its raw.bvh has many (the
    raw clip written under the corrected name passed, the file only checked to exist)."""
    from kitsuke.core.lower_body import lower_body_from_motion
    from kitsuke.correction.metrics import VIOLATION_TOL_M, outside_m
    from kitsuke.correction.profile import load_profile
    from kitsuke.source.bvh import read_bvh

    r = run("demo", "-o", tmp_path / "demo")
    assert r.returncode == 0, r.stderr
    rep = json.loads((tmp_path / "demo" / "report.json").read_text())
    assert set(rep["motions"]) == {"side_spread", "front_lift"}
    profile = load_profile()
    assert rep["profile"] == profile.name
    for name in rep["motions"]:
        paper = rep["motions"][name][0]
        assert paper["method"] == "paper" and paper["violation_frames"] == 0
        assert (tmp_path / "demo" / name / "floor.png").exists()
        raw, cor = (read_bvh(tmp_path / "demo" / name / f"{how}.bvh") for how in ("raw", "corrected"))
        raw_m, cor_m = (lower_body_from_motion(c.motion, c.mapping).positions_m for c in (raw, cor))
        assert raw_m.shape == cor_m.shape
        raw_out, cor_out = (int((outside_m(p, profile) > VIOLATION_TOL_M).sum()) for p in (raw_m, cor_m))
        assert raw_out == paper["raw_violation_frames"] > 10 and cor_out == 0, (name, raw_out, cor_out)
        assert np.abs(cor_m - raw_m).max() > 0.05
    # the video, staged in the folder with the rest, is put beside it once the folder is in place
    assert (tmp_path / "demo.mp4").stat().st_size > 0 and not (tmp_path / "demo" / ".demo_video.mp4").exists()


def test_simulate_writes_vertices_meshes_and_preview(tmp_path):
    import numpy as np
    import trimesh

    out = tmp_path / "sim"
    r = run("simulate", str(MOCAP / "bandai_bow_normal_001.bvh"), "-o", str(out), "--max-frames", "12",
            "--mesh-frames", "0,11")
    assert r.returncode == 0, r.stderr
    data = np.load(out / "vertices.npz", allow_pickle=False)
    assert data["positions_m"].shape[0] == 12 and data["positions_m"].shape[2] == 3
    assert np.isfinite(data["positions_m"]).all()
    mesh = trimesh.load(out / "frame_00011.obj", process=False, force="mesh")
    assert len(mesh.vertices) == data["positions_m"].shape[1]
    assert {"frame_00011.mtl", "kimono.png", "obi.png"} <= {p.name for p in out.iterdir()}  # textured
    assert (out / "preview.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((out / "summary.json").read_text())["frames"] == 12


def test_simulate_previews_the_frames_asked_for(tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "sim"
    r = run("simulate", str(MOCAP / "bandai_bow_normal_001.bvh"), "-o", str(out), "--max-frames", "6",
            "--preview-frames", "1,3,5")
    assert r.returncode == 0, r.stderr
    assert iio.imread(out / "preview.png").shape[1] == round(3 * 3.2 * 90)  # three columns, one a frame
    assert sorted(p.name for p in out.glob("frame_*.obj")) == ["frame_00000.obj", "frame_00003.obj"]  # the default: first, middle


@pytest.mark.parametrize("flag, value, expect", [("--preview-frames", "1,x", "frame numbers"),
                                                  ("--preview-frames", "9", "outside 0..5"),
                                                  ("--mesh-frames", "0,6", "outside 0..5"),
                                                  ("--mesh-frames", "0,2,0", "--mesh-frames 0,2,0: names frame 0 twice"),
                                                  ("--preview-frames", "2,2", "names frame 2 twice"),
                                                  # '' was "not given": the default meshes written
                                                  ("--mesh-frames", "", "--mesh-frames: must be frame numbers"),
                                                  ("--max-frames", "0", "at least 1")])
def test_simulate_bad_frame_list_one_line_and_nothing_written(tmp_path, flag, value, expect):
    out = tmp_path / "sim"
    frames = ["--max-frames", "6"] if flag != "--max-frames" else []
    r = run("simulate", str(MOCAP / "bandai_bow_normal_001.bvh"), "-o", str(out), *frames, flag, value)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and expect in r.stderr, r.stderr
    assert not out.exists()


def test_simulate_tall_character_refused_then_tailored(tmp_path):
    # The Character Creator rig is 1.9 m tall: the komon as cut is refused in
    # one line; --tailor cuts it to the body and the clip is dressed.
    clip = str(MOCAP / "cmu_05_03_side_arabesque_cc.bvh")
    out = tmp_path / "sim"
    r = run("simulate", clip, "-o", str(out), "--max-frames", "4")
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0
    assert "too small for the body" in r.stderr and "--tailor" in r.stderr and not out.exists()
    # dressed on body L with a garment no profile ships for: the profile's note came first, two lines
    r = run("simulate", clip, "-o", str(out), "--max-frames", "4", "--garment", "furisode", "--body", "L")
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "too small for the body" in r.stderr, r.stderr
    r = run("simulate", clip, "-o", str(out), "--max-frames", "4", "--tailor")
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "summary.json").read_text())["garment"].startswith("komon (tailored x1.2")


def test_simulate_bad_garment_one_line_no_output(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[garment]\nname = "x"\n[measures]\nmitake_cm = 160\n[fabric]\n', encoding="utf-8")
    out = tmp_path / "sim"
    r = run("simulate", str(MOCAP / "bandai_bow_normal_001.bvh"), "-o", str(out), "--garment", str(bad))
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "ushiro_haba_cm: missing" in r.stderr
    assert not out.exists()


def test_acquire_writes_a_profile_the_corrector_takes_and_its_report(tmp_path):
    out = tmp_path / "komon.json"
    r = run("acquire", "--coarse", "--step-deg", "90", "--bisection-steps", "3", "--no-limit-pictures", "-o", out)
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())["provisional"] is False
    assert (tmp_path / "komon_report" / "regions.png").read_bytes()[:4] == b"\x89PNG"
    r = run("correct", MOCAP / "bandai_bow_normal_001.bvh", "-o", tmp_path / "c.bvh", "--profile", out,
            "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    # named as the shipped default is (komon-M), and told apart from it by its file
    assert f"(komon-M from {out})" in r.stdout
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["profile"] == "komon-M" and rep["profile_source"] == str(out)


@pytest.mark.slow  # over 10 s
def test_acquire_again_leaves_no_picture_of_the_run_before(tmp_path):
    """Run again with --no-limit-pictures, the first run's limits.png stood in the report beside the
    new regions, another profile's limits (a walkthrough); and --workers over the cores was
    lowered to them, said only as the summary's worker count."""
    for report in (None, tmp_path / "rep"):
        where = ["--report", report] if report else []
        pics = report or tmp_path / "p_report"
        r = run("acquire", "--coarse", "--step-deg", "90", "--bisection-steps", "2", "-o", tmp_path / "p.json",
                "--workers", "64", *where)
        assert r.returncode == 0, r.stderr
        assert r.stderr.startswith("kitsuke: note: --workers 64: this machine has ") and r.stderr.count("\n") == 1
        assert sorted(p.name for p in pics.iterdir()) == ["limits.png", "reach.png", "regions.png"]
        r = run("acquire", "--coarse", "--step-deg", "90", "--bisection-steps", "2", "-o", tmp_path / "p.json",
                "--no-limit-pictures", *where)
        assert r.returncode == 0 and r.stderr == "", r.stderr
        assert sorted(p.name for p in pics.iterdir()) == ["reach.png", "regions.png"]


def test_acquire_checks_every_file_it_will_write_before_the_sweeps(tmp_path):
    """A picture's place taken by a folder is refused at once, not after minutes of sweeps."""
    (tmp_path / "p_report" / "reach.png").mkdir(parents=True)
    r = run("acquire", "--garment", "komon", "-o", tmp_path / "p.json", "--coarse", "--step-deg", "90")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "reach.png" in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["p_report", "reach.png"]


def test_acquire_empty_catalogue_one_line(tmp_path):
    r = run("acquire", "--catalog", tmp_path, "-o", tmp_path / "out")
    assert r.returncode == 2 and "no garment *.toml files" in r.stderr
    assert not (tmp_path / "out").exists()
    r = run("acquire", "--catalog", tmp_path / "nope", "-o", tmp_path / "out")
    assert r.returncode == 2 and f"{tmp_path / 'nope'}: no such catalogue folder" in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()
    (tmp_path / "komon.toml").write_text("a garment file, given where its folder goes")
    r = run("acquire", "--catalog", tmp_path / "komon.toml", "-o", tmp_path / "out")  # said "no such ... folder"
    assert r.returncode == 2 and "komon.toml: is a file, not a catalogue folder" in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def _catalogue(folder, **garments):
    """``folder`` with one TOML per name: the komon preset with ``[measures]`` and name replaced."""
    from importlib import resources

    folder.mkdir()
    base = resources.files("kitsuke.cloth").joinpath("data/komon.toml").read_text("utf-8")
    for file_name, (name, measures) in garments.items():
        text = base.replace('name = "komon"', f'name = "{name}"')
        for key, value in measures.items():
            text = re.sub(rf"^{key} = \S+", f"{key} = {value}", text, flags=re.MULTILINE)
        (folder / f"{file_name}.toml").write_text(text, encoding="utf-8")
    return folder


@pytest.mark.parametrize("garments, expect", [
    ({"a": ("komon", {}), "b": ("small", {"ushiro_haba_cm": 22, "mae_haba_cm": 16, "okumi_haba_cm": 10})},
     "b.toml: garment too small for the body: hem width 96 cm < 121 cm needed to wrap hips of 92 cm on body M"),
    ({"a": ("komon", {}), "b": ("komon", {"mitake_cm": 170})},
     "b.toml: its profile would be komon-M, as "),
])
def test_acquire_catalogue_refused_before_any_sweep(tmp_path, garments, expect):
    """A garment too small for the body, or two garments of one name (one profile overwriting
    the other), are one line before the first sweep, whichever garment it is."""
    cat = _catalogue(tmp_path / "cat", **garments)
    r = run("acquire", "--catalog", cat, "-o", tmp_path / "out", "--coarse", "--step-deg", "90")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and expect in r.stderr, r.stderr
    assert "--tailor" not in r.stderr  # acquire has no --tailor
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_acquire_stops_at_ctrl_c_with_its_workers(tmp_path):
    """Ctrl-C to the terminal's process group: the pool's workers leave it to the parent, which
    ends them and exits 130 in seconds, writing nothing (the pool had waited for every sweep)."""
    import os
    import signal
    import time

    cat = _catalogue(tmp_path / "cat", a=("komon", {}), b=("komon-long", {"mitake_cm": 170}))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "kitsuke", "acquire", "--catalog", str(cat), "-o", str(out),
                             "--workers", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        time.sleep(12)  # the pool is sweeping: a whole run takes minutes
        assert proc.poll() is None, proc.communicate()
        os.killpg(proc.pid, signal.SIGINT)
        t0 = time.perf_counter()
        _, err = proc.communicate(timeout=60)
        waited_s = time.perf_counter() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130 and waited_s < 20, (proc.returncode, waited_s, err)
    assert "interrupted" in err and "Traceback" not in err, err
    assert not out.exists()
    time.sleep(0.5)
    with pytest.raises(ProcessLookupError):  # no worker left behind in the group
        os.killpg(proc.pid, 0)


@pytest.mark.slow  # over 10 s
def test_render_writes_an_mp4_with_one_frame_per_30fps_frame(tmp_path):
    from kitsuke.sink.video import probe_video

    out = tmp_path / "bow.mp4"
    r = run("render", MOCAP / "bandai_bow_normal_001.bvh", "-o", out, "--compare", "--size", "160x200",
            "--view", "front,side", "--debug", "--skeleton")
    assert r.returncode == 0, r.stderr
    info = probe_video(out)
    assert (info.n_frames, info.width_px, info.height_px) == (138, 320, 400)
    assert info.fps == pytest.approx(30.0)
    assert "leg point outside the kimono" in r.stdout


def test_render_max_frames_renders_the_first_frames_at_30fps(tmp_path):
    # The CMU walk is 120 fps: 12 frames at 30 fps are its first 45 source frames, both variants.
    from kitsuke.sink.video import probe_video

    out = tmp_path / "walk.mp4"
    r = run("render", MOCAP / "cmu_02_01_walk.bvh", "-o", out, "--compare", "--size", "96x128", "--max-frames", "12")
    assert r.returncode == 0, r.stderr
    assert probe_video(out).n_frames == 12
    r = run("render", MOCAP / "cmu_02_01_walk.bvh", "-o", tmp_path / "no.mp4", "--max-frames", "0")
    assert r.returncode == 2 and "--max-frames 0" in r.stderr and not (tmp_path / "no.mp4").exists()


def test_render_cuts_the_cloth_to_the_whole_clip_as_simulate_does(tmp_path):
    """The jete's first 60 frames, a third of them bent far over: cut to those alone, the garment
    was refused as too small ("the obi's top ... within 5 cm of the shoulders"), --tailor too,
    where simulate --max-frames 60 dressed them."""
    from kitsuke.sink.video import probe_video

    out = tmp_path / "jete.mp4"
    r = run("render", MOCAP / "cmu_05_06_dance_jete.bvh", "-o", out, "--size", "96x128", "--max-frames", "60")
    assert r.returncode == 0, r.stderr
    assert probe_video(out).n_frames == 60


def test_render_bad_size_one_line(tmp_path):
    out = tmp_path / "x.mp4"
    r = run("render", MOCAP / "bandai_bow_normal_001.bvh", "-o", out, "--size", "161x200")
    assert r.returncode == 2 and "even" in r.stderr and r.stderr.count("\n") == 1
    assert not out.exists()


def test_render_bad_view_one_line(tmp_path):
    out = tmp_path / "x.mp4"
    r = run("render", MOCAP / "bandai_bow_normal_001.bvh", "-o", out, "--view", "front,top")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "--view front,top" in r.stderr and "'top' is not a view" in r.stderr
    assert not out.exists()
    r = run("render", MOCAP / "bandai_bow_normal_001.bvh", "-o", out, "--view", "front,front")
    assert r.returncode == 2 and r.stderr.strip() == "kitsuke: --view front,front: names a view twice", r.stderr
    assert not out.exists()


@pytest.mark.parametrize("command, flag", [("correct", "-o"), ("correct", "--report"), ("compare", "--report"),
                                           ("render", "-o"), ("simulate", "-o")])
def test_an_output_that_cannot_be_written_is_refused_before_any_work(tmp_path, command, flag):
    """A device, a folder for a file, a file in the way: one line naming it, exit 2, nothing written."""
    (tmp_path / "a_file").write_text("mine")
    folder = command == "simulate" and flag == "-o"
    bad = [tmp_path / "a_file" / "x"] + ([tmp_path / "a_file"] if folder else ["/dev/null", tmp_path])
    for target in bad:
        args = [command, KICK] + (["-o", tmp_path / "ok.bvh"] if command == "correct" and flag != "-o" else [])
        r = run(*args, flag, target)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and str(target) in r.stderr, (target, r.stderr)
        assert "Traceback" not in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
    assert (tmp_path / "a_file").read_text() == "mine"


def test_simulate_that_fails_at_its_last_file_leaves_none_of_its_files(tmp_path):
    out = tmp_path / "sim"
    (out / "preview.png").mkdir(parents=True)  # the preview cannot be written where a folder stands
    r = run("simulate", MOCAP / "bandai_bow_normal_001.bvh", "-o", out, "--max-frames", "3")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "preview.png" in r.stderr, r.stderr
    assert [p.name for p in out.iterdir()] == ["preview.png"] and [p.name for p in tmp_path.iterdir()] == ["sim"]


def test_sigterm_removes_the_half_written_video(tmp_path):
    import signal
    import time

    out = tmp_path / "walk.mp4"
    proc = subprocess.Popen([sys.executable, "-m", "kitsuke", "render", str(MOCAP / "bandai_walk_feminine_001.bvh"),
                             "-o", str(out), "--size", "160x200"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".walk.mp4.*.part")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "render ended before its video was begun"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM and b"Traceback" not in err, (proc.returncode, err.decode()[-3000:])
    assert err.decode().endswith("kitsuke: terminated; nothing half-written was kept\n"), err
    assert list(tmp_path.iterdir()) == []


def test_correct_refuses_a_hip_it_could_not_write_before_correcting(tmp_path):
    text = GOOD.replace("OFFSET 9 -5 0\n    CHANNELS 3 Zrotation Xrotation Yrotation",
                        "OFFSET 9 -5 0\n    CHANNELS 2 Zrotation Xrotation", 1)
    src = _write(tmp_path, "hip.bvh", text + "0 92 0 0 0 0 " + "0 0 0 " * 5 + "0 0\n" + "0 92 0 0 0 0 " + "0 0 0 " * 5 + "0 0\n")
    r = run("correct", src, "-o", tmp_path / "out.bvh")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert f"{src}: joint LeftUpLeg: has 2 rotation channels" in r.stderr
    assert not (tmp_path / "out.bvh").exists()


@pytest.mark.parametrize("args, expect", [
    (("--step-deg", "7"), "--step-deg 7: must divide 180"),
    (("--step-deg", "0"), "--step-deg 0: must divide 180"),
    (("--step-deg", "180"), "--step-deg 180: must divide 180° into 2 or more steps"),  # one direction: no E(θ)
    (("--bisection-steps", "0"), "--bisection-steps 0: must be 1 to 30"),
    (("--bisection-steps", "31"), "--bisection-steps 31: must be 1 to 30"),
    (("--body", "S,L"), "2 profiles go into a folder; give a folder name"),
    (("--body", ",,"), "names no body"),
    (("--body", "M,XL"), "--body XL: unknown body preset"),
    (("--scheduler", "bogus"), "--scheduler bogus: must be a Dask address"),
    (("--workers", "0"), "--workers 0: must be at least 1"),
    (("--body", "M,M"), "--body M,M: names a body twice"),
    (("--catalog", "."), "--garment komon: not with --catalog"),  # it was left unused, silently
])
def test_acquire_bad_argument_is_one_line_before_the_sweep(tmp_path, args, expect):
    out = tmp_path / "p.json"
    r = run("acquire", "--garment", "komon", "-o", out, *args)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and expect in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_acquire_names_a_profile_that_is_not_json(tmp_path):
    r = run("acquire", "--garment", "komon", "-o", tmp_path / "p.txt")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "p.txt: a profile is written as .json; name it so" in r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, expect", [
    (("render", KICK, "-o", "OUT/x.mp4", "--size", "8192x64"), "at most 4096 pixels a side"),
    (("render", KICK, "-o", "OUT/x.mp4", "--size", "10x10"), "--size 10x10: at least 64 pixels a side"),
    (("render", KICK, "-o", "OUT/x.mp4", "--size", "640x10"), "--size 640x10: at least 64 pixels a side"),
    # each panel within the renderer's 4096, the tiled frame past H.264's largest: libx264 wrote it, exit 0
    (("render", KICK, "-o", "OUT/x.mp4", "--size", "4096x4096", "--compare", "--view", "front,side"),
     "video size 8192x8192 is past H.264's largest frame"),
    (("render", KICK, "-o", "OUT/x.mp4", "--compare", "--method", "none"), "--compare --method none: nothing to"),
    (("live", "--max-frames", "0"), "--max-frames 0: must be at least 1"),
    (("inspect", KICK, "--map", "OUT/map.json"), 'a joint map must be a non-empty JSON object'),
    (("inspect", KICK, "--map", ""), "--map: no role=JointName pairs in ''"),
    (("correct", KICK, "-o", "OUT/c.bvh", "--map", ",,,"), "--map: no role=JointName pairs in ',,,'"),
    # a file that is not there was read as pairs: "expected role=JointName, got '.../none.json'"
    (("inspect", KICK, "--map", "OUT/none.json"), "none.json: no such file, and not role=JointName pairs"),
    (("inspect", KICK, "--map", "OUT/five.json"), "five.json: 'hip_l' maps to 5, not a joint's name (a string)"),
    (("inspect", KICK, "--map", "OUT"), "a folder, not a joint map file, and not role=JointName pairs"),
    (("correct", KICK, "-o", "OUT/c.txt"), "c.txt: this output is written as .bvh; name it so"),
    (("correct", KICK, "-o", "OUT/c.bvh", "--report", "OUT/r.csv"), "r.csv: this output is written as .json"),
    (("render", KICK, "-o", "OUT/x.avi"), "x.avi: this output is written as .mp4; name it so"),
    (("image", KICK, "-o", "OUT/x.gif"), "x.gif: this output is written as .png or .jpg or .jpeg"),
])
def test_bad_arguments_elsewhere_are_one_line(tmp_path, args, expect):
    (tmp_path / "map.json").write_text('["hip_l"]')
    (tmp_path / "five.json").write_text('{"hip_l": 5}')  # not empty: its value is what is wrong
    r = run(*[str(a).replace("OUT", str(tmp_path)) for a in args])
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and expect in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["five.json", "map.json"]


@pytest.mark.slow  # over 10 s
def test_demo_names_a_photo_it_cannot_dress_and_goes_on(tmp_path):
    import imageio.v3 as iio

    from tests.paths import IMAGES

    photos = tmp_path / "photos"
    photos.mkdir()
    shutil.copy(IMAGES / "basketball1.png", photos)
    iio.imwrite(photos / "empty_room.png", np.full((240, 320, 3), 128, np.uint8))
    r = run("demo", "-o", tmp_path / "d", "--no-video", "--photos", photos)
    assert r.returncode == 0, r.stderr
    assert f"kitsuke demo: photo not dressed: {photos / 'empty_room.png'}: no person found" in r.stderr
    rep = json.loads((tmp_path / "d" / "report.json").read_text())
    assert rep["tryon"]["empty_room.png"] == {"not_dressed": "no person found in the image"}
    assert set(rep["tryon"]["basketball1.png"]["uncorrected_leg_outside_m"]) == {"left", "right"}
    assert set(rep["tryon"]["basketball1.png"]["leg_outside_m"]) == {"left", "right"} and (tmp_path / "d" / "tryon" / "basketball1.png").exists()
    assert "1 of 2 photos dressed in" in r.stdout
    (tmp_path / "d" / "mine.txt").write_text("the user's")
    (tmp_path / "d" / ".demo_video.mp4").write_bytes(b"a video a killed run left staged")
    r = run("demo", "-o", tmp_path / "d", "--no-video")  # again, without photos: none of the first run's left
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "d" / "tryon").exists() and (tmp_path / "d" / "mine.txt").exists()
    assert not (tmp_path / "d" / ".demo_video.mp4").exists()
    (photos / "basketball1.png").unlink()  # none dressed: the line named a tryon/ folder never made
    r = run("demo", "-o", tmp_path / "d", "--no-video", "--photos", photos)
    assert r.returncode == 0 and "none of its 1 photos dressed (why: report.json, tryon)" in r.stdout, r.stdout
    assert "/tryon/" not in r.stdout and not (tmp_path / "d" / "tryon").exists()


def test_demo_refuses_photos_from_inside_its_own_folder(tmp_path):
    """The demo replaces its earlier run's tryon/*.png: photos taken from there would be lost."""
    photos = tmp_path / "d" / "tryon"
    photos.mkdir(parents=True)
    (photos / "empty_room.png").write_bytes(b"kept")
    r = run("demo", "-o", tmp_path / "d", "--no-video", "--photos", photos)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "is inside the demo's folder" in r.stderr, r.stderr
    assert (photos / "empty_room.png").read_bytes() == b"kept"


def test_demo_refuses_a_bad_garment_even_without_video(tmp_path):
    r = run("demo", "-o", tmp_path / "d", "--no-video", "--garment", "nope")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "nope: no such garment" in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_demo_refuses_a_folder_with_no_photos_before_any_work(tmp_path):
    (tmp_path / "photos").mkdir()
    (tmp_path / "photos" / "notes.txt").write_text("no pictures here")
    r = run("demo", "-o", tmp_path / "d", "--no-video", "--photos", tmp_path / "photos")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "no photos (.png, .jpg, .jpeg) in this folder" in r.stderr and not (tmp_path / "d").exists()
    r = run("demo", "-o", tmp_path / "d", "--no-video", "--photos", tmp_path / "photos" / "notes.txt")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr  # it said "no such folder of photos"
    assert "notes.txt: is a file, not a folder of photos (--photos takes a folder)" in r.stderr
    r = run("demo", "-o", tmp_path / "d", "--no-video", "--photos", tmp_path / "none")
    assert r.returncode == 2 and "none: no such folder of photos" in r.stderr and not (tmp_path / "d").exists()


@pytest.mark.parametrize("out", [".", "..", "x.mp4"])  # x.mp4: the folder and its video one path
def test_demo_needs_a_folder_name_for_its_video_beside_it(tmp_path, out):
    r = run("demo", "-o", out, cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "give the demo a folder name" in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_an_output_that_is_the_input_is_refused_and_the_input_kept(tmp_path):
    src = tmp_path / "walk.bvh"
    shutil.copy(MOCAP / "cmu_02_01_walk.bvh", src)
    before = src.read_bytes()
    for args in (("-o", src), ("-o", tmp_path / "out.bvh", "--report", tmp_path / "." / "walk.bvh")):
        r = run("correct", src, *args)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "is the input itself" in r.stderr, r.stderr
    assert src.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["walk.bvh"]


@pytest.mark.parametrize("argv, said", [
    # acquire's -o was checked apart from --report: the sweep ran, then the report's folder stood
    # where the profile was to go
    (("acquire", "--coarse", "-o", "{d}/p.json", "--report", "{d}/p.json"), "is given as both -o and --report"),
    (("acquire", "--coarse", "-o", "{d}/p.json", "--report", "{d}/p.json/sub"), "are one inside the other"),
    # another file the command reads, written over with exit 0
    (("correct", "IN", "-o", "{d}/o.bvh", "--profile", "{d}/prof.json", "--report", "{d}/prof.json"),
     "is the file given as --profile"),
    (("compare", "IN", "--map", "{d}/map.json", "--report", "{d}/map.json"), "is the file given as --map"),
    (("image", "PHOTO", "-o", "{d}/pat.png", "--pattern", "{d}/pat.png"), "is the file given as --pattern"),
    (("image", "PHOTO", "-o", "{d}/g.png", "--garment", "{d}/g.png"), "is the file given as --garment"),
    # a file's name ending in / was written as the file all the same
    (("correct", "IN", "-o", "{d}/out.bvh/"), "ends in '/', but -o is a file"),
    (("acquire", "--coarse", "-o", "{d}/p.json/"), "ends in '/', but -o is a file"),
])
def test_outputs_over_another_input_or_each_other_are_refused_before_any_work(tmp_path, argv, said):
    from kitsuke.cli import build_parser, check_outputs
    from kitsuke.errors import KitsukeInputError
    from tests.paths import IMAGES

    for name in ("prof.json", "map.json", "pat.png", "g.png"):
        (tmp_path / name).write_text("mine")
    where = {"IN": str(MOCAP / "bandai_bow_normal_001.bvh"), "PHOTO": str(IMAGES / "basketball1.png")}
    args = build_parser().parse_args([where.get(a, a.format(d=tmp_path)) for a in argv])
    with pytest.raises(KitsukeInputError, match=re.escape(said)):
        check_outputs(args)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.png", "map.json", "pat.png", "prof.json"]
    assert all((tmp_path / n).read_text() == "mine" for n in ("prof.json", "map.json", "pat.png", "g.png"))


def test_a_folder_output_never_writes_over_an_input_in_it(tmp_path):
    """simulate's kimono.png (its texture) replaced the garment's own pattern image in the output
    folder, and a --profile named like a file of the run was written over, exit 0: refused,
    simulate before the run, correct's --plot at the end, nothing of either run written."""
    import imageio.v3 as iio

    d = tmp_path / "d"
    d.mkdir()
    toml = (Path(kitsuke.__file__).parent / "cloth" / "data" / "komon.toml").read_text()
    (d / "g.toml").write_text(toml.replace('pattern = "asanoha"', 'pattern = "kimono.png"'))
    iio.imwrite(d / "kimono.png", np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8))
    shutil.copy(Path(kitsuke.__file__).parent / "correction" / "data" / "komon-M.json", d / "floor.png")
    before = {p.name: p.read_bytes() for p in d.iterdir()}
    bow = MOCAP / "bandai_bow_normal_001.bvh"
    r = run("simulate", bow, "-o", d, "--garment", d / "g.toml", "--max-frames", 5)
    assert r.returncode == 2 and r.stderr == (f"kitsuke: {d / 'kimono.png'}: is the file given as the garment's "
                                              "pattern, which this run would write over; give the output folder "
                                              "another place\n"), r.stderr
    r = run("correct", bow, "-o", tmp_path / "c.bvh", "--plot", d, "--profile", d / "floor.png")
    assert r.returncode == 2 and "floor.png: is the file given as --profile" in r.stderr, r.stderr
    assert {p.name: p.read_bytes() for p in d.iterdir()} == before and not (tmp_path / "c.bvh").exists()


def test_a_preset_named_like_a_file_or_a_long_map_is_no_file_input(tmp_path, monkeypatch):
    """``--garment komon`` reads the preset even beside a file called komon, which the output
    may then replace; a --map of role=Joint pairs over 255 characters raised "File name too
    long" where it was looked for as a file."""
    from kitsuke.cli import build_parser, check_outputs

    monkeypatch.chdir(tmp_path)
    (tmp_path / "komon").write_text("an earlier run's output")
    check_outputs(build_parser().parse_args(["acquire", "--garment", "komon", "-o", "komon"]))
    pairs = ", ".join(f"{r}_{s} = CC_Base_{s.upper()}_{j}_with_a_long_name"
                      for r, j in (("hip", "Thigh"), ("knee", "Calf"), ("ankle", "Foot"), ("toe", "ToeBase"))
                      for s in "lr")
    assert len(pairs) > 255
    check_outputs(build_parser().parse_args(["compare", str(MOCAP / "bandai_bow_normal_001.bvh"), "--map", pairs,
                                             "--report", "r.json"]))


def test_version_and_every_option_has_help():
    """``kitsuke --version`` names the package's version; no option of any command is left unexplained."""
    import argparse

    import kitsuke
    from kitsuke.cli import build_parser

    r = run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"kitsuke {kitsuke.__version__}"
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    bare = [f"{name} {'/'.join(a.option_strings) or a.dest}"
            for name, sp in sub.choices.items() for a in sp._actions
            if not isinstance(a, argparse._HelpAction) and not a.help]
    assert bare == []


def test_correct_says_when_it_raised_the_clip_above_the_floor(tmp_path):
    import re

    from kitsuke.source.bvh import read_bvh

    src = MOCAP / "cmu_135_04_front_kick_daz.bvh"
    r = run("correct", src, "-o", tmp_path / "k.bvh")
    assert r.returncode == 0, r.stderr
    said = re.search(r"raised on (\d+) frames, by up to ([0-9.]+) cm", r.stdout)
    assert said, r.stdout
    # what it says is what the written root carries: its height above the raw root's, frame by frame
    lift_m = (read_bvh(tmp_path / "k.bvh").motion.local_translations_m[:, 0, 1]
              - read_bvh(src).motion.local_translations_m[:, 0, 1])
    assert lift_m.min() > -1e-6 and int(said.group(1)) == int((lift_m > 1e-6).sum()) > 100
    assert float(said.group(2)) == pytest.approx(100 * lift_m.max(), abs=0.051)
    r = run("correct", MOCAP / "bandai_bow_normal_001.bvh", "-o", tmp_path / "b.bvh")
    assert r.returncode == 0 and "raised" not in r.stdout


@pytest.mark.parametrize("signal_exc, code", [(KeyboardInterrupt(), 130), (SystemExit(143), 143)])
def test_a_signal_raised_inside_compiled_code_exits_as_the_signal(monkeypatch, capsys, signal_exc, code):
    """Ctrl-C (or SIGTERM) landing inside a numba call reaches Python as a SystemError whose
    cause is the signal's exception: it exits 130 (143) with one line, not a traceback."""
    from kitsuke import cli

    def interrupted(args):
        try:
            raise signal_exc
        except BaseException as exc:
            raise SystemError("CPUDispatcher(<function outside_skirt>) returned a result with an exception set") from exc

    monkeypatch.setattr(cli, "cmd_inspect", interrupted)
    assert cli.main(["inspect", str(KICK)]) == code
    err = capsys.readouterr().err
    said = "interrupted" if code == 130 else "terminated"
    assert err == f"kitsuke: {said}; nothing half-written was kept\n"


@pytest.mark.slow  # over 10 s
def test_simulate_notes_a_profile_of_another_garment_and_records_its_inputs(tmp_path):
    """A furisode's run on body L, for which no profile ships, corrects with komon M: said in one
    note on stderr; summary.json names the garment file, its hash, body, profile, version and
    date. On body M it corrects with the shipped furisode-M (it took komon M, and said so)."""
    out = tmp_path / "sim"
    bow = MOCAP / "bandai_bow_normal_001.bvh"
    r = run("simulate", bow, "-o", out, "--max-frames", "3", "--garment", "furisode", "--body", "L", "--mesh-frames", "0")
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("kitsuke: note: the correction keeps to profile komon-M, acquired for komon on body M; "
                          "this run dresses furisode on body L") == 1, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert {k: summary[k] for k in ("garment", "garment_source", "body", "profile", "tailored", "waist_up")} == {
        "garment": "furisode", "garment_source": "furisode (preset)", "body": "L", "profile": "komon-M", "tailored": False,
        "waist_up": "pelvis joint Hips"}  # the skirt hangs from the clip's own pelvis
    r = run("simulate", bow, "-o", tmp_path / "simM", "--max-frames", "3", "--garment", "furisode", "--mesh-frames", "0")
    assert r.returncode == 0 and "note:" not in r.stderr, r.stderr
    assert json.loads((tmp_path / "simM" / "summary.json").read_text())["profile"] == "furisode-M"
    assert len(summary["garment_sha256"]) == 64 and summary["kitsuke_version"] and summary["date"].startswith("20")
    r = run("simulate", bow, "-o", tmp_path / "sim2", "--max-frames", "3", "--mesh-frames", "0")
    assert r.returncode == 0 and "note:" not in r.stderr, r.stderr
    copy = _catalogue(tmp_path / "own", komon=("komon", {}))/ "komon.toml"  # the same cut, a new look
    copy.write_text(copy.read_text(encoding="utf-8").replace('pattern = "asanoha"', 'pattern = "seigaiha"'), encoding="utf-8")
    r = run("simulate", bow, "-o", tmp_path / "sim3", "--max-frames", "3", "--mesh-format", "ply", "--garment", copy)
    assert r.returncode == 0 and "note:" not in r.stderr, r.stderr
    assert json.loads((tmp_path / "sim3" / "summary.json").read_text())["garment_source"] == str(copy)


def test_correct_says_when_it_turned_feet_toe_up_and_the_file_carries_it(tmp_path):
    """The leg-above-hip clip's pointed right foot, swung in with its shank, goes toe into the
    floor: ``correct`` turns it toe up, says on how many frames, and the written ankles carry it."""
    from kitsuke.core.lower_body import TOE, lower_body_from_motion
    from kitsuke.correction.foot_turn import toe_floor_m
    from kitsuke.source.bvh import read_bvh

    src = MOCAP / "cmu_05_05_leg_above_hip_cc.bvh"
    r = run("correct", src, "-o", tmp_path / "t.bvh")
    assert r.returncode == 0, r.stderr
    said = re.search(r"feet turned toe up on (\d+) frames, by up to (\d+)°", r.stdout)
    assert said and int(said.group(1)) > 100, r.stdout
    raw, back = read_bvh(src), read_bvh(tmp_path / "t.bvh")
    from kitsuke.correction.apply import floor_fix_for
    from kitsuke.correction.paper import PaperCorrector
    from kitsuke.correction.profile import load_profile

    fix = floor_fix_for(raw.motion, raw.mapping, PaperCorrector(load_profile()).correct(
        lower_body_from_motion(raw.motion, raw.mapping)))
    assert int(said.group(1)) == fix.turned.any(axis=1).sum() < fix.turned.sum()  # frames, not feet: both on some
    assert int(said.group(2)) == round(fix.largest_turn_deg)
    toes = [TOE["l"], TOE["r"]]
    lower = lower_body_from_motion(raw.motion, raw.mapping)
    floor_m = toe_floor_m(lower.positions_m, lower.present, lower.frame_time_s)
    got = lower_body_from_motion(back.motion, back.mapping).positions_m[:, toes, 1].min(axis=1)
    assert np.all(got >= floor_m - 1e-6)


@pytest.mark.parametrize("argv, expect", [
    (["correct", KICK, "-o", "never.bvh", "--method", "foo"], "kitsuke correct: argument --method: invalid choice: 'foo'"),
    (["simulate", KICK, "-o", "never", "--body", "XL"], "kitsuke simulate: argument --body: invalid choice: 'XL'"),
    (["render", KICK, "-o", "never.mp4", "--max-frames", "1.5"], "kitsuke render: argument --max-frames: invalid int"),
    (["correct"], "kitsuke correct: the following arguments are required: input"),
    (["correct", KICK, "-o", "never.bvh", "--bogus"], "kitsuke correct: unrecognized arguments: --bogus"),
    ([], "kitsuke: the following arguments are required: command"),
])
def test_a_bad_option_is_one_line_naming_the_command_and_option(argv, expect, tmp_path):
    """argparse's own errors (a choice, a type, a missing argument) came after its usage block."""
    r = run(*argv, cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and r.stderr.startswith(expect), r.stderr
    assert "--help)" in r.stderr and list(tmp_path.iterdir()) == []


def test_a_garment_cut_otherwise_under_a_presets_name_is_noted(capsys):
    """komon.toml copied with a narrower 前幅 and its name kept: corrected with komon-M, unsaid."""
    from dataclasses import replace

    from kitsuke.cli import _note_profile_garment
    from kitsuke.cloth.garment import load_garment
    from kitsuke.correction.profile import load_profile

    komon = load_garment("komon")
    _note_profile_garment(load_profile("komon-M"), replace(komon, pattern="seigaiha"), "M")
    assert capsys.readouterr().err == ""  # another look is the same cut
    _note_profile_garment(load_profile("komon-M"), replace(komon, mae_haba_m=0.17), "M")
    assert "this run dresses komon, cut otherwise, on body M" in capsys.readouterr().err


def test_a_garment_file_edited_after_its_profile_was_acquired_is_noted(tmp_path, capsys):
    """A profile acquired on mine.toml, then mine.toml's 前幅 narrowed: the note read the edited
    file as the one acquired on, found the same cut, and said nothing."""
    import hashlib
    from importlib import resources

    from kitsuke.cli import _note_profile_garment
    from kitsuke.cloth.garment import load_garment
    from kitsuke.correction.profile import load_profile

    mine = tmp_path / "mine.toml"
    text = resources.files("kitsuke.cloth").joinpath("data", "komon.toml").read_text(encoding="utf-8")
    mine.write_text(text.replace('name = "komon"', 'name = "mine"'), encoding="utf-8")
    doc = json.loads(resources.files("kitsuke.correction").joinpath("data", "komon-M.json").read_text())
    doc["provenance"]["garment"] = {"name": "mine", "source": str(mine),
                                    "sha256": hashlib.sha256(mine.read_bytes()).hexdigest()}
    (tmp_path / "mine-M.json").write_text(json.dumps(doc))
    profile = load_profile(tmp_path / "mine-M.json")
    _note_profile_garment(profile, load_garment(mine), "M")
    assert capsys.readouterr().err == ""
    mine.write_text(mine.read_text(encoding="utf-8").replace("mae_haba_cm = 24", "mae_haba_cm = 20"), encoding="utf-8")
    _note_profile_garment(profile, load_garment(mine), "M")
    assert "this run dresses mine from its file changed since, on body M" in capsys.readouterr().err


def test_a_profile_acquired_on_the_coarse_mesh_is_noted(tmp_path):
    """A --coarse profile's E is 27-38 cm where the full mesh's is 22-26, and nothing said so."""
    from importlib import resources

    doc = json.loads(resources.files("kitsuke.correction").joinpath("data", "komon-M.json").read_text())
    doc["provenance"]["sweep"]["mesh"] = {"skirt_rows": 16, "skirt_cols": 36}
    coarse = tmp_path / "coarse.json"
    coarse.write_text(json.dumps(doc))
    bow = MOCAP / "bandai_bow_normal_001.bvh"
    r = run("correct", bow, "-o", tmp_path / "a.bvh", "--profile", coarse)
    assert r.returncode == 0 and "acquired on another mesh than the default (skirt_rows 16, skirt_cols 36" in r.stderr
    r = run("correct", bow, "-o", tmp_path / "b.bvh", "--profile", "komon-M")
    assert r.returncode == 0 and "note" not in r.stderr, r.stderr
    doc["provenance"]["sweep"]["mesh"] = "16 x 36"  # provenance is free-form: read as a table, a traceback
    coarse.write_text(json.dumps(doc))
    r = run("correct", bow, "-o", tmp_path / "c.bvh", "--profile", coarse)
    assert r.returncode == 0 and "acquired on another mesh than the default (16 x 36;" in r.stderr, r.stderr
    assert "coarser than the paper's 5°" not in r.stderr
    # every other direction of E only (10°): METHOD.md asks 5° or finer, and nothing said so
    doc["theta_deg"] = doc["theta_deg"][::2]
    for level in doc["levels"].values():
        level["E_m"] = level["E_m"][::2]
    coarse.write_text(json.dumps(doc))
    r = run("correct", bow, "-o", tmp_path / "d.bvh", "--profile", coarse)
    assert r.returncode == 0 and "gives E every 10°, coarser than the paper's 5°" in r.stderr, r.stderr


def test_the_provisional_profile_is_no_note_about_another_garment(capsys):
    """Its provenance names the garment as a bare string; the note read it as a table and crashed
    ``kitsuke simulate --profile provisional_komon_M``."""
    from kitsuke.cli import _note_profile_garment
    from kitsuke.cloth.garment import load_garment
    from kitsuke.correction.profile import load_profile

    _note_profile_garment(load_profile("provisional_komon_M"), load_garment("komon"), "M")
    _note_profile_garment(load_profile("komon-L"), load_garment("komon"), "M")
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "acquired for komon on body L; this run dresses komon on body M" in err


@pytest.mark.parametrize("suffix", [".png", ".jpg"])
def test_a_full_disk_names_the_output_it_could_not_write(tmp_path, suffix):
    """An encoder's failed write carries no file name: the line read "kitsuke: No space left on
    device", naming nothing. A file-size limit fails the write the same way (EFBIG). Pillow's
    JPEG encoder lost the failed write: a truncated photo renamed into place, "wrote", exit 0."""
    from tests.paths import IMAGES

    out = tmp_path / f"dressed{suffix}"
    code = ("import resource, signal, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
            "resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, resource.getrlimit(resource.RLIMIT_FSIZE)[1])); "
            "from kitsuke.cli import main; sys.exit(main(sys.argv[1:]))")  # the photo dressed: 60-110 kB
    proc = subprocess.run([sys.executable, "-c", code, "image", str(IMAGES / "messi5.jpg"), "-o", str(out)],
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == f"kitsuke: {out}: File too large"
    assert list(tmp_path.iterdir()) == []


def _limited(limit_bytes: int, tmp_path: Path, *args) -> subprocess.CompletedProcess:
    """``kitsuke ARGS`` unable to write a file past ``limit_bytes`` (EFBIG, as a disk that fills).

    The same command runs first without the limit, its outputs in a folder beside ``tmp_path``:
    numba's cache files (240-300 kB) are written by the first run that compiles the kernels,
    and under the limit that write would fail instead of the output's.
    """
    warm = tmp_path.with_name(tmp_path.name + "-warm")
    r = run(*(str(a).replace(str(tmp_path), str(warm)) for a in args))
    assert r.returncode == 0, r.stderr
    code = ("import resource, signal, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
            f"resource.setrlimit(resource.RLIMIT_FSIZE, ({limit_bytes}, resource.getrlimit(resource.RLIMIT_FSIZE)[1])); "
            "from kitsuke.cli import main; sys.exit(main(sys.argv[1:]))")
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True,
                          timeout=300, check=False)


@pytest.mark.parametrize("limit_bytes, fails", [(60_000, "plots/floor.png"), (170_000, "b.bvh")])
def test_correct_writes_its_bvh_report_and_plots_together_or_none(tmp_path, limit_bytes, fails):
    """The bow's pictures are 38-164 kB and its BVH 177 kB. The pictures were written first,
    each complete, and stayed, with the folder made for them, when a later one or the BVH
    could not be written; the line named the BVH and the pictures' folder both."""
    bow = MOCAP / "bandai_bow_normal_001.bvh"
    proc = _limited(limit_bytes, tmp_path, "correct", bow, "-o", tmp_path / "b.bvh", "--report", tmp_path / "r.json",
                    "--plot", tmp_path / "plots")
    assert proc.returncode == 2 and proc.stderr == f"kitsuke: {tmp_path / fails}: File too large\n", proc.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow  # over 10 s
def test_acquire_on_a_full_disk_names_the_file(tmp_path):
    """The line read "kitsuke: No space left on device": the acquisition's outputs are not
    options the command's checks name (-o is a file or a folder)."""
    proc = _limited(20_000, tmp_path, "acquire", "--coarse", "--step-deg", 30, "--bisection-steps", 2, "-o", tmp_path / "p.json")
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == f"kitsuke: {tmp_path / 'p_report' / 'regions.png'}: File too large\n"
    assert list(tmp_path.iterdir()) == []


def test_simulate_on_a_full_disk_says_one_line(tmp_path):
    """numpy's savez left its archive open when a write failed, and zipfile's finaliser then
    wrote on the closed file: seven lines of "Exception ignored ... seek of closed file" after
    kitsuke's."""
    out = tmp_path / "sim"
    proc = _limited(150_000, tmp_path, "simulate", MOCAP / "bandai_bow_normal_001.bvh", "--max-frames", 30, "-o", out)
    assert proc.returncode == 2 and proc.stderr == f"kitsuke: {out / 'vertices.npz'}: File too large\n", proc.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command, outputs", [
    ("correct", ("-o", "x.bvh", "--plot", "x.bvh")),
    ("correct", ("-o", "x.bvh", "--report", "r.json", "--plot", "r.json")),
    ("compare", ("--report", "r.json", "--plot", "r.json")),
    ("correct", ("-o", "x.bvh", "--plot", "./sub/../x.bvh/")),
])
def test_one_path_given_for_two_outputs_is_refused_before_any_work(tmp_path, command, outputs):
    """``--plot`` named as ``-o``: the pictures were written into a folder of that name, then
    the BVH refused (a folder in the way), the pictures left; compare wrote its report, then
    failed on the pictures."""
    proc = run(command, MOCAP / "bandai_bow_normal_001.bvh", *outputs, cwd=tmp_path)
    first, second = outputs[-4], outputs[-2]
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == f"kitsuke: {outputs[-1]}: is given as both {first} and {second}; give each its own name\n"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command, outputs", [
    ("correct", ("-o", "x.bvh", "--plot", "x.bvh/sub")),
    ("compare", ("--report", "r.json", "--plot", "r.json/p")),
])
def test_an_output_inside_a_file_output_is_refused_before_any_work(tmp_path, command, outputs):
    """The pictures were written and moved into ``x.bvh/sub``, then the BVH could not be
    renamed over the folder they made, and they stayed."""
    proc = run(command, MOCAP / "bandai_bow_normal_001.bvh", *outputs, cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == (f"kitsuke: {outputs[-1]}: {outputs[-2]} and {outputs[-4]} are one inside the other; give "
                           "each its own place\n")
    assert list(tmp_path.iterdir()) == []


def test_a_symlink_loop_as_an_output_is_written_over_as_before(tmp_path):
    """Path.resolve raises on a loop in Python 3.11: the same-path check printed a traceback."""
    (tmp_path / "loop.bvh").symlink_to("loop.bvh")
    r = run("correct", MOCAP / "bandai_bow_normal_001.bvh", "-o", "loop.bvh", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "loop.bvh").is_file() and not (tmp_path / "loop.bvh").is_symlink()


def test_plots_of_a_one_frame_clip_say_that_they_show_no_motion(tmp_path):
    """A one-frame clip's plots came out empty (a blank steps.png, a time axis of +-0.04 s) and
    nothing said why."""
    head, motion = (MOCAP / "cmu_02_01_walk.bvh").read_text().split("MOTION", 1)
    lines = motion.strip().splitlines()
    one = tmp_path / "one.bvh"
    one.write_text(head + "MOTION\nFrames: 1\n" + lines[1] + "\n" + lines[2] + "\n")
    r = run("correct", one, "-o", tmp_path / "out.bvh", "--plot", tmp_path / "plots")
    assert r.returncode == 0, r.stderr
    assert "kitsuke: note: one.bvh: one frame, so the plots show its pose and no motion" in r.stderr
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == ["floor.png", "heights.png", "steps.png"]


def test_an_output_suffix_in_capitals_is_its_kind(tmp_path):
    """OUT.BVH is a BVH and x.MP4 a video: the suffix is compared without its case."""
    from kitsuke.cli import build_parser, check_outputs

    parse = build_parser().parse_args
    check_outputs(parse(["correct", str(KICK), "-o", str(tmp_path / "OUT.BVH"), "--report", str(tmp_path / "R.JSON")]))
    check_outputs(parse(["render", str(KICK), "-o", str(tmp_path / "x.MP4")]))
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_without_a_file_name_names_the_commands_outputs(tmp_path, monkeypatch, capsys):
    """A write that fails with ENOSPC and no file name (an encoder flushing its buffers) is named
    by the command's outputs, the BVH and the report."""
    import errno

    from kitsuke import cli

    def full(args):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(cli, "cmd_correct", full)
    out, rep = tmp_path / "o.bvh", tmp_path / "r.json"
    assert cli.main(["correct", str(KICK), "-o", str(out), "--report", str(rep)]) == 2
    assert capsys.readouterr().err == f"kitsuke: {out}, {rep}: No space left on device\n"


def test_render_marks_the_frames_it_draws_as_corrected_or_not(monkeypatch, tmp_path):
    """A 120 fps clip drawn at 30 fps: the corrected variant's per-frame flags (the ghost, the
    tint) are the correction's flags of the frames drawn, every fourth, not its first ones."""
    from kitsuke import cli
    from kitsuke.cloth.run import corrected_run
    from kitsuke.correction.profile import load_profile
    from kitsuke.render import clip as clip_module
    from kitsuke.source.bvh import read_bvh

    seen = {}

    class Drawn(Exception):
        pass

    def fake_render(variants, *a, **k):
        seen["variants"] = variants
        raise Drawn

    monkeypatch.setattr(clip_module, "render_clip", fake_render)
    walk = MOCAP / "cmu_02_01_walk.bvh"  # the one shared clip whose uncorrected frames tell the two readings apart
    with pytest.raises(Drawn):
        cli.main(["render", str(walk), "-o", str(tmp_path / "x.mp4"), "--max-frames", "300"])
    src = read_bvh(walk)
    _, result = corrected_run(src.motion, src.mapping, "paper", load_profile())
    stride = round(1 / 30 / src.motion.frame_time_s)
    assert stride == 4
    np.testing.assert_array_equal(seen["variants"][-1].needed, result.needed[::stride][:300])
    assert not np.array_equal(result.needed[::stride][:300], result.needed[:300])  # the two readings differ here


def test_the_largest_bisection_steps_are_taken(monkeypatch, tmp_path):
    """--bisection-steps 30 (MAX_BISECTION_STEPS) passes the checks and reaches the acquisition."""
    from kitsuke import cli
    from kitsuke.acquisition import acquire

    class Reached(Exception):
        pass

    def reached(*a, **k):
        raise Reached

    monkeypatch.setattr(acquire, "acquire_many", reached)
    with pytest.raises(Reached):
        cli.main(["acquire", "--garment", "komon", "--bisection-steps", str(cli.MAX_BISECTION_STEPS),
                  "-o", str(tmp_path / "p.json")])
    assert list(tmp_path.iterdir()) == []
