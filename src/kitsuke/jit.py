"""``numba.njit`` with its on-disk cache where numba can keep one (the cloth solver, the feet's turn plan)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba as nb


def jit(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit`` with its on-disk cache where numba finds a folder to write it.

    numba looks beside the source, then in the user's cache folder; where it
    can write to neither (a read-only install run with an unwritable home, as
    in a container run under another user) ``cache=True`` raises at import.
    The kernels are then compiled afresh in each process instead (about 6 s
    on this machine for the cloth's); ``NUMBA_CACHE_DIR`` names a folder to keep them in.
    """

    def wrap(func: Callable[..., Any]) -> Any:
        try:
            return nb.njit(cache=True, **options)(func)
        except RuntimeError as err:
            if "no locator available" not in str(err):
                raise
            return nb.njit(cache=False, **options)(func)

    return wrap
