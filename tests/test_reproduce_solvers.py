"""The report's §7.1 section on a small configuration: its tables carry the plans' own counters
and the stored timing samples, Fig. 6's history ends at the plan's objective (Σ τᵀτ
recomputed from the torques), a failed solve is a row with its status, the verdicts follow
from the tables by their rules, and the recording callback still stops on a signal."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

import rfp_sim.planners.solve.progress as progress
import rfp_sim.reproduce.solve_timing as solve_timing
import rfp_sim.reproduce.solver_runs as solver_runs
import rfp_sim.reproduce.solvers as solvers
from rfp_sim.errors import PlanningFailed
from rfp_sim.planners import plan
from rfp_sim.planners.cache import cached_plan
from rfp_sim.reproduce import plans
from rfp_sim.reproduce.pipelines import PAPER
from rfp_sim.reproduce.rules import count_rule
from rfp_sim.reproduce.section import Context

SMALL = replace(plans.QUICK, intervals=3, objectives=("gA", "gD"), payloads_kg=(0.0,),
                solvers=("ipopt", "sqp"), solve_repeats=3, solve_budget_cpu_s=60.0,
                paper_finite_differences=True)
#: the paper pipeline stopped after 3 iterations: its finite-difference g_D fails
PAPER_CAPPED = replace(PAPER, max_iter=3)
REAL_PIPELINES = solver_runs.solver_pipelines


def _pipelines(cfg):
    return PAPER_CAPPED, REAL_PIPELINES(cfg)[1]


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """The section on SMALL, its plan cache and figures in a temporary folder."""
    root = tmp_path_factory.mktemp("solvers")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_CACHE_HOME", str(root / "cache"))
        mp.setattr(plans, "QUICK", SMALL)
        for module in (solver_runs, solvers):
            mp.setattr(module, "solver_pipelines", _pipelines)
        ctx = Context(out_dir=root, quick=True, robot="kuka_lwr4")
        yield solvers.section(ctx), ctx, mp


def _rows(table) -> list[dict]:
    return [dict(zip(table.columns, row, strict=True)) for row in table.rows]


def _table(res, key):
    return next(t for t in res.tables if t.key == key)


def test_runs_table_holds_the_plans_own_counters_and_history(result, lwr):
    res, _, _ = result
    runs = {(r["pipeline"], r["solver"], r["objective"]): r
            for r in _rows(_table(res, "solver_runs"))}
    history = {(h["pipeline"], h["solver"], h["objective"]): h for h in res.data["history"]}
    _, ours = _pipelines(SMALL)
    for solver in ("ipopt", "sqp"):
        row = runs[("ours", solver, "gA")]
        # the cached plan, read back from its file (no new solve: the cache holds it)
        traj = cached_plan(lwr, "gA", history=True, remember_failure=True, intervals=3,
                           **ours.plan_kwargs("gA", solver))
        assert row["converged"] and row["iterations"] == traj.meta.iterations
        assert row["f evals"] == traj.meta.n_evals["f"]
        assert row["solver wall [s]"] == traj.meta.solve_time_s
        curve = history[("ours", solver, "gA")]
        assert len(curve["objective_value"]) == row["iterations"] + row["attempts"]
        assert curve["objective_value"][-1] == pytest.approx(float(np.sum(traj.tau ** 2)),
                                                             rel=1e-6)
        assert curve["objective_value"][-1] == pytest.approx(row["objective value"], rel=1e-6)
        assert curve["infeasibility"][-1] <= 1e-7


def test_table1_is_the_median_and_range_of_the_stored_samples(result, lwr):
    """Each Table 1 cell is the median / min / max of the samples stored beside the plan
    cache, read back independently; every cheap problem was timed solve_repeats times."""
    res, _, _ = result
    rows = _rows(_table(res, "table1_solve_time"))
    _, ours = _pipelines(SMALL)
    for solver in ("ipopt", "sqp"):
        from rfp_sim.planners.api import planning_problem

        _, problem = planning_problem(lwr, "gA", intervals=3, **ours.plan_kwargs("gA", solver))
        stored = json.loads(solve_timing.timing_path(lwr, problem).read_text())["samples"]
        cpu = [s["cpu_s"] for s in stored]
        assert len(cpu) == SMALL.solve_repeats
        row = next(r for r in rows if (r["solver"], r["objective"]) == (solver, "gA"))
        assert row["ours: CPU median [s]"] == pytest.approx(float(np.median(cpu)))
        assert row["ours: CPU min [s]"] == min(cpu) and row["ours: CPU max [s]"] == max(cpu)
        assert row["ours: samples"] == SMALL.solve_repeats


def test_a_failed_solve_is_a_row_with_its_status_and_fd_sqp_is_left_out(result):
    res, _, _ = result
    runs = [r for r in res.data["runs"] if r["pipeline"] == "paper"]
    gd = next(r for r in runs if r["objective"] == "gD")
    assert not gd["success"] and gd["status"] == "Maximum_Iterations_Exceeded"
    assert gd["iterations"] == 3 and gd["pipeline_calls"] > 0
    assert not any(r["solver"] == "sqp" and r["objective"] == "gD" for r in runs)
    assert "Not run: paper pipeline, sqp, gD, gE, gF" in res.text
    curve = next(h for h in res.data["history"] if h["pipeline"] == "paper"
                 and h["objective"] == "gD")
    assert len(curve["objective_value"]) == 3 + 1


def test_verdicts_follow_from_the_table_by_their_rules(result):
    res, _, _ = result
    runs = _rows(_table(res, "solver_runs"))
    for pipeline in ("paper", "ours"):
        mine = {(r["solver"], r["objective"]): r for r in runs if r["pipeline"] == pipeline}
        pairs = [(mine["ipopt", o], mine["sqp", o]) for o in SMALL.objectives
                 if ("sqp", o) in mine and mine["ipopt", o]["converged"]
                 and mine["sqp", o]["converged"]]
        fewer = sum(ip["iterations"] < sqp["iterations"] for ip, sqp in pairs)
        verdict = next(v for v in res.verdicts
                       if v.key == "ip_fewer_iterations" and v.pipeline == pipeline)
        assert verdict.outcome == count_rule(fewer, len(pairs))


def test_a_rerun_solves_nothing_and_reports_the_same(result, monkeypatch):
    """Plans, failures and timing samples are all stored: the re-run solves nothing."""
    import rfp_sim.planners.cache as plan_cache

    res, ctx, _ = result
    solves: list[str] = []
    for module in (plan_cache, solve_timing):
        real = module.solve
        monkeypatch.setattr(module, "solve", lambda problem, robot, _real=real, **kw:
                            solves.append(problem.objective) or _real(problem, robot, **kw))
    again = solvers.section(ctx)
    assert solves == []
    assert again.data["runs"] == res.data["runs"]


def test_figure_and_verdicts(result):
    res, ctx, _ = result
    assert res.figures == ("fig6_convergence.png",)
    assert (ctx.out_dir / res.figures[0]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert {v.outcome for v in res.verdicts} <= {"holds", "partly", "fails", "not run"}
    assert {v.pipeline for v in res.verdicts} == {"paper", "ours"}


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


def _run(objective: str, kg: float, cpu: list[float]) -> solver_runs.Run:
    """An interior-point run whose solves took ``cpu`` [s] (one or more samples)."""
    t = solve_timing.Spread(len(cpu), float(np.median(cpu)), min(cpu), max(cpu),
                            float(np.median(cpu)), min(cpu), max(cpu), 1.0, 1.0)
    return solver_runs.Run("paper", kg, "ipopt", objective, "Solve_Succeeded", True, 10, 1,
                           None, None, None, None, None, None, None, None, t)


def test_same_speed_counts_once_timed_ratios_and_names_them():
    """gE/gD = 3.06 and gF/gD = 0.8 rest on solves timed once: counted as measured (1 of 2
    within 3×, by the count rule), named as timed once, with the repeated g_A solves' spread
    (1.2 / 1.0) beside them; with every solve repeated nothing is named."""
    runs = [_run("gA", 0.0, [1.0, 1.1, 1.2]), _run("gD", 0.0, [240.0]),
            _run("gE", 0.0, [734.4]), _run("gF", 0.0, [192.0])]
    assert solvers.timing_spread(runs) == pytest.approx(1.2)
    verdict = solvers._same_speed(runs, "paper")
    assert verdict.outcome == count_rule(1, 2)
    named = verdict.evidence.split("from solves timed once:")[1]
    assert "gE/gD 0 kg" in named and "gF/gD 0 kg" in named and "1.20×" in named
    repeated = [_run("gA", 0.0, [1.0, 1.1, 1.2]), _run("gD", 0.0, [240.0, 250.0]),
                _run("gE", 0.0, [734.4, 740.0]), _run("gF", 0.0, [192.0, 200.0])]
    decided = solvers._same_speed(repeated, "paper")
    assert "timed once" not in decided.evidence and decided.outcome == count_rule(1, 2)
