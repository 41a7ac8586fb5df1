"""A signal inside :func:`rfp_sim.interrupts.deferred_signals` is held until the block ends."""

from __future__ import annotations

import os
import signal

import pytest

from rfp_sim.interrupts import deferred_signals, signal_pending


def test_a_held_sigint_lets_the_block_finish_then_raises_keyboard_interrupt():
    steps = []
    with pytest.raises(KeyboardInterrupt), deferred_signals():
        assert not signal_pending()
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(1000):  # the handler runs between bytecodes: give it some
            steps.append(1)
        assert signal_pending()
        steps.append("after")
    assert steps[-1] == "after"
    assert not signal_pending()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_the_held_handler_runs_once_with_the_first_signal():
    seen: list[int] = []
    before = signal.signal(signal.SIGTERM, lambda signum, frame: seen.append(signum))
    try:
        with deferred_signals():
            os.kill(os.getpid(), signal.SIGTERM)
            os.kill(os.getpid(), signal.SIGTERM)
            sum(range(1000))
        assert seen == [signal.SIGTERM]
    finally:
        signal.signal(signal.SIGTERM, before)


def test_a_block_without_signals_changes_nothing():
    with deferred_signals():
        value = 1 + 1
    assert value == 2
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
