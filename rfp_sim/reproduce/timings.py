"""§7.4 of the paper, computational runtime: Tables 3 (per objective evaluation) and 4 (per
polytope operation), ours beside the paper's.

Both run on the interior-point plans of the §7.1 section (:mod:`~rfp_sim.reproduce.
solver_runs`, same problems, so the plan cache serves them); a plan that failed is left out
and named. Timings are wall-clock on this machine, single process, and vary with its load:
they go in the report, never into a test.
"""

from __future__ import annotations

from dataclasses import dataclass

from planners.api import planning_problem
from rfp_sim.errors import PlanningFailed
from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import node_torques
from rfp_sim.reproduce.objective_timing import ObjectiveTiming, time_objective
from rfp_sim.reproduce.paper_tables import TABLE3_OBJECTIVE_MS, TABLE4_OPERATION_US
from rfp_sim.reproduce.polytope_timing import (
    NodeCase,
    OperationTiming,
    node_results,
    time_operations,
)
from rfp_sim.reproduce.section import Context, SectionResult, Table
from rfp_sim.reproduce.solver_runs import FULL, QUICK, SolverSettings, section_plan

#: Our operation → the paper's Table 4 row it corresponds to.
_PAPER_OPERATION = {"force polytope": "force polytope",
                    "residual force polytope": "residual force polytope",
                    "largest inscribed ball": "largest inscribed ball",
                    "largest inscribed ball, LP": "largest inscribed ball",
                    "intersection with a cone": "polytope intersection",
                    "volume of P' ∩ C": "polytope volume"}


@dataclass(frozen=True)
class TimingSettings:
    plans: SolverSettings  # whose interior-point plans are timed
    objective_repeats: int
    operation_repeats: int  # per node and operation


FULL_TIMINGS = TimingSettings(FULL, objective_repeats=20, operation_repeats=10)
QUICK_TIMINGS = TimingSettings(QUICK, objective_repeats=5, operation_repeats=3)


def _objective_table(rows: list[ObjectiveTiming]) -> Table:
    columns = ("objective", "payload [kg]", "CasADi evaluates", "CasADi [ms]",
               "CasADi std [ms]", "pipeline [ms]", "pipeline std [ms]", "paper [ms]",
               "paper std [ms]")
    body = tuple((r.objective, r.payload_kg, r.evaluated, r.casadi_mean_ms, r.casadi_std_ms,
                  r.pipeline_mean_ms, r.pipeline_std_ms,
                  *((TABLE3_OBJECTIVE_MS[r.objective].mean, TABLE3_OBJECTIVE_MS[r.objective].std)
                    if r.objective in TABLE3_OBJECTIVE_MS else (None, None)))
                 for r in rows)
    return Table(key="table3_objective_time", title="Table 3: time to evaluate each objective "
                 "once [ms]", columns=columns, rows=body,
                 formats=("{}", "{:g}", "{}", "{:.4f}", "{:.4f}", "{:.2f}", "{:.2f}", "{:.3f}",
                          "{:.3f}"),
                 note="CasADi: the objective's function of the NLP variables as the solver "
                 "calls it, at the plan's x (a Python call adds ~10 µs). Pipeline: the paper's "
                 "V-rep → qhull → LP (or volume) route summed over the nodes. Paper: Table 3, "
                 "mean ± std of 10 samples (Julia, i7-6700K).")


def _operation_table(rows: list[OperationTiming], nodes: int) -> Table:
    columns = ("operation", "method", "ours [µs]", "ours std [µs]", "samples", "errors",
               "paper [µs]", "paper std [µs]")
    body = tuple((r.operation, r.method, r.mean_us, r.std_us, r.samples, r.errors,
                  TABLE4_OPERATION_US[_PAPER_OPERATION[r.operation]].mean,
                  TABLE4_OPERATION_US[_PAPER_OPERATION[r.operation]].std) for r in rows)
    return Table(key="table4_polytope_operations", title="Table 4: polytope operations [µs]",
                 columns=columns, rows=body,
                 formats=("{}", "{}", "{:.1f}", "{:.1f}", "{}", "{}", "{:g}", "{:g}"),
                 note=f"On the EE Jacobians and node torques of {nodes} plan nodes; one sample "
                 "per call, mean ± std over nodes × repeats; errors are calls that met a flat "
                 "or unbounded set. Paper: Table 4 (its intersection and volume are of "
                 "V-polytopes by the double description method).")


def section(ctx: Context, settings: TimingSettings | None = None) -> SectionResult:
    """§7.4: time the objectives at each plan and the polytope operations at its nodes."""
    settings = settings or (QUICK_TIMINGS if ctx.quick else FULL_TIMINGS)
    plans = settings.plans
    objective_rows: list[ObjectiveTiming] = []
    cases: list[NodeCase] = []
    missing: list[str] = []
    limits = None
    for kg in plans.payloads_kg:
        robot = Robot.load(ctx.robot, payload=kg)
        limits = robot.limits.tau_min, robot.limits.tau_max
        for objective in plans.objectives:
            ctx.progress(f"§7.4: timing {objective}, {kg:g} kg")
            try:
                traj = section_plan(robot, objective, "ipopt", "exact", plans,
                                    use_cache=ctx.use_cache)
            except PlanningFailed:
                missing.append(f"{objective} {kg:g} kg")
                continue
            _, problem = planning_problem(robot, objective, intervals=plans.intervals,
                                          solver="ipopt", max_iter=plans.max_iter)
            objective_rows.append(time_objective(problem, robot, traj,
                                                 settings.objective_repeats))
            tau = node_torques(traj, robot)  # (M, n)
            cases += [NodeCase(f"{objective} {kg:g} kg k={k}", robot.ee_jacobian(q), tau[k])
                      for k, q in enumerate(traj.q)]
    tables = [_objective_table(objective_rows)]
    data: dict = {"objectives": [r._asdict() for r in objective_rows], "missing": missing}
    if cases and limits is not None:
        ctx.progress(f"§7.4: polytope operations on {len(cases)} nodes")
        operations = time_operations(cases, *limits, settings.operation_repeats)
        tables.append(_operation_table(operations, len(cases)))
        data["operations"] = [r._asdict() for r in operations]
        data["nodes"] = node_results(cases, *limits)
    text = (f"Plans: the interior-point plans of §7.1 ({plans.describe()}); objective "
            f"evaluations repeated {settings.objective_repeats} times, each polytope operation "
            f"{settings.operation_repeats} times per node"
            + (" (`--quick`)" if ctx.quick else "") + "."
            + (f" Not timed (their plan failed): {', '.join(missing)}." if missing else "")
            + " Wall-clock times on this machine under its current load, not the paper's "
            "i7-6700K: compare ratios between rows, not seconds.")
    return SectionResult(key="timings", title="§7.4 Computational runtime (Tables 3–4)",
                         text=text, tables=tuple(tables), data=data)
