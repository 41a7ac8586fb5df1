"""§7.4 of the paper, computational runtime: Tables 3 (per objective evaluation) and 4 (per
polytope operation), the paper's beside both pipelines', with the claims drawn from them.

Both tables run on each pipeline's interior-point plans (the plan cache serves them); a plan
that failed is left out and named. Table 3 times each objective the way its pipeline
evaluates it: the paper pipeline's g_D–g_F by the paper's route (V-representation, qhull, LP
or volume, :mod:`rfp_sim.planners.objectives.paper_baseline`, pinv), its g_A–g_C and all of ours by
the CasADi function the solver calls. Table 4 times the operations with each pipeline's
polytope (paper pinv, ours exact) at its plans' nodes. Every time is the median and range of
repeated calls, wall clock and CPU (``time.process_time``), on this machine under the load
printed beside it: the tables go in the report, never into a test.
"""

from __future__ import annotations

import os

from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import node_torques
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.planners.api import planning_problem
from rfp_sim.planners.problem import PlanningProblem
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.objective_timing import CallTimes, ObjectiveTiming, time_objective
from rfp_sim.reproduce.operation_share import OPERATIONS_OF, operation_share
from rfp_sim.reproduce.paper_tables import TABLE3_OBJECTIVE_MS, TABLE4_OPERATION_US
from rfp_sim.reproduce.pipelines import Pipeline
from rfp_sim.reproduce.plans import plan_of, settings
from rfp_sim.reproduce.polytope_timing import (
    NodeCase,
    OperationTiming,
    node_results,
    time_operations,
)
from rfp_sim.reproduce.section import Context, Outcome, SectionResult, Table, Verdict

SIMPLE, POLYTOPE = ("gA", "gB", "gC"), ("gD", "gE", "gF")
#: Our operation → the paper's Table 4 row it corresponds to.
_PAPER_OPERATION = {"force polytope": "force polytope",
                    "residual force polytope": "residual force polytope",
                    "largest inscribed ball": "largest inscribed ball",
                    "largest inscribed ball, LP": "largest inscribed ball",
                    "intersection with a cone": "polytope intersection",
                    "volume of P' ∩ C": "polytope volume"}
#: claim polytope_objectives_cost: holds from this ratio with disjoint ranges, fails below
#: FAIL_RATIO or when the ranges overlap.
HOLD_RATIO, FAIL_RATIO = 10.0, 2.0
#: claim operations_explain_cost: shares of the evaluation time.
HOLD_SHARE, FAIL_SHARE = 0.5, 0.2


def evaluation_times(row: ObjectiveTiming, pipeline: Pipeline) -> CallTimes:
    """How the pipeline evaluates the objective: the paper's route for the paper pipeline's
    g_D–g_F, CasADi otherwise."""
    if pipeline.finite_differences and row.objective in POLYTOPE and row.paper_route:
        return row.paper_route
    return row.casadi


def cost_outcome(simple_max_ms: float, simple_median_ms: float, polytope_min_ms: float,
                 polytope_median_ms: float) -> Outcome:
    """polytope_objectives_cost: the medians' ratio and whether the ranges overlap."""
    ratio = polytope_median_ms / simple_median_ms
    overlap = polytope_min_ms <= simple_max_ms
    if overlap or ratio < FAIL_RATIO:
        return "fails"
    return "holds" if ratio >= HOLD_RATIO else "partly"


def share_outcome(shares: list[float]) -> Outcome:
    """operations_explain_cost: holds if every share ≥ 0.5, fails if every share < 0.2."""
    if not shares:
        return "not run"
    if all(s >= HOLD_SHARE for s in shares):
        return "holds"
    return "fails" if all(s < FAIL_SHARE for s in shares) else "partly"


