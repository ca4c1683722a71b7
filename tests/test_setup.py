"""setup.py: a wheel built from the repository carries the compiled corrector, the record of
its build beside it, the package data and the licence (the installed package's stale-build
check reads that record)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_a_wheel_carries_the_compiled_corrector_its_record_data_and_licence(tmp_path):
    # a copy of the tracked tree: pip builds where the project is, and would write into the checkout
    tree = tmp_path / "tree"
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout
    for name in listed.decode().split("\0"):
        if name and (REPO / name).is_file():
            (tree / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / name, tree / name)
    out = tmp_path / "wheels"
    env = {k: v for k, v in os.environ.items() if k != "KITSUKE_PURE"}  # the compiled build, whatever this run's
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                           "-w", str(out), str(tree)], check=False, capture_output=True, text=True, timeout=600,
                          env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (wheel,) = out.glob("kitsuke-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        record = json.loads(z.read("kitsuke/correction/_build.json"))
    assert record["compiled"] is True
    for module in ("paper", "region"):
        assert record["sources"][f"{module}.py"] == hashlib.sha256(
            (tree / "src/kitsuke/correction" / f"{module}.py").read_bytes()).hexdigest()
        assert any(n.startswith(f"kitsuke/correction/{module}.") and n.endswith(".so") for n in names), module
        assert f"kitsuke/correction/{module}.py" in names  # the source beside it (compiled.source_paper)
    assert any("__mypyc" in n and n.endswith(".so") for n in names)  # mypyc's shared library
    for folder, pattern in (("cloth/data", "*.toml"), ("correction/data", "*.json")):
        shipped = {p.name for p in (REPO / "src/kitsuke" / folder).glob(pattern)}
        assert shipped and {n.rsplit("/", 1)[1] for n in names if n.startswith(f"kitsuke/{folder}/")} == shipped
    assert "kitsuke/py.typed" in names
    assert any(n.endswith((".dist-info/licenses/LICENSE", ".dist-info/LICENSE")) for n in names)
    assert not [n for n in names if n.startswith(("tests/", "benchmarks/")) or "__pycache__" in n]
    # a wheel's build leaves the source tree's record alone: that one is an editable install's, of
    # the modules built in place, and one written there would hide them being stale
    assert not (tree / "src/kitsuke/correction/_build.json").exists()
