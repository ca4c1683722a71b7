"""The package's thin public API (``kitsuke/__init__.py``): every name resolves to its stage's own
object, the heavy stages only on first use."""

from __future__ import annotations

import subprocess
import sys

import pytest

import kitsuke


def test_every_public_name_is_its_stages_object():
    import importlib

    for name in kitsuke.__all__:
        value = getattr(kitsuke, name)
        module = kitsuke._LAZY.get(name)
        if module is not None:
            assert value is getattr(importlib.import_module(module), name), name
    assert set(kitsuke._LAZY) <= set(kitsuke.__all__) and set(kitsuke.__all__) <= set(dir(kitsuke))


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="module 'kitsuke' has no attribute 'dress_kimono'"):
        kitsuke.dress_kimono  # noqa: B018


def test_import_leaves_the_heavy_stages_unloaded():
    """``import kitsuke`` does not load numba, MediaPipe or OpenGL; naming the try-on's options
    loads its stage (the cloth's numba and the renderer's moderngl; MediaPipe waits for a pose)."""
    probe = ("import sys, kitsuke; heavy = ('numba', 'mediapipe', 'moderngl');"
             "print(*[m in sys.modules for m in heavy]); kitsuke.TryOnOptions;"
             "print(*[m in sys.modules for m in heavy])")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120).stdout
    before, after = out.split("\n")[:2]
    assert before == "False False False"
    assert after == "True False True"
