"""Studies: the same table on any backend and worker count, rows that are what `simulate`
gives for the episode's seed, resuming after a kill or Ctrl-C, and bad options."""

from __future__ import annotations

import contextlib
import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers.trajectories import min_jerk
from scipy.stats import binomtest

from rfp_sim.cli import main as cli_main
from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.specs import DisturbanceSpec
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim import simulate
from rfp_sim.sim.failure import FailureCriteria, FailureMonitor
from rfp_sim.study import run_study
from rfp_sim.study.backends import DaskBackend
from rfp_sim.study.summary import wilson_interval

PLAN = Path(__file__).parent / "data" / "sim_reference_ge.npz"
STUDY = {"disturbance": "random", "params": {"peak_max": 400.0, "noise_std": 0.0},
         "episodes": 4, "seed": 5}


@pytest.fixture(scope="module")
def plan_files(tmp_path_factory, lwr) -> list[str]:
    folder = tmp_path_factory.mktemp("plan_files")
    mj = folder / "minjerk.npz"
    min_jerk(lwr).save(mj)
    return [str(PLAN), str(mj)]


@pytest.fixture(scope="module")
def reference(plan_files, tmp_path_factory):
    """The study run uninterrupted in this process (1 worker)."""
    return run_study(trajectories=plan_files, out=tmp_path_factory.mktemp("ref"), **STUDY)


def _rows(table) -> list[dict]:
    return [{k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
            for r in table.to_pylist()]


def test_rows_are_the_simulated_episodes(reference, plan_files, lwr):
    rows = reference.to_pylist()
    assert len(rows) == 8 and [r["key"] for r in rows][:2] == ["sim_reference_ge/0/0",
                                                               "sim_reference_ge/0/1"]
    assert [r["seed"] for r in rows[:4]] == [r["seed"] for r in rows[4:]]  # paired pushes
    assert len({r["seed"] for r in rows}) == 4
    robot = lwr
    criteria = FailureCriteria()
    spec = DisturbanceSpec("random", STUDY["params"])
    for row in rows[::3]:
        traj = Trajectory.load(plan_files[0 if row["trajectory"] == "sim_reference_ge" else 1])
        push = spec.draw(np.random.default_rng(row["seed"]), traj.duration)
        log = simulate(robot, traj, default_controller(robot), push)
        failure = FailureMonitor(criteria, log.dt_s).check(log)
        assert row["failed"] == (failure is not None)
        assert row["max_err_ee_m"] == float(log.err_ee_m.max())
        assert row["min_margin_exact_n"] == float(log.margin_exact_n.min())
        assert row["saturated_pct"] == 100.0 * float(log.saturated.any(axis=1).mean())
    assert any(r["failed"] for r in rows) and not all(r["failed"] for r in rows)


def test_two_local_workers_and_a_dask_cluster_give_the_same_table(reference, plan_files, tmp_path):
    two = run_study(trajectories=plan_files, out=tmp_path / "two", workers=2, **STUDY)
    assert _rows(two) == _rows(reference)
    from rfp_sim.study import execute, make_spec

    spec = make_spec(trajectories=plan_files, **STUDY)
    dask = execute(spec, tmp_path / "dask", DaskBackend(local_workers=2))
    assert _rows(dask) == _rows(reference)
    assert _rows(pq.read_table(tmp_path / "dask" / "episodes.parquet")) == _rows(reference)


def _cli(plan_files: list[str], out: Path) -> list[str]:
    """The study of ``reference`` on the command line, in batches of 2 episodes (the rows do
    not depend on it), so that there are several batches to stop between."""
    return [sys.executable, "-m", "rfp_sim.cli", "study", "--traj", *plan_files, "--disturbance",
            "random", "--set", "peak_max=400", "noise_std=0", "--episodes", "4", "--seed", "5",
            "--out", str(out), "--quiet", "--batch", "2"]


def _finished(path: Path) -> int:
    """Complete rows in rows.jsonl (a kill can leave a line cut short)."""
    if not path.is_file():
        return 0
    count = 0
    for line in path.read_text().splitlines():
        with contextlib.suppress(ValueError):
            count += isinstance(json.loads(line), dict)
    return count


def _start_and_stop(argv: list[str], out: Path, rows: int, sig: int) -> subprocess.CompletedProcess:
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    path = out / "rows.jsonl"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if _finished(path) >= rows:
            proc.send_signal(sig)
            break
        time.sleep(0.02)
    stdout, stderr = proc.communicate(timeout=300)
    return subprocess.CompletedProcess(argv, proc.returncode, stdout, stderr)


def test_killed_and_interrupted_study_resumes_to_the_same_table(reference, plan_files, tmp_path):
    out = tmp_path / "study"
    argv = _cli(plan_files, out)
    killed = _start_and_stop(argv, out, 1, signal.SIGKILL)
    assert killed.returncode == -signal.SIGKILL
    kept = _finished(out / "rows.jsonl")
    assert 1 <= kept < 8
    stopped = _start_and_stop(argv, out, kept + 1, signal.SIGINT)
    assert stopped.returncode == 130, stopped.stderr
    lines = stopped.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rfp-sim study: interrupted: ")
    partial = pq.read_table(out / "episodes.parquet")
    finished = int(lines[0].split("interrupted: ")[1].split(" of ")[0])
    assert kept < finished == partial.num_rows < 8
    assert _rows(partial) == [r for r in _rows(reference) if r["key"] in
                              set(partial.column("key").to_pylist())]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert _finished(out / "rows.jsonl") == 8  # only the missing episodes ran
    assert _rows(pq.read_table(out / "episodes.parquet")) == _rows(reference)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] and summary["episodes_finished"] == 8


