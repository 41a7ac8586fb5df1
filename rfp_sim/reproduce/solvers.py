"""§7.1 of the paper, interior point against active set: Tables 1–2 and Fig. 6, ours beside
the paper's.

Ours: IPOPT (interior point) and CasADi ``sqpmethod`` + daqp (active set) on the runs of
:mod:`~rfp_sim.reproduce.solver_runs`; time is the solver's own (``solve_time_s``, the NLP's
construction excluded), function and gradient evaluations are the objective's (CasADi's
counters; ``sqpmethod`` evaluates the objective with the constraints and its gradient with the
constraint Jacobian in one call each). The paper's (Knitro) numbers are typed in from its
tables (:mod:`~rfp_sim.reproduce.paper_tables`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planners.solve.single import FEASIBILITY_TOL
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.convergence_figure import convergence_figure
from rfp_sim.reproduce.paper_tables import (
    TABLE1_SOLVE_S,
    TABLE2_FUNCTION_EVALS,
    TABLE2_GRADIENT_EVALS,
    MeanStd,
)
from rfp_sim.reproduce.section import (
    Cell,
    Context,
    Outcome,
    SectionResult,
    Table,
    Verdict,
    span,
)
from rfp_sim.reproduce.solver_runs import FULL, QUICK, Run, SolverSettings, all_runs

FIGURE = "fig6_convergence.png"
SIMPLE, POLYTOPE = ("gA", "gB", "gC"), ("gD", "gE", "gF")
_SOLVER_NAMES = {"ipopt": "interior point (IPOPT)", "sqp": "active set (sqpmethod + daqp)"}


def _paper(table: dict, kg: float, solver: str, objective: str) -> float | int | None:
    value = table.get((kg, solver, objective))
    return float(value.mean) if isinstance(value, MeanStd) else value


def _wide(runs: Sequence[Run], key: str, title: str, field: str, paper: dict, fmt: str,
          note: str) -> Table:
    """Tables 1–2 layout: a row per payload × solver × derivatives, ours and the paper's
    value per objective, and the failed runs' statuses."""
    objectives = list(dict.fromkeys(r.objective for r in runs))
    groups = list(dict.fromkeys((r.payload_kg, r.solver, r.derivatives) for r in runs))
    index = {(r.payload_kg, r.solver, r.derivatives, r.objective): r for r in runs}
    rows = []
    for kg, solver, derivatives in groups:
        cells: list[Cell] = [kg, solver, derivatives]
        failed = []
        for objective in objectives:
            run = index.get((kg, solver, derivatives, objective))
            cells.append(None if run is None else getattr(run, field))
            cells.append(_paper(paper, kg, solver, objective))
            if run is not None and not run.success:
                failed.append(f"{objective}: {run.status}")
        rows.append((*cells, "; ".join(failed)))
    columns = ("payload [kg]", "solver", "derivatives",
               *(f"{o} {who}" for o in objectives for who in ("ours", "paper")), "failed")
    formats = ("{:g}", "{}", "{}", *(fmt for _ in objectives for _ in range(2)), "{}")
    return Table(key=key, title=title, columns=columns, rows=tuple(rows), formats=formats,
                 note=note)


def _runs_table(runs: Sequence[Run]) -> Table:
    columns = ("payload [kg]", "solver", "derivatives", "objective", "status", "converged",
               "iterations", "attempts", "solve [s]", "build [s]", "f evals", "grad f evals",
               "jac g evals", "pipeline calls", "objective value")
    rows = tuple((r.payload_kg, r.solver, r.derivatives, r.objective, r.status, r.success,
                  r.iterations, r.attempts, r.solve_s, r.build_s, r.function_evals,
                  r.gradient_evals, r.jacobian_evals, r.pipeline_calls, r.objective_value)
                 for r in runs)
    formats = ("{:g}", "{}", "{}", "{}", "{}", "{}", "{}", "{}", "{:.3f}", "{:.2f}", "{}", "{}",
               "{}", "{}", "{:.6g}")
    return Table(key="solver_runs", title="Every §7.1 solve", columns=columns, rows=rows,
                 formats=formats, note="Iterations and evaluation counts are summed over the "
                 "attempts (sqpmethod retries once with damped steps). Pipeline calls count the "
                 "paper-faithful mode's polytope evaluations, finite differences included. Build "
                 "time is the transcription and the solver's construction (and, for g_F with exact "
                 "derivatives, the g_A solve it starts from).")