def _objective_table(rows: list[tuple[Pipeline, ObjectiveTiming]]) -> Table:
    body = []
    for pipeline, r in rows:
        t = evaluation_times(r, pipeline)
        paper = TABLE3_OBJECTIVE_MS.get(r.objective)
        route = "paper's route" if t is r.paper_route else "CasADi"
        body.append((pipeline.name, r.objective, r.payload_kg, route, t.cpu_median_ms,
                     t.cpu_min_ms, t.cpu_max_ms, t.wall_median_ms, t.samples,
                     paper.mean if paper else None, paper.std if paper else None,
                     r.casadi.cpu_median_ms,
                     r.paper_route.cpu_median_ms if r.paper_route else None))
    return Table(key="table3_objective_time", title="Table 3: time to evaluate each objective "
                 "once [ms]",
                 columns=("pipeline", "objective", "payload [kg]", "as evaluated",
                          "CPU median [ms]", "CPU min [ms]", "CPU max [ms]",
                          "wall median [ms]", "samples", "paper mean [ms]", "paper std [ms]",
                          "CasADi CPU median [ms]", "paper's route CPU median [ms]"),
                 rows=tuple(body),
                 formats=("{}", "{}", "{:g}", "{}", "{:.4f}", "{:.4f}", "{:.4f}", "{:.4f}",
                          "{:d}", "{:.3f}", "{:.3f}", "{:.4f}", "{:.2f}"),
                 note="CasADi: the objective's function of the NLP variables as the solver "
                 "calls it, at the plan's x (the Python call's overhead included). The paper's "
                 "route: V-rep → qhull → LP (or volume) summed over the nodes, with the "
                 "pipeline's polytope. Paper: Table 3, mean ± std of 10 samples (Julia, i7-6700K).")


def _operation_table(rows: list[tuple[str, OperationTiming]], nodes: dict[str, int]) -> Table:
    body = tuple((name, r.operation, r.method, r.median_us, r.min_us, r.max_us,
                  r.cpu_median_us, r.samples, r.errors,
                  TABLE4_OPERATION_US[_PAPER_OPERATION[r.operation]].mean,
                  TABLE4_OPERATION_US[_PAPER_OPERATION[r.operation]].std) for name, r in rows)
    return Table(key="table4_polytope_operations", title="Table 4: polytope operations [µs]",
                 columns=("pipeline", "operation", "method", "median [µs]", "min [µs]",
                          "max [µs]", "CPU median [µs]", "samples", "errors", "paper [µs]",
                          "paper std [µs]"), rows=body,
                 formats=("{}", "{}", "{}", "{:.1f}", "{:.1f}", "{:.1f}", "{:.1f}", "{}", "{}",
                          "{:g}", "{:g}"),
                 note="On the EE Jacobians and node torques of the pipeline's plans ("
                 + ", ".join(f"{n}: {k} nodes" for n, k in nodes.items()) + "); one sample "
                 "per call, median and range over nodes × repeats; errors are calls that met "
                 "a flat or unbounded set. Paper: Table 4 (its intersection and volume are of "
                 "V-polytopes by the double description method).")


def _cost_verdict(pipeline: Pipeline, rows: list[ObjectiveTiming]) -> Verdict:
    times = {r.objective: evaluation_times(r, pipeline) for r in rows}
    simple = [times[o] for o in SIMPLE if o in times]
    slow = [times[o] for o in POLYTOPE if o in times]
    if not simple or not slow:
        return Verdict(CLAIMS["polytope_objectives_cost"], "not run", "objectives missing",
                       key="polytope_objectives_cost", pipeline=pipeline.name)
    worst = max(simple, key=lambda t: t.cpu_median_ms)
    best = min(slow, key=lambda t: t.cpu_median_ms)
    simple_max, slow_min = max(t.cpu_max_ms for t in simple), min(t.cpu_min_ms for t in slow)
    outcome = cost_outcome(simple_max, worst.cpu_median_ms, slow_min, best.cpu_median_ms)
    ratio = best.cpu_median_ms / worst.cpu_median_ms
    paper = (min(TABLE3_OBJECTIVE_MS[o].mean for o in POLYTOPE)
             / max(TABLE3_OBJECTIVE_MS[o].mean for o in SIMPLE))
    return Verdict(CLAIMS["polytope_objectives_cost"], outcome,
                   f"fastest polytope objective {best.cpu_median_ms:.3g} ms against slowest "
                   f"simple one {worst.cpu_median_ms:.3g} ms (CPU medians): {ratio:.3g}×; "
                   f"ranges {'disjoint' if slow_min > simple_max else 'overlap'} (paper, "
                   f"Table 3: {paper:.0f}×)", key="polytope_objectives_cost",
                   pipeline=pipeline.name, here=f"{ratio:.3g}×", paper=f"{paper:.0f}×")


def _share_verdict(pipeline: Pipeline,
                   own_plans: dict[str, tuple[PlanningProblem, Robot, Trajectory]],
                   rounds: int) -> Verdict:
    """operations_explain_cost: each polytope objective's share at its own plan
    (:func:`~.operation_share.operation_share`)."""
    shares, parts = [], []
    for objective in OPERATIONS_OF:
        if objective not in own_plans:
            continue
        share = operation_share(*own_plans[objective], rounds)
        shares.append(share)
        parts.append(f"{objective} {100 * share:.0f} %")
    return Verdict(CLAIMS["operations_explain_cost"], share_outcome(shares),
                   "share of the paper's route's evaluation time taken by the Table 4 "
                   "operations it is made of, each timed one call at a time at every node of "
                   f"the same plan, interleaved with the evaluation (CPU, median of {rounds} "
                   "rounds; the operations are the route's own work, so about 100 % up to "
                   "timing noise): " + ", ".join(parts), key="operations_explain_cost",
                   pipeline=pipeline.name, here=", ".join(parts),
                   paper="the operations are the reason")


