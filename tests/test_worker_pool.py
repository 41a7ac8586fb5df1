"""Worker pools under the command line's signal handlers: a terminated, interrupted or
finished pool ends in the parent's one line (or none), never in a worker's traceback."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from rfp_sim.process.worker_pool import worker_pool

# A command under guarded() whose pool works on slow items; SIGNAL (0: none) is sent to the
# parent, or with GROUP to its whole process group as a terminal's Ctrl-C is, once the
# first item is back.
_SCRIPT = textwrap.dedent("""
    import os, signal, sys, time
    from rfp_sim.process import interrupts
    from rfp_sim.process.worker_pool import worker_pool

    def slow(i):
        time.sleep(0.3)
        return i

    def command():
        with worker_pool(2) as pool:
            for n, _ in enumerate(pool.imap_unordered(slow, range(8))):
                if n == 0 and {sig}:
                    (os.killpg if {group} else os.kill)(os.getpgid(0) if {group}
                                                       else os.getpid(), {sig})
        return 0

    interrupts.install("prog")
    sys.exit(interrupts.guarded("prog", command))
""")


def _run(sig: int, group: bool) -> subprocess.CompletedProcess:
    script = _SCRIPT.format(sig=int(sig), group=group)
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60, start_new_session=True,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})


@pytest.mark.parametrize("sig, group, code, line", [
    (signal.SIGTERM, False, 143, "prog: terminated"),  # kill PID: the pool is terminated
    (signal.SIGINT, True, 130, "prog: interrupted"),  # Ctrl-C: every process gets SIGINT
    (signal.SIGTERM, True, 143, "prog: terminated"),  # kill -- -PGID
    (0, False, 0, None),  # a run that finishes: closed and joined, no word at all
])
def test_a_stopped_or_finished_pool_prints_only_the_parents_line(sig, group, code, line):
    done = _run(sig, group)
    assert done.returncode == code, done.stderr
    assert done.stderr.splitlines() == ([line] if line else []), done.stderr


def _dispositions(_: int) -> tuple[object, object, bool]:
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    return (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM),
            bool({signal.SIGINT, signal.SIGTERM} & blocked))


def test_workers_ignore_sigint_take_sigterm_by_default_and_block_neither():
    def handler(signum, frame):  # what the parent has: must not reach the workers
        raise AssertionError("parent handler ran")

    before = signal.signal(signal.SIGTERM, handler)
    try:
        with worker_pool(2) as pool:
            seen = set(pool.map(_dispositions, range(4)))
        parent_blocked = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    finally:
        signal.signal(signal.SIGTERM, before)
    assert seen == {(signal.SIG_IGN, signal.SIG_DFL, False)}
    assert not {signal.SIGINT, signal.SIGTERM} & parent_blocked  # the parent's mask restored


def _fail(i: int) -> int:
    if i == 2:
        raise ValueError("item 2")
    return i


def test_an_error_in_a_worker_reaches_the_parent_and_the_pool_is_terminated():
    with pytest.raises(ValueError, match="item 2"), worker_pool(2) as pool:
        list(pool.imap(_fail, range(4)))


def _die_on(i: int) -> int:
    import time

    if i == 1:
        os.kill(os.getpid(), signal.SIGKILL)  # what the OOM killer does
    time.sleep(0.05)
    return i


def _exit_on(i: int) -> int:
    if i == 1:
        os._exit(3)  # a crash in native code that ends the process
    return i


@pytest.mark.parametrize("func, how", [(_die_on, "was killed by SIGKILL (out of memory?)"),
                                       (_exit_on, "exited with code 3")])
def test_a_worker_that_dies_mid_task_stops_the_pool_instead_of_hanging(func, how):
    from rfp_sim.process.worker_pool import WorkerDied

    with pytest.raises(WorkerDied, match=rf"worker process \d+ {re.escape(how)}$"), \
            worker_pool(2) as pool:
        list(pool.imap_unordered(func, range(6)))


def test_results_keep_their_order_in_imap():
    with worker_pool(3) as pool:
        assert list(pool.imap(_fail, [0, 1, 3, 4])) == [0, 1, 3, 4]
        assert sorted(pool.imap_unordered(_fail, [0, 1, 3])) == [0, 1, 3]


_KILLED_IDLE = textwrap.dedent("""
    import os, signal, sys, time
    from rfp_sim.process.worker_pool import worker_pool

    try:
        with worker_pool(1) as pool:
            assert pool.map(abs, [-1]) == [1]
            time.sleep(0.3)  # the worker is idle, waiting for its next task
            os.kill(pool.workers[0].pid, signal.SIGKILL)
            time.sleep(0.3)
            raise RuntimeError("stop")
    except RuntimeError:
        print("stopped")
""")


def test_a_pool_whose_idle_worker_was_killed_still_stops():
    """A worker killed while it waits for a task: stopping the pool must not wait for it
    (multiprocessing.Pool's terminate did, forever, on the task queue's lock it kept)."""
    done = subprocess.run([sys.executable, "-c", _KILLED_IDLE], capture_output=True, text=True,
                          timeout=60, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert done.returncode == 0 and done.stdout.strip() == "stopped", done.stderr


def _started(item: tuple[str, int]) -> int:
    """Leave a file named after the item in its folder, then return the item's number."""
    folder, i = item
    with open(os.path.join(folder, str(i)), "w"):
        pass
    return i


def test_a_worker_gets_its_next_task_before_its_value_is_handed_over(tmp_path):
    """While the caller still holds the first value, the one worker is already on the second
    item (its file appears); waited for up to 60 s, so a loaded machine is no failure."""
    with worker_pool(1) as pool:
        values = pool.imap_unordered(_started, [(str(tmp_path), i) for i in range(3)])
        assert next(values) == 0
        deadline = time.monotonic() + 60
        while not (tmp_path / "1").exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert (tmp_path / "1").exists()
        assert list(values) == [1, 2]
