"""Compiles the per-frame corrector with mypyc; everything else is in pyproject.toml.

The corrector (``kitsuke.correction.paper`` and ``region``) is plain typed
Python, one pose at a time in floats: compiled by mypyc it runs the same
arithmetic in C, bit for bit the same results, 1.9x as fast (README,
"Speed"). Where no C compiler is found the build goes on without it and the
same modules run as Python (``KITSUKE_PURE=1`` asks for that).
"""

import os

from setuptools import setup

COMPILED = ["src/kitsuke/correction/paper.py", "src/kitsuke/correction/region.py"]

ext_modules = []
if os.environ.get("KITSUKE_PURE", "") != "1":
    from mypyc.build import mypycify

    # numpy and the other imports as Any whatever is installed where this runs (the
    # modules they reach are analysed, only the compiled ones checked): the same build
    # from a fresh venv as from a full one
    flags = ["--no-site-packages", "--ignore-missing-imports", "--follow-imports=silent"]
    ext_modules = mypycify([*flags, *COMPILED], opt_level="3")
    for ext in ext_modules:
        ext.optional = True  # no compiler: a warning, and the Python modules run

setup(ext_modules=ext_modules)