def section(ctx: Context) -> SectionResult:
    """§7.4: time the objectives at each plan and the polytope operations at its nodes."""
    cfg = settings(ctx.quick)
    pipelines = cfg.pipelines()
    objective_rows: list[tuple[Pipeline, ObjectiveTiming]] = []
    op_rows: list[tuple[str, OperationTiming]] = []
    node_counts: dict[str, int] = {}
    missing: list[str] = []
    data: dict = {"operations": [], "nodes": []}
    loads = [os.getloadavg()[0]]
    verdicts = []
    for pipeline in pipelines:
        cases: list[NodeCase] = []
        own_plans: dict[str, tuple[PlanningProblem, Robot, Trajectory]] = {}
        limits = None
        mine: list[ObjectiveTiming] = []
        for kg in cfg.payloads_kg[:1]:  # the paper's Table 3 has one row per objective
            robot = Robot.load(ctx.robot, payload_kg=kg)
            limits = robot.limits.tau_min, robot.limits.tau_max
            for objective in cfg.objectives:
                ctx.progress(f"§7.4: timing {objective} ({pipeline.name}), {kg:g} kg")
                try:
                    traj = plan_of(robot, objective, pipeline, cfg.intervals,
                                   use_cache=ctx.use_cache, cone=cfg.gf_direction)
                except RfpSimError:
                    missing.append(f"{pipeline.name} {objective} {kg:g} kg")
                    continue
                name = pipeline.objective(objective)
                kwargs = {"intervals": cfg.intervals,
                          **pipeline.plan_kwargs(name, "ipopt"), "baseline": None,
                          **(cfg.gf_direction.plan_kwargs() if name == "gF" else {})}
                _, problem = planning_problem(robot, name, **kwargs)
                row = time_objective(problem, robot, traj, cfg.objective_repeats)
                mine.append(row._replace(objective=objective))
                tau = node_torques(traj, robot)  # (M, n)
                cases += [NodeCase(f"{pipeline.name} {objective} {kg:g} kg k={k}", J, tau[k])
                          for k, J in enumerate(robot.ee_jacobians(traj.q))]
                if objective in OPERATIONS_OF:
                    own_plans[objective] = (problem, robot, traj)
        objective_rows += [(pipeline, r) for r in mine]
        loads.append(os.getloadavg()[0])
        if cases and limits is not None:
            ctx.progress(f"§7.4: polytope operations on {len(cases)} nodes ({pipeline.name})")
            ops = time_operations(cases, *limits, cfg.operation_repeats,
                                  methods=(pipeline.polytope,))
            op_rows += [(pipeline.name, r) for r in ops]
            node_counts[pipeline.name] = len(cases)
            data["operations"] += [{"pipeline": pipeline.name, **r._asdict()} for r in ops]
            data["nodes"] += node_results(cases, *limits)
            verdicts.append(_cost_verdict(pipeline, mine))
            if pipeline.name == "paper":  # the paper's route is the paper pipeline's
                verdicts.append(_share_verdict(pipeline, own_plans, cfg.objective_repeats))
        loads.append(os.getloadavg()[0])
    tables = [_objective_table(objective_rows)]
    if op_rows:
        tables.append(_operation_table(op_rows, node_counts))
    data["objectives"] = [{"pipeline": p.name, **r._asdict()} for p, r in objective_rows]
    text = (f"Plans: each pipeline's interior-point plans without payload (N = {cfg.intervals}"
            f"); objective evaluations repeated {cfg.objective_repeats} times, each polytope "
            f"operation {cfg.operation_repeats} times per node"
            + (" (`--quick`)" if ctx.quick else "") + "."
            + (f" Not timed (their plan failed): {', '.join(missing)}." if missing else "")
            + f" Load average (1 min) while timing: {min(loads):.1f}–{max(loads):.1f}. Times "
            "on this machine, not the paper's i7-6700K: compare ratios between rows, not "
            "milliseconds.")
    return SectionResult(key="timings", title="§7.4 Computational runtime (Tables 3–4)",
                         text=text, tables=tuple(tables), data=data, verdicts=tuple(verdicts))
