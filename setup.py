"""Compiles the per-frame corrector with mypyc; everything else is in pyproject.toml.

The corrector (``kitsuke.correction.paper`` and ``region``) is plain typed
Python, one pose at a time in floats: compiled by mypyc it runs the same
arithmetic in C, the same results to the bit, 2.9-3.1x as fast (README,
"Speed"). The compile is required: a failure stops the install.
``KITSUKE_PURE=1`` builds without it (the modules run as Python) and removes
an earlier build's compiled modules.

Either way the build records what it did in ``correction/_build.json`` (the
sources' sha256 and whether they were compiled), beside the modules it built:
in the source tree for an editable install (``make``), in the build folder a
wheel is made from otherwise, so that an installed wheel has its record too.
``correction/compiled.py`` reads it, and the test session stops at once when a
source has changed since.
"""

import hashlib
import json
import os
from pathlib import Path

from setuptools import setup
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
COMPILED = ["src/kitsuke/correction/paper.py", "src/kitsuke/correction/region.py"]
PACKAGE = "kitsuke/correction"  # where the compiled modules and their record go, in src/ or a build folder
PURE = os.environ.get("KITSUKE_PURE", "") == "1"


def write_record(compiled: bool, folder: Path) -> None:
    """``folder``/_build.json: the sources' sha256 and whether they were compiled."""
    sources = {Path(p).name: hashlib.sha256((HERE / p).read_bytes()).hexdigest() for p in COMPILED}
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "_build.json").write_text(json.dumps({"compiled": compiled, "sources": sources}, indent=2) + "\n")


def record_folder(command: build_ext | build_py) -> Path:
    """Beside the modules ``command`` built: the source tree's package when it builds in place
    (an editable install), else its build folder's, which a wheel is made from."""
    in_place = getattr(command, "inplace", False) or getattr(command, "editable_mode", False)
    return HERE / "src" / PACKAGE if in_place else Path(command.build_lib) / PACKAGE


class RecordingBuildExt(build_ext):
    """build_ext, then the record of the sources it compiled."""

    def run(self) -> None:
        super().run()
        write_record(True, record_folder(self))


class RecordingBuildPy(build_py):
    """build_py, then (``KITSUKE_PURE=1``) the record that nothing was compiled."""

    def run(self) -> None:
        super().run()
        write_record(False, record_folder(self))


ext_modules = []
if PURE:
    for so in [*(HERE / "src").glob("*__mypyc*.so"), *(HERE / "src/kitsuke/correction").glob("*.so")]:
        so.unlink()  # an earlier build's, which Python would import before the sources
    write_record(False, HERE / "src" / PACKAGE)  # the editable install's
else:
    from mypyc.build import mypycify

    # numpy and the other imports as Any whatever is installed where this runs (the
    # modules they reach are analysed, only the compiled ones checked): the same build
    # from a fresh venv as from a full one
    flags = ["--no-site-packages", "--ignore-missing-imports", "--follow-imports=silent"]
    ext_modules = mypycify([*flags, *COMPILED], opt_level="3")
    for ext in ext_modules:
        # no fused multiply-add: CPython rounds every product, and so must the build for its
        # results to be the same to the bit (with -march=native gcc fused 55 and the Bandai
        # kick's corrected knees moved 2.65 cm)
        ext.extra_compile_args = [*ext.extra_compile_args, "-ffp-contract=off"]

cmdclass: dict[str, type] = {"build_ext": RecordingBuildExt}
if PURE:
    cmdclass["build_py"] = RecordingBuildPy
setup(ext_modules=ext_modules, cmdclass=cmdclass)
