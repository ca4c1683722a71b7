"""The package's type hints hold: mypy over ``src/kitsuke``, the runnable examples and the
benchmarks (which use the package as a user would, through its ``py.typed``), with the settings in
pyproject.toml (the release that compiles the corrector; the libraries without hints named there)."""

import subprocess
import sys

import pytest

from tests.paths import REPO


@pytest.mark.slow
def test_mypy_finds_no_error_in_the_package_examples_and_benchmarks(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "mypy"), "--no-error-summary",
         "src/kitsuke", "examples", "benchmarks"],
        check=False, cwd=REPO, capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]
    assert proc.stdout == ""
