"""The report's §7.1 section on a small configuration: its tables carry the plans' own counters,
Fig. 6's history ends at the plan's objective (Σ τᵀτ recomputed from the torques), a failed
solve is a row with its status, and the recording callback still stops on a signal."""

from __future__ import annotations

import numpy as np
import pytest

import planners.solve.progress as progress
from planners import plan
from planners.cache import cached_plan
from rfp_sim.errors import PlanningFailed
from rfp_sim.reproduce.section import Context
from rfp_sim.reproduce.solver_runs import SolverSettings
from rfp_sim.reproduce.solvers import section

SMALL = SolverSettings(intervals=3, payloads_kg=(0.0,), objectives=("gA",),
                       solvers=("ipopt", "sqp"), max_iter=300, paper_objectives=("gD",),
                       paper_solvers=("ipopt",), paper_max_iter=3)


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """The section on SMALL, its plan cache and figures in a temporary folder."""
    root = tmp_path_factory.mktemp("solvers")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_CACHE_HOME", str(root / "cache"))
        ctx = Context(out_dir=root, quick=True, robot="kuka_lwr4")
        yield section(ctx, settings=SMALL), ctx


def _rows(table) -> list[dict]:
    return [dict(zip(table.columns, row, strict=True)) for row in table.rows]


def test_runs_table_holds_the_plans_own_counters_and_history(result, lwr, monkeypatch):
    res, ctx = result
    runs = {(r["solver"], r["derivatives"], r["objective"]): r
            for r in _rows(next(t for t in res.tables if t.key == "solver_runs"))}
    history = {(h["solver"], h["derivatives"], h["objective"]): h for h in res.data["history"]}
    monkeypatch.setenv("XDG_CACHE_HOME", str(ctx.out_dir / "cache"))
    for solver in ("ipopt", "sqp"):
        row = runs[(solver, "exact", "gA")]
        # the cached plan, read back from its file (no new solve: the cache holds it)
        traj = cached_plan(lwr, "gA", intervals=3, solver=solver, max_iter=300, history=True,
                           torque_headroom=0.0, range_headroom_rad=0.0)  # as the section
        assert row["converged"] and row["iterations"] == traj.meta.iterations
        assert row["f evals"] == traj.meta.n_evals["f"]
        assert row["solve [s]"] == traj.meta.solve_time_s
        curve = history[(solver, "exact", "gA")]
        assert len(curve["objective_value"]) == row["iterations"] + row["attempts"]
        assert curve["objective_value"][-1] == pytest.approx(float(np.sum(traj.tau ** 2)),
                                                             rel=1e-6)
        assert curve["objective_value"][-1] == pytest.approx(row["objective value"], rel=1e-6)
        assert curve["infeasibility"][-1] <= 1e-7


def test_a_failed_solve_is_a_row_with_its_status(result):
    res, _ = result
    table1 = next(t for t in res.tables if t.key == "table1_solve_time")
    paper_row = next(r for r in _rows(table1) if r["derivatives"] == "paper")
    assert paper_row["failed"] == "gD: Maximum_Iterations_Exceeded"
    assert paper_row["gD ours"] is not None and paper_row["gA ours"] is None
    run = next(r for r in res.data["runs"] if r["derivatives"] == "paper")
    assert not run["success"] and run["iterations"] == 3
    curve = next(h for h in res.data["history"] if h["derivatives"] == "paper")
    assert len(curve["objective_value"]) == 3 + 1


def test_a_rerun_solves_nothing_and_reports_the_failure_again(result, monkeypatch):
    """The failed paper-mode solve is remembered by the cache: the re-run's rows (status,
    iterations, history) are the first run's, with no solve."""
    import planners.cache as plan_cache

    res, ctx = result
    monkeypatch.setenv("XDG_CACHE_HOME", str(ctx.out_dir / "cache"))
    solves: list[str] = []
    real = plan_cache.solve
    monkeypatch.setattr(plan_cache, "solve",
                        lambda problem, robot, **kw: solves.append(problem.objective)
                        or real(problem, robot, **kw))
    again = section(ctx, settings=SMALL)
    assert solves == []
    before, after = ({(r["solver"], r["derivatives"], r["objective"]): (r["status"],
                      r["iterations"], r["success"]) for r in x.data["runs"]}
                     for x in (res, again))
    assert after == before and not after[("ipopt", "paper", "gD")][2]


def test_figure_and_verdicts(result):
    res, ctx = result
    assert res.figures == ("fig6_convergence.png",)
    assert (ctx.out_dir / res.figures[0]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    outcomes = {v.claim.split(" (")[0]: v.outcome for v in res.verdicts}
    assert set(outcomes.values()) <= {"holds", "partly", "fails"}


def test_the_recording_callback_still_stops_on_a_signal(lwr, monkeypatch):
    """A signal pending after the third iterate ends the solve there, history and all."""
    calls = {"n": 0}

    def pending() -> bool:
        calls["n"] += 1
        return calls["n"] > 5  # eval asks twice per iterate: iterates 0, 1, 2 are recorded

    monkeypatch.setattr(progress, "signal_pending", pending)
    with pytest.raises(PlanningFailed) as caught:
        plan(lwr, "gA", intervals=3, history=True)
    stats = caught.value.stats
    assert stats["status"] == "User_Requested_Stop"
    assert len(stats["history"]["objective"]) == 3
