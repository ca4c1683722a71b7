"""The benchmarks' options and outputs, checked before any work: argument parsing and the ``--out``
check only, each benchmark's work replaced by a stub that fails the test if it is reached."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from tests.paths import REPO

# module, the JSON it writes, the first call of its work (stubbed: reaching it fails the test)
BENCHMARKS = [
    ("benchmarks.bench_correction", "bench_correction.json", "load_profile"),
    ("benchmarks.bench_render", "bench_render.json", "cloth_poses"),
    ("benchmarks.bench_cloth", "bench_cloth.json", "load_garment"),
    ("benchmarks.bench_reach", "reach.json", "load_garment"),
    ("benchmarks.bench_floor", "floor.json", "load_profile"),
    ("benchmarks.bench_acquisition", "bench_acquisition.json", "acquire_many"),
    ("benchmarks.bench_demo", "bench_demo.json", "kitsuke_main"),
    ("benchmarks.bench_live", "live.json", "make_video"),
    ("benchmarks.peers.__main__", "peers.json", "run_peer"),
]


def _ran(*args, **kwargs):
    raise AssertionError("the benchmark ran: its options or --out were not checked first")


def _main(monkeypatch, module_name: str, work: str):
    module = importlib.import_module(module_name)
    monkeypatch.setattr(module, work, _ran)
    return module.main


def _refused(capsys, main, argv: list[str]) -> str:
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return captured.err


@pytest.mark.parametrize(("module_name", "name", "work"), BENCHMARKS)
def test_out_a_file_is_refused_before_any_work(tmp_path, capsys, monkeypatch, module_name, name, work):
    a_file = tmp_path / "afile"
    a_file.write_text("x")
    err = _refused(capsys, _main(monkeypatch, module_name, work), ["--out", str(a_file)])
    assert err.count("\n") == 1 and str(a_file) in err and "not a folder" in err
    assert a_file.read_text() == "x" and sorted(tmp_path.iterdir()) == [a_file]


@pytest.mark.parametrize(("module_name", "name", "work"), BENCHMARKS)
def test_a_folder_where_the_json_goes_is_refused(tmp_path, capsys, monkeypatch, module_name, name, work):
    (tmp_path / name).mkdir()
    err = _refused(capsys, _main(monkeypatch, module_name, work), ["--out", str(tmp_path)])
    assert err.count("\n") == 1 and str(tmp_path / name) in err


def test_out_under_a_file_is_refused(tmp_path, capsys, monkeypatch):
    a_file = tmp_path / "afile"
    a_file.write_text("x")
    main = _main(monkeypatch, "benchmarks.bench_floor", "load_profile")
    err = _refused(capsys, main, ["--out", str(a_file / "bench")])
    assert err.count("\n") == 1 and "is a file, not a folder" in err


def test_blender_check_refuses_out_and_work_before_any_work(tmp_path, capsys):
    from benchmarks.blender_check import main

    a_file = tmp_path / "afile"
    a_file.write_text("x")
    for argv in (["--out", str(a_file)], ["--out", str(tmp_path / "out"), "--work", str(a_file)]):
        err = _refused(capsys, main, ["--bpy", "/nonexistent/python", *argv])
        assert err.count("\n") == 1 and str(a_file) in err
    assert sorted(tmp_path.iterdir()) == [a_file]


@pytest.mark.parametrize("argv, expect", [
    # a traceback after 15 s of corrections, the corrected clips left in --work
    (["--bpy", "/nonexistent/python"], "--bpy /nonexistent/python: cannot run it (No such file or directory)"),
    (["--bpy", sys.executable], "cannot import bpy (ModuleNotFoundError: No module named 'bpy')"),
    # "no .bvh clips in ..." and exit 1, an empty --work folder made
    (["--bpy", sys.executable, "--data", "{tmp}/none"], "--data {tmp}/none: no such folder"),
    (["--bpy", sys.executable, "--data", "{tmp}"], "--data {tmp}: no .bvh clips in it"),
])
def test_blender_check_refuses_bpy_and_data_before_any_work(tmp_path, capsys, monkeypatch, argv, expect):
    import benchmarks.blender_check as check

    monkeypatch.setattr(check, "correct", _ran)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert check.main([*argv, "--out", str(tmp_path / "out"), "--work", str(tmp_path / "work")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expect.replace("{tmp}", str(tmp_path)) in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("script", ["bench_correction.py", "bench_render.py", "bench_cloth.py", "bench_reach.py",
                                    "bench_floor.py", "bench_acquisition.py", "bench_demo.py", "bench_live.py"])
def test_run_as_a_file_as_make_bench_does(tmp_path, script):
    """``make bench`` runs the first two as files, the rest with ``-m``; each runs either way: the
    shared ``benchmarks`` module must import (run as files, six stopped at it with a traceback)."""
    a_file = tmp_path / "afile"
    a_file.write_text("x")
    run = subprocess.run([sys.executable, f"benchmarks/{script}", "--out", str(a_file)], cwd=REPO,
                         capture_output=True, text=True, timeout=60, check=False)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and "not a folder" in run.stderr and "Traceback" not in run.stderr


BAD_OPTIONS = [
    ("benchmarks.bench_live", "make_video", ["--frames", "0"]),
    ("benchmarks.bench_live", "make_video", ["--frames", "-3"]),
    ("benchmarks.bench_live", "make_video", ["--frames", "5"]),  # none dressed, its ratios printed
    ("benchmarks.bench_correction", "load_profile", ["--repeats", "0"]),
    ("benchmarks.bench_render", "cloth_poses", ["--frames", "0"]),
    ("benchmarks.bench_cloth", "load_garment", ["--seconds", "nan"]),
    ("benchmarks.bench_cloth", "load_garment", ["--seconds", "0.01"]),
    ("benchmarks.bench_acquisition", "acquire_many", ["--workers", "0"]),
    ("benchmarks.peers.__main__", "run_peer", ["--seconds", "0"]),
    ("benchmarks.peers.__main__", "run_peer", ["--seconds", "-1"]),
    ("benchmarks.peers.__main__", "run_peer", ["--seconds", "nan"]),
    ("benchmarks.peers.__main__", "run_peer", ["--seconds", "0.001"]),
    ("benchmarks.peers.__main__", "run_peer", ["--seconds-mujoco-flex", "inf"]),
    ("benchmarks.peers.__main__", "run_peer", ["--around", "0"]),
    ("benchmarks.peers.__main__", "run_peer", ["--around", "2"]),
    ("benchmarks.peers.__main__", "run_peer", ["--rings", "1"]),
    ("benchmarks.peers.__main__", "run_peer", ["--peers", "kitsuke-xpbd,nope"]),
    ("benchmarks.peers.__main__", "run_peer", ["--peers", ","]),
    # each failed in the run, with numpy's or the pose check's traceback, or (--clips) exit 1 after
    # every clip was read; --seed without noise was run without it
    ("benchmarks.bench_reach", "motions", ["--jitter-m", "inf"]),
    ("benchmarks.bench_reach", "motions", ["--seed", "-5", "--jitter-m", "1e-4"]),
    ("benchmarks.bench_reach", "motions", ["--seed", "3"]),
    ("benchmarks.bench_reach", "motions", ["--clips", "nosuch"]),
    ("benchmarks.bench_reach", "motions", ["--clips", ","]),
]


@pytest.mark.parametrize(("module_name", "work", "argv"), BAD_OPTIONS)
def test_an_option_no_run_can_use_is_refused_before_any_work(tmp_path, capsys, monkeypatch, module_name, work,
                                                             argv):
    err = _refused(capsys, _main(monkeypatch, module_name, work), [*argv, "--out", str(tmp_path / "out")])
    assert "error:" in err.splitlines()[-1]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("module_name", "argv"), [
    ("benchmarks.bench_cloth", ["--garment", "nope"]),
    ("benchmarks.bench_reach", ["--garment", "nope"]),
    ("benchmarks.bench_reach", ["--body", "XL"]),
])
def test_an_unknown_garment_or_body_is_one_line(tmp_path, capsys, monkeypatch, module_name, argv):
    err = _refused(capsys, _main(monkeypatch, module_name, "motions"), [*argv, "--out", str(tmp_path / "out")])
    assert err.count("\n") == 1 and err.startswith(module_name.split(".")[-1] + ": ")


def test_an_input_error_in_bench_reach_s_run_is_one_line(tmp_path, capsys):
    """Noise of 5 m breaks the pose check on the first clip: a traceback, exit 1; now one line."""
    from benchmarks.bench_reach import main

    err = _refused(capsys, main, ["--jitter-m", "5", "--clips", "side_spread", "--methods", "none",
                                  "--out", str(tmp_path / "out")])
    assert err.count("\n") == 1 and err.startswith("bench_reach: pose: legs ") and "m long" in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("module_name", ["benchmarks.bench_cloth", "benchmarks.bench_reach"])
def test_a_garment_too_small_for_every_clip_is_one_line(tmp_path, capsys, module_name):
    """Too small even cut to a clip's height: a traceback from the run, exit 1; now one line."""
    import re
    from pathlib import Path

    import kitsuke

    toml = (Path(kitsuke.__file__).parent / "cloth" / "data" / "komon.toml").read_text()
    widths = {"ushiro_haba_cm": 22, "mae_haba_cm": 16, "okumi_haba_cm": 10}  # a 96 cm hem: each field in range
    small = tmp_path / "small.toml"
    small.write_text(re.sub(r"(?m)^(ushiro_haba_cm|mae_haba_cm|okumi_haba_cm) = .*$",
                            lambda m: f"{m.group(1)} = {widths[m.group(1)]}", toml))
    main = importlib.import_module(module_name).main
    extra = ["--seconds", "0.1", "--soak-minutes", "0"] if module_name.endswith("cloth") else ["--methods", "none"]
    err = _refused(capsys, main, ["--garment", str(small), *extra, "--out", str(tmp_path / "out")])
    assert err.count("\n") == 1 and "small.toml: garment too small for the body" in err, err
    assert not (tmp_path / "out").exists()


