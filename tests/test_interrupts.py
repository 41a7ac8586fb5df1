"""A signal inside :func:`rfp_sim.process.interrupts.deferred_signals` is held until the block
ends."""

from __future__ import annotations

import os
import signal

import pytest

from rfp_sim.process.interrupts import deferred_signals, signal_pending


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
    from rfp_sim.planners.initial_guess import IkSolver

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


def test_a_swallowed_interrupt_still_stops_the_command_before_it_writes(tmp_path, capsys):
    """CasADi's SWIG conversions swallow a KeyboardInterrupt raised inside a Python function
    they call, so a command could run on to the end and write its output after a Ctrl-C. The
    next solve (a deferred_signals block) or file (atomic_path) raises it again: the command
    ends 130 with one line and leaves no file."""
    import numpy as np

    from rfp_sim.process.files import atomic_path
    from rfp_sim.process.interrupts import guarded

    reached = []

    def command() -> int:
        try:
            os.kill(os.getpid(), signal.SIGINT)
            sum(range(10000))  # the handler raises here, between bytecodes
        except KeyboardInterrupt:
            reached.append("swallowed")  # what CasADi's typemap does with it
        with atomic_path(tmp_path / "out.npy") as tmp, open(tmp, "wb") as f:
            np.save(f, np.zeros(3))
        reached.append("wrote")
        return 0

    before = signal.getsignal(signal.SIGINT)
    assert guarded("prog", command) == 130
    assert reached == ["swallowed"]
    assert list(tmp_path.iterdir()) == []
    assert capsys.readouterr().err.strip() == "prog: interrupted"
    assert signal.getsignal(signal.SIGINT) is before
    reached.clear()

    def solve() -> int:  # and a solve does not start either
        try:
            os.kill(os.getpid(), signal.SIGINT)
            sum(range(10000))
        except KeyboardInterrupt:
            reached.append("swallowed")
        with deferred_signals():
            reached.append("solving")
        return 0

    assert guarded("prog", solve) == 130
    assert reached == ["swallowed"]


# A command under guarded() in which the signal arrives while a finaliser runs (Python cannot
# raise out of it and would print "Exception ignored in ..." with a traceback); afterwards the
# command works on for up to 30 s, which the signal, sent again, must cut short.
_FINALISER_SCRIPT = """
import gc, os, signal, sys, threading, time, weakref
from rfp_sim.process import interrupts

class SlowDel:
    def __del__(self):
        time.sleep(0.5)

class Plain:
    pass

def command():
    if {finalize}:  # a weakref callback
        obj = Plain()
        weakref.finalize(obj, time.sleep, 0.5)
    else:  # a __del__
        obj = SlowDel()
    threading.Timer(0.1, os.kill, (os.getpid(), {sig})).start()
    del obj  # the finaliser sleeps; the signal arrives inside it
    gc.collect()
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        time.sleep(0.01)
    return 0

interrupts.install("prog")
sys.exit(interrupts.guarded("prog", command))
"""


@pytest.mark.parametrize("sig, code, word", [(signal.SIGTERM, 143, "terminated"),
                                             (signal.SIGINT, 130, "interrupted")])
@pytest.mark.parametrize("finalize", [False, True])
def test_a_signal_inside_a_finaliser_ends_the_command_in_one_line(sig, code, word, finalize):
    import subprocess
    import sys

    script = _FINALISER_SCRIPT.format(sig=int(sig), finalize=finalize)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert done.returncode == code, done.stderr
    assert done.stderr.splitlines() == [f"prog: {word}"]
