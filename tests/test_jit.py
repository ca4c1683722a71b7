"""numba kernels compile with their on-disk cache where they can, and without it where they cannot."""

from __future__ import annotations

import types

import numba as nb
import pytest

from kitsuke.cloth import xpbd
from kitsuke.jit import jit


def test_jit_compiles_without_a_cache_where_numba_can_write_none():
    """A function numba finds no cache folder for (here: one with no source file, as for a read-only
    install run with an unwritable home) is compiled anyway, where ``cache=True`` raises at import."""

    def twice(x):
        return 2.0 * x

    homeless = types.FunctionType(twice.__code__.replace(co_filename="<no source file>"), {}, "twice")
    with pytest.raises(RuntimeError, match="no locator available"):
        nb.njit(cache=True)(homeless)
    fast = jit(nogil=True)(homeless)
    assert fast(1.5) == 3.0 and fast.targetoptions["nogil"]
    assert xpbd.substep._cache.cache_path  # the kernels from the installed source keep their cache
