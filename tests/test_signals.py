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
