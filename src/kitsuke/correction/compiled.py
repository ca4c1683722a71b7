"""The corrector's two builds: mypyc's compiled modules and their Python source.

setup.py compiles ``paper.py`` and ``region.py`` with mypyc (plain typed
Python in floats, one pose at a time: the same arithmetic in C, the same
results to the bit). The compiled modules sit beside the sources and Python
imports them first, so an edited source does nothing until the package is
built again; :func:`source_paper` loads the sources as Python beside them,
for the test that the two agree and for the benchmark's ratio.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

from kitsuke.correction import paper, region

COMPILED = (paper, region)
_SOURCE_NAMES = {"paper": "kitsuke.correction._source_paper", "region": "kitsuke.correction._source_region"}


def is_compiled() -> bool:
    """Whether the corrector in use is mypyc's build (both modules)."""
    return all(not str(m.__file__).endswith(".py") for m in COMPILED)


def _load(name: str, path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"{path}: cannot be loaded as Python")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up while it runs
    spec.loader.exec_module(module)
    return module


def source_paper() -> ModuleType:
    """``paper.py`` run as Python, with ``region.py`` as Python under it: a module of its own.

    Loaded once per process (then cached in ``sys.modules`` under a private
    name); the package's own ``kitsuke.correction.paper`` is left as it is.
    """
    if _SOURCE_NAMES["paper"] in sys.modules:
        return sys.modules[_SOURCE_NAMES["paper"]]
    folder = Path(__file__).resolve().parent
    source_region = _load(_SOURCE_NAMES["region"], folder / "region.py")
    installed = sys.modules["kitsuke.correction.region"]
    sys.modules["kitsuke.correction.region"] = source_region  # what paper.py's imports bind to
    try:
        return _load(_SOURCE_NAMES["paper"], folder / "paper.py")
    finally:
        sys.modules["kitsuke.correction.region"] = installed
