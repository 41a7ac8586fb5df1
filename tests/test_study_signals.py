"""``rfp-sim study --workers 2`` ends in its own one line: SIGTERM (143) and Ctrl-C to the
process group (130) report the finished rows and no pool worker prints a traceback (a pool
that finishes prints nothing: tests/test_worker_pool.py)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

PLAN = Path(__file__).parent / "data" / "sim_reference_ge.npz"
EPISODES = 6


def _argv(out: Path) -> list[str]:
    """In batches of 2 episodes: 3 batches for the pool's 2 workers, so the pool is still
    running after the first rows."""
    return [sys.executable, "-m", "rfp_sim.cli", "study", "--traj", str(PLAN), "--disturbance",
            "random", "--set", "peak_max=400", "noise_std=0", "--episodes", str(EPISODES),
            "--out", str(out), "--quiet", "--workers", "2", "--batch", "2"]


def _rows(out: Path) -> int:
    path = out / "rows.jsonl"
    return sum(1 for line in path.read_text().splitlines() if line.strip()) \
        if path.is_file() else 0


def _stop_after_first_row(out: Path, sig: int, group: bool) -> subprocess.CompletedProcess:
    proc = subprocess.Popen(_argv(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None and _rows(out) < 1:
        time.sleep(0.02)
    if group:  # what a terminal's Ctrl-C does: every process of the group gets it
        import os

        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=300)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


@pytest.mark.parametrize("sig, group, code, word", [
    (signal.SIGTERM, False, 143, "terminated"),
    (signal.SIGINT, True, 130, "interrupted"),
])
def test_a_stopped_pool_study_reports_in_one_line(sig, group, code, word, tmp_path):
    out = tmp_path / "study"
    done = _stop_after_first_row(out, sig, group)
    lines = done.stderr.splitlines()
    assert done.returncode == code, done.stderr
    assert len(lines) == 1 and lines[0].startswith(f"rfp-sim study: {word}: "), done.stderr
    finished = int(lines[0].split(": ")[2].split(" of ")[0])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes_finished"] == finished == _rows(out) >= 1

