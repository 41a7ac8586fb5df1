"""The plan cache: reuse on the same problem only, corrupt entries replaced, unusable folders
skipped with one warning. The solver is replaced by a counter returning a hand-made plan, so
these tests check the cache's logic, not the planner."""

from __future__ import annotations

import dataclasses
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from helpers.trajectories import min_jerk

import rfp_sim.planners.cache as cache
from rfp_sim.errors import RfpSimWarning
from rfp_sim.plan.meta import PlanMeta


@pytest.fixture
def solves(monkeypatch, tmp_path, lwr) -> list:
    """Every problem the (fake) solver was asked to solve, in order; cache in ``tmp_path``."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setattr(cache, "_warned", set())
    calls: list = []

    def fake_solve(problem, robot, *, warm_start=None, progress=False, history=False):
        calls.append(problem)
        traj = min_jerk(robot)
        if history:  # what planners.solve.single adds: one row per iterate
            meta = {**traj.meta.to_json(), "history": {
                "objective": [2.0, 1.0], "infeasibility": [0.1, 0.0], "attempt": [0, 0]}}
            traj = dataclasses.replace(traj, meta=PlanMeta.from_json(meta))
        return traj

    monkeypatch.setattr(cache, "solve", fake_solve)
    return calls


def test_same_problem_is_reused_and_a_changed_field_is_not(solves, lwr):
    first = cache.cached_plan(lwr, "gA", smoothing=0.1)
    again = cache.cached_plan(lwr, "gA", smoothing=0.1)
    assert len(solves) == 1
    np.testing.assert_array_equal(again.q, first.q)
    np.testing.assert_array_equal(again.tau, first.tau)
    cache.cached_plan(lwr, "gA", smoothing=0.2)      # any field of the problem is in the key
    cache.cached_plan(lwr, "gA", smoothing=0.1, use_cache=False)  # asked to plan again
    assert [p.smoothing for p in solves] == [0.1, 0.2, 0.1]
    assert len(list(cache.cache_dir().glob("*.npz"))) == 2


def test_history_is_not_in_the_key_but_an_entry_without_it_is_planned_again(solves, lwr):
    cache.cached_plan(lwr, "gA")                       # stored without the iterations
    recorded = cache.cached_plan(lwr, "gA", history=True)
    assert len(solves) == 2 and recorded.meta.history is not None
    assert cache.cached_plan(lwr, "gA").meta.history == recorded.meta.history  # replaced
    assert cache.cached_plan(lwr, "gA", history=True).meta.history == recorded.meta.history
    assert len(solves) == 2
    assert len(list(cache.cache_dir().glob("*.npz"))) == 1


def test_other_payload_is_another_entry(solves, lwr, lwr_payload):
    cache.cached_plan(lwr, "gA")
    cache.cached_plan(lwr_payload, "gA")
    assert len(solves) == 2


@pytest.mark.parametrize("damage", ["garbage", "truncated"])
def test_corrupt_entry_is_replaced(solves, lwr, damage):
    cache.cached_plan(lwr, "gA")
    (path,) = cache.cache_dir().glob("*.npz")
    data = path.read_bytes()
    path.write_bytes(b"not an npz" if damage == "garbage" else data[: len(data) // 3])
    traj = cache.cached_plan(lwr, "gA")
    assert len(solves) == 2
    assert path.read_bytes() == data  # the same plan written again, loadable
    cache.cached_plan(lwr, "gA")
    assert len(solves) == 2
    assert traj.nq == lwr.nq


def _two_plans_warn_once(solves, lwr) -> None:
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        cache.cached_plan(lwr, "gA")
        cache.cached_plan(lwr, "gE")
    assert len(solves) == 2
    said = [str(w.message) for w in seen if issubclass(w.category, RfpSimWarning)]
    assert len(said) == 1 and said[0].startswith("plan cache ") and "planning without it" in \
        said[0]


def test_file_in_place_of_the_cache_folder_warns_once_and_plans(solves, lwr, tmp_path,
                                                                 monkeypatch):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("x")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    _two_plans_warn_once(solves, lwr)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes to read-only folders")
def test_read_only_cache_folder_warns_once_and_plans(solves, lwr):
    folder = cache.cache_dir()
    folder.mkdir(parents=True)
    folder.chmod(0o555)
    try:
        _two_plans_warn_once(solves, lwr)
    finally:
        folder.chmod(0o755)


def test_a_remembered_failure_is_replayed_without_solving(monkeypatch, tmp_path, lwr):
    """With remember_failure a failed solve's last iterate is stored, the next call raises the
    same failure from it without solving, use_cache=False solves again, and a call without
    remember_failure never sees it."""
    from rfp_sim.errors import PlanningFailed

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    calls: list = []

    def failing_solve(problem, robot, *, warm_start=None, progress=False, history=False):
        calls.append(problem)
        traj = min_jerk(robot)
        meta = {**traj.meta.to_json(), "failed": True, "status": "Maximum_Iterations_Exceeded",
                "iterations": 7}
        last = dataclasses.replace(traj, meta=PlanMeta.from_json(meta))
        raise PlanningFailed("did not converge", problem=problem, stats={"trajectory": last})

    monkeypatch.setattr(cache, "solve", failing_solve)
    with pytest.raises(PlanningFailed, match="did not converge"):
        cache.cached_plan(lwr, "gA", remember_failure=True)
    with pytest.raises(PlanningFailed, match="Maximum_Iterations_Exceeded after 7 iterations "
                                             r"\(a failure remembered") as err:
        cache.cached_plan(lwr, "gA", remember_failure=True)
    assert len(calls) == 1
    replayed = err.value.stats["trajectory"]
    assert replayed.meta.status == "Maximum_Iterations_Exceeded" and replayed.meta.failed
    assert [p.name.endswith(".failed.npz") for p in cache.cache_dir().glob("*.npz")] == [True]
    for kwargs in ({"remember_failure": True, "use_cache": False}, {}):
        with pytest.raises(PlanningFailed, match="did not converge"):
            cache.cached_plan(lwr, "gA", **kwargs)
    assert len(calls) == 3


def test_the_key_follows_the_planning_code(lwr, tmp_path, monkeypatch):
    """The key holds a digest of the planning code's sources: editing a .py file changes the
    digest (other files do not), and a changed digest changes the key."""
    import rfp_sim.planners.cache as cache
    from rfp_sim.planners.api import planning_problem

    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "a.py").write_text("X = 1\n")
    (package / "sub" / "b.py").write_text("Y = 2\n")
    first = cache.source_digest([package])
    (package / "notes.txt").write_text("not code")
    assert cache.source_digest([package]) == first
    (package / "sub" / "b.py").write_text("Y = 3\n")
    assert cache.source_digest([package]) != first
    _, problem = planning_problem(lwr, "gA", intervals=3)
    before = cache.cache_key(lwr, problem)
    monkeypatch.setattr(cache, "planning_code_digest", lambda: "edited")
    assert cache.cache_key(lwr, problem) != before


def test_the_key_covers_every_module_a_plan_imports_and_not_the_applications(tmp_path):
    """Every ``rfp_sim`` module that importing all of ``planners`` loads (in a fresh
    interpreter) lies under :func:`planning_code_roots`, and the report and the command line,
    which cannot change a plan, do not."""
    import subprocess
    import sys

    import rfp_sim.planners.cache as cache

    script = ("import importlib, pkgutil, sys, planners\n"
              "for m in pkgutil.walk_packages(planners.__path__, 'planners.'):\n"
              "    importlib.import_module(m.name)\n"
              "print('\\n'.join(getattr(sys.modules[n], '__file__', '') or '' for n in "
              "sorted(sys.modules) if n == 'rfp_sim' or n.startswith('rfp_sim.')))\n")
    # run outside the checkout: `python -c` puts its folder first on sys.path, which from the
    # repository root would import the source tree instead of the installed package this
    # process imported
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True, cwd=tmp_path).stdout.split()
    roots = [p.resolve() for p in cache.planning_code_roots()]
    assert out
    for path in map(Path, out):
        assert any(path.resolve() == r or r in path.resolve().parents for r in roots), path
    import rfp_sim

    base = Path(rfp_sim.__file__).parent.resolve()
    for application in ("reproduce", "cli", "study", "env"):
        assert not any(r == base / application or base / application in r.parents
                       for r in roots)