def _verdict(key: str, outcome: Outcome, evidence: str) -> Verdict:
    return Verdict(claim=CLAIMS[key], outcome=outcome, evidence=evidence, key=key)


def _paper_ip_ratios() -> str:
    parts = []
    for kg in (0.0, 2.0):
        ratio = [TABLE1_SOLVE_S[(kg, "sqp", o)].mean / TABLE1_SOLVE_S[(kg, "ipopt", o)].mean
                 for o in (*SIMPLE, *POLYTOPE)]
        parts.append(f"{span(ratio, '.2g')}x at {kg:g} kg")
    return ", ".join(parts)


def _paper_polytope_ratios() -> str:
    parts = []
    for kg in (0.0, 2.0):
        simple = max(TABLE1_SOLVE_S[(kg, "ipopt", o)].mean for o in SIMPLE)
        slow = min(TABLE1_SOLVE_S[(kg, "ipopt", o)].mean for o in POLYTOPE)
        parts.append(f"{slow:g} s against {simple:g} s at {kg:g} kg (>= {slow / simple:.3g}x)")
    return "; ".join(parts)


def _iterations(runs: Sequence[Run]) -> str:
    """Median iterations per solver over the converged exact-derivative solves (Fig. 6)."""
    medians = []
    for solver in ("ipopt", "sqp"):
        counts = [r.iterations for r in runs if r.solver == solver and r.success
                  and r.derivatives == "exact" and r.iterations is not None]
        if counts:
            medians.append(f"{_SOLVER_NAMES.get(solver, solver).split(' (')[0]} "
                           f"{np.median(counts):g}")
    return f"; median iterations: {', '.join(medians)}" if medians else ""


def ip_verdict(runs: Sequence[Run]) -> Verdict:
    """Interior point faster than active set: every exact pair (objective × payload)."""
    index = {(r.payload_kg, r.solver, r.derivatives, r.objective): r for r in runs}
    ratios, losses = [], []
    for (kg, solver, derivatives, objective), ip in index.items():
        sqp = index.get((kg, "sqp", derivatives, objective))
        if solver != "ipopt" or sqp is None or not ip.success:
            continue
        if sqp.success and sqp.solve_s and ip.solve_s:
            ratios.append(sqp.solve_s / ip.solve_s)
            if sqp.solve_s <= ip.solve_s:
                losses.append(f"{objective} {kg:g} kg")
        elif not sqp.success:
            ratios.append(np.inf)  # active set did not converge where interior point did
    if not ratios:
        return _verdict("ip_faster", "not run", "no pair of converged solves")
    finite = [r for r in ratios if np.isfinite(r)]
    wins = len(ratios) - len(losses)
    spread = (f"active set / interior point solve time {span(finite, '.2g')}x "
              f"(median {np.median(finite):.2g}x)" if finite else "")
    unconverged = len(ratios) - len(finite)
    evidence = (f"interior point faster in {wins} of {len(ratios)} pairs; {spread}"
                + (f"; active set did not converge in {unconverged}" if unconverged else "")
                + (f"; slower for {', '.join(losses)}" if losses else "")
                + _iterations(runs) + f" (paper, Table 1: {_paper_ip_ratios()})")
    outcome: Outcome = ("holds" if not losses else "partly" if wins > len(ratios) / 2
                        else "fails")
    return _verdict("ip_faster", outcome, evidence)


