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


def test_a_sigint_during_inverse_kinematics_waits_for_the_solver(lwr):
    """IPOPT polls Python's signals and would swallow an interrupt it caught (the run then went
    on): inside the IK solve the signal is held, the solve finishes, then it is raised."""
    from planners.initial_guess import IkSolver

    ik = IkSolver(lwr)
    real, finished = ik.solver, []

    def interrupted_solve(**kwargs):
        os.kill(os.getpid(), signal.SIGINT)  # arrives inside the solve's block
        sol = real(**kwargs)
        finished.append(sol)
        return sol

    ik.solver = interrupted_solve
    target = lwr.ee_position(lwr.limits.q_min * 0 + 0.3)
    with pytest.raises(KeyboardInterrupt):
        ik(target)
    assert len(finished) == 1
    ik.solver = real
    q = ik(target)  # nothing pending afterwards: the next solve runs as usual
    assert abs(lwr.ee_position(q) - target).max() < 1e-6
