"""SIGTERM and SIGINT as exceptions that unwind (so temporary files are removed), held back
while an encoder starts or stops.

Signals are process-wide, so this module's state is too: one handler pair, installed by
the ``kitsuke`` command for the length of a run (``exceptions_on_signals``), and a count
of blocks that must not be cut in two (``held``). A signal that comes inside ``held`` is
raised again when the outermost block ends.

Why not ``pthread_sigmask``: the kernel hands a signal to any thread that does not block
it (llvmpipe's and numba's threads), and Python then runs its handler in the main thread
whatever that thread's mask says; a SIGTERM that landed inside the fork of ffmpeg was lost
(an at-fork hook swallowed the exception) or left ffmpeg writing a file already removed.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass


@dataclass
class _Held:
    depth: int = 0  # blocks open now
    pending: int | None = None  # the signal that came inside one


_HELD = _Held()
# A writer on the pipeline's second thread holds too. Reentrant: the handler takes it, and runs
# in the main thread, which may hold it already. Without it in the handler, a signal that read
# the depth as 1 while the other thread's block ended stored itself after that block had looked
# for it: held until some later block ended, or never.
_LOCK = threading.RLock()


def _raise_for(signum: int, _frame=None) -> None:
    with _LOCK:
        if _HELD.depth:
            _HELD.pending = signum
            return
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise SystemExit(128 + signum)


@contextlib.contextmanager
def handling(handler: Callable[[int, object], None]) -> Iterator[None]:
    """For the block, ``handler(signum, frame)`` answers SIGTERM and SIGINT; the previous
    handlers come back after. Outside the main thread (where Python runs no handler) it
    does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old if old is not None else signal.SIG_DFL)  # None: set from C


def exceptions_on_signals() -> contextlib.AbstractContextManager[None]:
    """For the block: SIGTERM raises ``SystemExit(143)``, SIGINT ``KeyboardInterrupt``,
    each held back inside ``held``."""
    return handling(_raise_for)


@contextlib.contextmanager
def held() -> Iterator[None]:
    """Hold SIGTERM and SIGINT back for the block (``exceptions_on_signals``' handler);
    one that came is raised again at the end of the outermost block, in the main thread."""
    with _LOCK:
        _HELD.depth += 1
    try:
        yield
    finally:
        with _LOCK:
            _HELD.depth -= 1
            signum = _HELD.pending if not _HELD.depth else None
            if signum is not None:
                _HELD.pending = None
        if signum is not None:
            signal.raise_signal(signum)  # the handler runs again, now nothing is held
