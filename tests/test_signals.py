"""signals: SIGTERM and SIGINT raised as exceptions that unwind, held back inside ``held``."""

from __future__ import annotations

import signal

import pytest

from kitsuke.signals import exceptions_on_signals, held


def test_sigterm_is_system_exit_143_and_sigint_keyboard_interrupt():
    with exceptions_on_signals():
        with pytest.raises(SystemExit) as e:
            signal.raise_signal(signal.SIGTERM)
        assert e.value.code == 143
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)


def test_a_signal_inside_held_is_raised_when_the_outermost_block_ends():
    done = []
    with exceptions_on_signals(), pytest.raises(SystemExit):
        with held():
            with held():
                signal.raise_signal(signal.SIGTERM)
                done.append("inner")
            done.append("outer")  # not cut in two: the inner block's end holds it still
        done.append("after")  # never reached: raised as the outer block ends
    assert done == ["inner", "outer"]


def test_the_previous_handlers_come_back():
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    with exceptions_on_signals():
        assert signal.getsignal(signal.SIGTERM) is not before[0]
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before


def test_a_signal_while_another_threads_block_ends_is_not_lost():
    """The handler read the depth without the lock: seeing 1 while the writer thread's block was
    ending (its depth going to 0 under the lock), it stored itself after that block had looked
    for one, and the stop was held until some later block ended, or never. It waits for the
    block's end and is raised."""
    import threading

    from kitsuke import signals

    ready = threading.Event()

    def block_ending():  # as held()'s end does, slowly
        with signals._LOCK:
            signals._HELD.depth = 1
            ready.set()
            threading.Event().wait(0.2)
            signals._HELD.depth = 0

    t = threading.Thread(target=block_ending)
    t.start()
    ready.wait(5)
    try:
        with pytest.raises(SystemExit):
            signals._raise_for(signal.SIGTERM)  # mid-way through that end: raised, not stored
    finally:
        t.join(5)
        signals._HELD.depth, signals._HELD.pending = 0, None


def test_a_single_held_block_defers_sigint_and_a_later_clean_block_ends_normally():
    """Ctrl-C inside one held block is raised as it ends, not before; the next block, with no
    signal, ends as usual (the pending signal was cleared)."""
    done = []
    with exceptions_on_signals():
        with pytest.raises(KeyboardInterrupt), held():
            signal.raise_signal(signal.SIGINT)
            done.append("body")
        with held():
            done.append("clean")
    assert done == ["body", "clean"]


def test_a_handler_set_before_comes_back_as_it_was():
    """Not SIG_DFL whatever was there: a caller's own handler is put back."""
    def mine(signum, frame):
        return None

    old = signal.signal(signal.SIGTERM, mine)
    try:
        with exceptions_on_signals():
            assert signal.getsignal(signal.SIGTERM) is not mine
        assert signal.getsignal(signal.SIGTERM) is mine
    finally:
        signal.signal(signal.SIGTERM, old)