def polytope_verdict(runs: Sequence[Run]) -> Verdict:
    """g_D–g_F against g_A–g_C, interior point, per payload: the slowest simple objective
    against the fastest polytope one, with exact and with the paper's derivatives."""
    parts, orders = [], []
    for kg in dict.fromkeys(r.payload_kg for r in runs):
        simple = [r.solve_s for r in runs if r.payload_kg == kg and r.solver == "ipopt"
                  and r.objective in SIMPLE and r.success and r.solve_s]
        if not simple:
            continue
        for derivatives in ("exact", "paper"):
            polytope = [r for r in runs if r.payload_kg == kg and r.solver == "ipopt"
                        and r.derivatives == derivatives and r.objective in POLYTOPE
                        and r.solve_s]
            slow = [r.solve_s for r in polytope if r.solve_s]
            if slow:
                ratio = min(slow) / max(simple)
                orders.append((derivatives, np.log10(ratio)))
                stopped = sum(not r.success for r in polytope)
                parts.append(f"{kg:g} kg, {derivatives} derivatives: g_D–g_F "
                             f"{span(slow, '.3g')} s against g_A–g_C "
                             f"{span(simple, '.3g')} s (>= {ratio:.3g}x"
                             + (f"; {stopped} stopped unconverged, their time a lower bound"
                                if stopped else "") + ")")
    if not parts:
        return _verdict("polytope_slower", "not run", "no interior-point solves of both")
    # like for like with the paper: its g_D–g_F had finite-difference gradients
    paper_like = [o for d, o in orders if d == "paper"] or [o for _, o in orders]
    least = min(paper_like)
    outcome: Outcome = "holds" if least >= 2 else "partly" if least >= 1 else "fails"
    return _verdict("polytope_slower", outcome,
                    "; ".join(parts) + " (holds from 100x, partly from 10x; paper, Table 1, "
                    f"interior point: {_paper_polytope_ratios()})")


def section(ctx: Context, settings: SolverSettings | None = None) -> SectionResult:
    """§7.1: run the solves, lay out Tables 1–2, draw Fig. 6, decide two claims."""
    settings = settings or (QUICK if ctx.quick else FULL)
    runs = all_runs(ctx.robot, settings, use_cache=ctx.use_cache, progress=ctx.progress)
    solvers = ", ".join(_SOLVER_NAMES.get(s, s) for s in settings.solvers)
    text = (f"Solvers: {solvers}. Runs: {settings.describe()}"
            + (" (`--quick`: a few solves for CI; the full run has the 2 kg payload, all six "
               "objectives, N = 10 and the paper's derivatives for g_D–g_F)"
               if ctx.quick else "")
            + ". Problem: the paper's task on the whiteboard, T = 1 s, trapezoidal "
            "transcription, no smoothing term; a failed solve is reported with its status "
            "(the cache remembers it: a re-run reports it without solving; `--no-cache` "
            "solves again). "
            "The paper's numbers are Knitro's with finite-difference objective gradients and "
            "L-BFGS (our `paper` derivatives), on another machine and at N = 10: compare "
            "ratios, not seconds.")
    note_time = ("Solve time [s] without the NLP's construction; paper: Table 1 (mean of 4 "
                 "samples). A failed solve's time is until it stopped.")
    tables = (
        _wide(runs, "table1_solve_time", "Table 1: time to converge [s]", "solve_s",
              TABLE1_SOLVE_S, "{:.2f}", note_time),
        _wide(runs, "table2_function_evals", "Table 2 (left): objective evaluations",
              "function_evals", TABLE2_FUNCTION_EVALS, "{}", "Paper: Table 2, function "
              "evaluations."),
        _wide(runs, "table2_gradient_evals", "Table 2 (right): gradient evaluations",
              "gradient_evals", TABLE2_GRADIENT_EVALS, "{}", "Paper: Table 2, gradient "
              "evaluations; ours count the objective gradient (finite differences of the "
              "paper mode are in `pipeline calls`)."),
        _runs_table(runs),
    )
    figure = convergence_figure(runs, ctx.out_dir, FIGURE, FEASIBILITY_TOL)
    data = {"settings": settings.describe(),
            "runs": [{k: v for k, v in r._asdict().items() if k != "history"} for r in runs],
            "history": [{"payload_kg": r.payload_kg, "solver": r.solver,
                         "derivatives": r.derivatives, "objective": r.objective,
                         **({} if r.history is None else {
                             "objective_value": list(r.history.objective),
                             "infeasibility": list(r.history.infeasibility),
                             "attempt": list(r.history.attempt)})} for r in runs]}
    return SectionResult(key="solvers", title="§7.1 Interior point vs active set", text=text,
                         tables=tables, figures=(figure,), data=data,
                         verdicts=(ip_verdict(runs), polytope_verdict(runs)))