@pytest.mark.parametrize("args, words", [
    (["--disturbance", "gust"], "unknown disturbance 'gust'; valid names: none, impulse"),
    (["--disturbance", "impulse", "--traj", "missing.npz"], "'missing.npz' does not exist"),
    (["--disturbance", "impulse", "--episodes", "0"], "--episodes: must be an integer from 1"),
    (["--disturbance", "impulse", "--sweep", "peak=500:100:50"], "peak=500:100:50 is empty"),
    (["--disturbance", "impulse", "--sweep", "gain=1:2:1"], "cannot sweep 'gain'"),
    (["--disturbance", "impulse", "--set", "peak=nan"], "--set: must be a finite number"),
    (["--disturbance", "impulse", "--set", "pushes=3"], "has no parameter 'pushes'"),
])
def test_bad_options_are_one_line_and_exit_2(args, words, tmp_path, capsys):
    argv = ["study", "--out", str(tmp_path / "o"), "--quiet", *args]
    if "--traj" not in args:
        argv += ["--traj", str(PLAN)]
    try:
        code = cli_main(argv)
    except SystemExit as stop:
        code = stop.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and words in err[0], err
    assert not (tmp_path / "o" / "episodes.parquet").exists()


@pytest.mark.parametrize("failures, episodes", [(0, 10), (3, 10), (10, 10), (17, 200)])
def test_failure_rate_interval_is_wilsons(failures, episodes):
    ci = binomtest(failures, episodes).proportion_ci(0.95, method="wilson")
    assert wilson_interval(failures, episodes) == pytest.approx((ci.low, ci.high), abs=1e-12)



def test_summary_is_rewritten_while_the_study_runs(plan_files, tmp_path, monkeypatch):
    """With the summary due after every row, the summary.json that the study has written when
    it asks for row i + 1 counts the i rows it was given (episodes, failures per plan, recounted
    here from those rows) and says the study is not complete."""
    import importlib

    from rfp_sim.study import execute, make_spec
    from rfp_sim.study.backends import LocalBackend

    runner = importlib.import_module("rfp_sim.study.run_study")  # the module, not the function
    monkeypatch.setattr(runner, "SUMMARY_EVERY_S", 0.0)
    out = tmp_path / "live"
    seen: list[tuple[dict, list[dict]]] = []

    class Watched(LocalBackend):
        def results(self, tasks):
            given: list[dict] = []
            for row in super().results(tasks):
                if given:
                    seen.append((json.loads((out / "summary.json").read_text()), list(given)))
                given.append(row)
                yield row

    spec = make_spec(trajectories=plan_files, **STUDY)
    execute(spec, out, Watched(1))
    assert len(seen) == spec.task_count - 1
    for summary, given in seen:
        assert summary["episodes_finished"] == len(given) and not summary["complete"]
        for label, part in summary["per_trajectory"].items():
            mine = [r for r in given if r["trajectory"] == label]
            assert part["episodes"] == len(mine)
            assert part["failures"] == sum(r["failed"] for r in mine)
    assert json.loads((out / "summary.json").read_text())["complete"]
