"""The corrector's two builds: mypyc's compiled modules and their Python source.

setup.py compiles ``paper.py`` and ``region.py`` with mypyc (plain typed
Python in floats, one pose at a time: the same arithmetic in C, the same
results to the bit). The compiled modules sit beside the sources and Python
imports them first, so an edited source does nothing until the package is
built again: the build records the sources' sha256 in ``_build.json``, and
:func:`stale_sources` names those changed since (the test session stops on
them). :func:`source_paper` loads the sources as Python beside the build, for
the test that the two agree and for the benchmark's ratio.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import json
import sys
import threading
from pathlib import Path
from types import ModuleType

from kitsuke.correction import paper, region

COMPILED = (paper, region)
FOLDER = Path(__file__).resolve().parent
RECORD = FOLDER / "_build.json"
_SOURCE_NAMES = {"paper": "kitsuke.correction._source_paper", "region": "kitsuke.correction._source_region"}
_LOCK = threading.Lock()


def is_compiled() -> bool:
    """Whether both modules in use are extension modules (mypyc's build)."""
    return all(str(m.__file__).endswith(tuple(importlib.machinery.EXTENSION_SUFFIXES)) for m in COMPILED)


def build_record() -> dict | None:
    """What the last build did: {"compiled": bool, "sources": {file name: sha256}}; None if unknown."""
    try:
        return json.loads(RECORD.read_text())
    except (OSError, ValueError):
        return None


def stale_sources() -> list[str]:
    """The compiled modules' source files changed since the build (empty when running as Python;
    a source not installed beside its module cannot have changed, and is not named)."""
    record = build_record()
    if record is None or not is_compiled():
        return []
    stale = []
    for name, digest in record.get("sources", {}).items():
        try:
            source = (FOLDER / name).read_bytes()
        except FileNotFoundError:
            continue
        if hashlib.sha256(source).hexdigest() != digest:
            stale.append(name)
    return stale


def _load(name: str, path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"{path}: cannot be loaded as Python")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up while it runs
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def source_paper() -> ModuleType:
    """``paper.py`` run as Python, with ``region.py`` as Python under it: a module of its own.

    Loaded once per process (then cached in ``sys.modules`` under a private
    name); the package's own ``kitsuke.correction.paper`` is left as it is.
    While it loads, ``kitsuke.correction.region`` names the source module (what
    paper.py's imports bind to), under a lock; the classes of the two builds do
    not mix (a source ``Ellipse`` passed to the compiled ``swing_angle`` is a
    TypeError).
    """
    with _LOCK:
        if _SOURCE_NAMES["paper"] in sys.modules:
            return sys.modules[_SOURCE_NAMES["paper"]]
        source_region = _load(_SOURCE_NAMES["region"], FOLDER / "region.py")
        installed = sys.modules["kitsuke.correction.region"]
        sys.modules["kitsuke.correction.region"] = source_region
        try:
            return _load(_SOURCE_NAMES["paper"], FOLDER / "paper.py")
        except BaseException:
            del sys.modules[_SOURCE_NAMES["region"]]
            raise
        finally:
            sys.modules["kitsuke.correction.region"] = installed