def test_peers_out_a_folder_or_a_json_file(tmp_path, capsys):
    """``--out`` a folder (peers.json in it), or a .json path as the Makefile gives it."""
    from benchmarks.peers.__main__ import main

    tiny = ["--peers", "kitsuke-xpbd", "--seconds", "0.04", "--around", "3", "--rings", "2"]
    assert main([*tiny, "--out", str(tmp_path / "bench")]) == 0
    assert main([*tiny, "--out", str(tmp_path / "file" / "peers.json")]) == 0
    assert (tmp_path / "bench" / "peers.json").is_file() and (tmp_path / "file" / "peers.json").is_file()


def test_acquisition_heartbeat_prints_the_time_so_far(capsys):
    """Without a terminal tqdm shows nothing: bench_acquisition prints the time so far instead."""
    import time

    from benchmarks.bench_acquisition import heartbeat

    with heartbeat("acquiring", every_s=0.02):
        time.sleep(0.15)
    lines = capsys.readouterr().out.splitlines()
    assert lines and all(line.startswith("acquiring: ") and line.endswith(" s so far") for line in lines)
    time.sleep(0.05)
    assert capsys.readouterr().out == ""  # stopped with the block


def test_bench_reach_takes_a_profile_without_reach(tmp_path, capsys):
    """The provisional profile has no reach: its column reads "-", its JSON null (it had stopped
    with an AttributeError after the first clip's cloth)."""
    import json

    from benchmarks.bench_reach import main

    profile = REPO / "src/kitsuke/correction/data/provisional_komon_M.json"
    assert main(["--profile", str(profile), "--clips", "side_spread", "--methods", "none",
                 "--out", str(tmp_path)]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("| side_spread | none"))
    assert row.endswith("| - |"), row
    assert [r["reach_excess_m"] for r in json.loads((tmp_path / "reach.json").read_text())["rows"]] == [None]
