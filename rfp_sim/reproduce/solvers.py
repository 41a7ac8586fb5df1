"""§7.1 of the paper, interior point against active set: Tables 1–2 and Fig. 6, the paper's
numbers beside both pipelines', and the claims of §7.1 and §8 about them.

Ours: IPOPT (interior point) and CasADi ``sqpmethod`` + daqp (active set) on the runs of
:mod:`~rfp_sim.reproduce.solver_runs`. Time is the repeated solves' CPU time
(``time.process_time``, the NLP's construction included; median and range over the samples,
the wall time and the load beside it, :mod:`~rfp_sim.reproduce.solve_timing`); function and
gradient evaluations are the objective's (CasADi's counters; ``sqpmethod`` evaluates the
objective with the constraints and its gradient with the constraint Jacobian in one call
each). The paper's (Knitro) numbers are typed in from its tables
(:mod:`~rfp_sim.reproduce.paper_tables`); where a rule can be applied to them, the verdict line
says what it gives on the paper's own numbers.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

from rfp_sim.planners.solve.single import FEASIBILITY_TOL
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.convergence_figure import convergence_figure
from rfp_sim.reproduce.paper_tables import (
    TABLE1_SOLVE_S,
    TABLE2_FUNCTION_EVALS,
    TABLE2_GRADIENT_EVALS,
)
from rfp_sim.reproduce.plans import settings
from rfp_sim.reproduce.rules import all_rule, count_rule, majority_rule, within_factor
from rfp_sim.reproduce.section import Context, Outcome, SectionResult, Table, Verdict
from rfp_sim.reproduce.solver_runs import Run, all_runs, left_out, solver_pipelines

FIGURE = "fig6_convergence.png"
SIMPLE, POLYTOPE = ("gA", "gB", "gC"), ("gD", "gE", "gF")
#: The factor between successive infeasibilities that counts as a rise (back and forth).
RISE_FACTOR = 2.0
#: g_E and g_F "about as fast as" g_D: within this factor (claim residual_no_slower).
SAME_SPEED_FACTOR = 3.0
#: "at least 3 orders of magnitude" (claim polytope_slower).
ORDERS_RATIO = 1000.0
_PIPELINE_NAMES = {"paper": "paper pipeline", "ours": "ours"}
_SOLVER_NAMES = {"ipopt": "interior point (IPOPT)", "sqp": "active set (sqpmethod + daqp)"}


def cpu_median(run: Run | None) -> float | None:
    return None if run is None or run.timing is None else run.timing.cpu_median_s


def ip_faster_case(ip: Run, sqp: Run) -> bool | None:
    """Interior point faster in one pair: its slowest CPU sample below active set's fastest,
    or active set did not converge where it did; None if interior point did not converge or
    a timing is missing."""
    if not ip.success or ip.timing is None:
        return None
    if not sqp.success:
        return True
    if sqp.timing is None:
        return None
    return ip.timing.cpu_max_s < sqp.timing.cpu_min_s


def rises(infeasibility: Sequence[float | None], factor: float = RISE_FACTOR) -> int:
    """How often the infeasibility rises by more than ``factor`` from one iterate to the
    next (values floored at 1e-16; None skipped)."""
    values = [max(v, 1e-16) for v in infeasibility if v is not None]
    return sum(b > factor * a for a, b in itertools.pairwise(values))


def _pairs(runs: Sequence[Run], pipeline: str) -> list[tuple[Run, Run]]:
    """(interior point, active set) runs of one pipeline, per (payload, objective)."""
    index = {(r.payload_kg, r.solver, r.objective): r for r in runs if r.pipeline == pipeline}
    return [(ip, index[kg, "sqp", o]) for (kg, s, o), ip in index.items()
            if s == "ipopt" and (kg, "sqp", o) in index]


def _verdict(key: str, pipeline: str, outcome: Outcome, evidence: str, here: str,
             paper: str = "") -> Verdict:
    return Verdict(CLAIMS[key], outcome, evidence, key=key, pipeline=pipeline, here=here,
                   paper=paper)


def _paper_ratio(kg: float) -> float:
    simple = max(TABLE1_SOLVE_S[(kg, "ipopt", o)].mean for o in SIMPLE)
    slow = min(TABLE1_SOLVE_S[(kg, "ipopt", o)].mean for o in POLYTOPE)
    return slow / simple


def verdicts(runs: Sequence[Run], pipeline: str) -> list[Verdict]:
    """The §7.1 and §8 solver claims on one pipeline's runs (rules in :mod:`.claims`)."""
    pairs = _pairs(runs, pipeline)
    mine = [r for r in runs if r.pipeline == pipeline]
    out = []
    both = [(ip, sqp) for ip, sqp in pairs if ip.success and sqp.success
            and ip.iterations is not None and sqp.iterations is not None]
    fewer = sum(ip.iterations < sqp.iterations for ip, sqp in both)  # type: ignore[operator]
    out.append(_verdict("ip_fewer_iterations", pipeline, count_rule(fewer, len(both)),
                        f"interior point took fewer iterations in {fewer} of {len(both)} pairs "
                        "where both converged (" + "; ".join(
                            f"{ip.objective} {ip.payload_kg:g} kg {ip.iterations} vs "
                            f"{sqp.iterations}" for ip, sqp in both) + ")",
                        f"{fewer}/{len(both)} pairs", "IP fewer in Fig. 6"))
    cases = [(ip, sqp, ip_faster_case(ip, sqp)) for ip, sqp in pairs]
    decided = [c for c in cases if c[2] is not None]
    faster = sum(bool(c[2]) for c in decided)
    paper_faster = sum(TABLE1_SOLVE_S[(kg, "ipopt", o)].mean < TABLE1_SOLVE_S[(kg, "sqp", o)].mean
                       for kg in (0.0, 2.0) for o in (*SIMPLE, *POLYTOPE))
    out.append(_verdict(
        "ip_faster", pipeline, count_rule(faster, len(decided)),
        f"interior point faster (its slowest CPU sample below active set's fastest, or "
        f"active set unconverged) in {faster} of {len(decided)} pairs — " + "; ".join(
            f"{ip.objective} {ip.payload_kg:g} kg: {_cpu(ip)} vs {_cpu(sqp)}"
            for ip, sqp, _ in decided) + f" (the rule on the paper's Table 1: {paper_faster} "
        "of 12)", f"{faster}/{len(decided)} pairs", f"{paper_faster}/12 pairs"))
    counted = [(ip, sqp) for ip, sqp in pairs if None not in (
        ip.function_evals, ip.gradient_evals, sqp.function_evals, sqp.gradient_evals)]
    more = sum(sqp.function_evals > ip.function_evals  # type: ignore[operator]
               and sqp.gradient_evals > ip.gradient_evals  # type: ignore[operator]
               for ip, sqp in counted)
    paper_more = sum(TABLE2_FUNCTION_EVALS[(kg, "sqp", o)] > TABLE2_FUNCTION_EVALS[(kg, "ipopt", o)]
                     and TABLE2_GRADIENT_EVALS[(kg, "sqp", o)]
                     > TABLE2_GRADIENT_EVALS[(kg, "ipopt", o)]
                     for kg in (0.0, 2.0) for o in (*SIMPLE, *POLYTOPE))
    out.append(_verdict(
        "sqp_more_evaluations", pipeline, majority_rule(more, len(counted)),
        f"active set made more objective and more gradient evaluations in {more} of "
        f"{len(counted)} pairs (the rule on the paper's Table 2: {paper_more} of 12)",
        f"{more}/{len(counted)} pairs", f"{paper_more}/12 pairs"))
    loaded = [r for r in mine if r.payload_kg > 0]
    converged = sum(r.success for r in loaded)
    out.append(_verdict(
        "payload_handled", pipeline, all_rule(converged, len(loaded)),
        f"{converged} of {len(loaded)} solves with the payload converged"
        + "".join(f"; {r.objective} {r.solver}: {r.status}" for r in loaded if not r.success),
        f"{converged}/{len(loaded)} solves", "all converged"))
    histories = [(ip, sqp) for ip, sqp in pairs if ip.history and sqp.history]
    wobble = sum(rises(sqp.history.infeasibility) > rises(ip.history.infeasibility)  # type: ignore[union-attr]
                 for ip, sqp in histories)
    out.append(_verdict(
        "sqp_back_and_forth", pipeline, count_rule(wobble, len(histories)),
        f"active set's infeasibility rose > {RISE_FACTOR:g}× between iterates more often than "
        f"interior point's in {wobble} of {len(histories)} pairs (" + "; ".join(
            f"{ip.objective} {ip.payload_kg:g} kg {rises(sqp.history.infeasibility)} vs "  # type: ignore[union-attr]
            f"{rises(ip.history.infeasibility)}" for ip, sqp in histories) + ")",  # type: ignore[union-attr]
        f"{wobble}/{len(histories)} pairs", "visible in Fig. 6"))
    out.append(_orders(mine, pipeline))
    out.append(_same_speed(mine, pipeline))
    return out


def _cpu(run: Run) -> str:
    if not run.success:
        return f"unconverged ({run.status})"
    t = run.timing
    return "—" if t is None else f"{t.cpu_median_s:.3g} s ({t.cpu_min_s:.3g}–{t.cpu_max_s:.3g})"


def _ip_run(runs: Sequence[Run], kg: float, objective: str) -> Run | None:
    """The converged interior-point run of ``objective`` at ``kg``, if any."""
    return next((r for r in runs if r.payload_kg == kg and r.solver == "ipopt"
                 and r.objective == objective and r.success), None)


def _ip_median(runs: Sequence[Run], kg: float, objective: str) -> float | None:
    return cpu_median(_ip_run(runs, kg, objective))


def _ran(runs: Sequence[Run], kg: float, objectives: Sequence[str]) -> list[str]:
    """The objectives of ``objectives`` with an interior-point run at ``kg``."""
    return [o for o in objectives if any(r.payload_kg == kg and r.solver == "ipopt"
                                         and r.objective == o for r in runs)]


def orders_outcome(ratios: Sequence[float]) -> Outcome:
    """polytope_slower: holds if every payload's ratio is ≥ 1000×, fails if none is, partly
    otherwise; "not run" without ratios."""
    held = sum(r >= ORDERS_RATIO for r in ratios)
    if not ratios:
        return "not run"
    return "holds" if held == len(ratios) else "fails" if held == 0 else "partly"


def _orders(runs: Sequence[Run], pipeline: str) -> Verdict:
    ratios, parts = [], []
    for kg in dict.fromkeys(r.payload_kg for r in runs):
        simple = [_ip_median(runs, kg, o) for o in _ran(runs, kg, SIMPLE)]
        slow = [_ip_median(runs, kg, o) for o in _ran(runs, kg, POLYTOPE)]
        if not simple or not slow:
            continue
        if None in simple or None in slow:
            parts.append(f"{kg:g} kg: not every interior-point solve converged")
            continue
        ratio = min(slow) / max(simple)  # type: ignore[type-var, operator]
        ratios.append(ratio)
        parts.append(f"{kg:g} kg: {min(slow):.3g} s / {max(simple):.3g} s = "  # type: ignore[type-var]
                     f"{ratio:.3g}×")
    outcome = orders_outcome(ratios)
    paper = ", ".join(f"{_paper_ratio(kg):.0f}× at {kg:g} kg" for kg in (0.0, 2.0))
    own = orders_outcome([_paper_ratio(kg) for kg in (0.0, 2.0)])
    return _verdict("polytope_slower", pipeline, outcome,
                    "fastest polytope objective over slowest simple one, interior point, median "
                    f"CPU time — {'; '.join(parts)} (paper, Table 1: {paper}: by this rule "
                    f"the paper's own numbers give {own})", "; ".join(parts), paper)


def timing_spread(runs: Sequence[Run]) -> float | None:
    """The largest CPU max/min of the repeated (≥ 2 samples) converged solves among ``runs``:
    how far one solve's time moves between repeats on this machine during this run (None
    without repeats)."""
    spreads = [r.timing.cpu_max_s / r.timing.cpu_min_s for r in runs
               if r.success and r.timing is not None and r.timing.samples >= 2
               and r.timing.cpu_min_s > 0]
    return max(spreads) if spreads else None


def _single(runs: Sequence[Run], kg: float, objective: str) -> bool:
    """The interior-point solve of ``objective`` at ``kg`` was timed once."""
    run = _ip_run(runs, kg, objective)
    return run is not None and run.timing is not None and run.timing.samples < 2


def _same_speed(runs: Sequence[Run], pipeline: str) -> Verdict:
    """residual_no_slower. Ratios that rest on a once-timed solve (the finite-difference
    baseline, run once per problem) are counted as measured and named, with the largest spread
    of this run's repeated solves beside them (:func:`timing_spread`) — a spread measured on
    shorter solves, so a bound on how much a time can move here, not a measured error of the
    once-timed ones."""
    inside, parts, once = 0, [], []
    n = 0
    for kg in dict.fromkeys(r.payload_kg for r in runs):
        g_d = _ip_median(runs, kg, "gD")
        for objective in ("gE", "gF"):
            other = _ip_median(runs, kg, objective)
            if g_d is None or other is None:
                continue
            n += 1
            inside += within_factor(other, g_d, SAME_SPEED_FACTOR)
            parts.append(f"{objective}/gD {kg:g} kg {other / g_d:.2f}")
            if _single(runs, kg, objective) or _single(runs, kg, "gD"):
                once.append(f"{objective}/gD {kg:g} kg")
    table = {(kg, o): TABLE1_SOLVE_S[(kg, "ipopt", o)].mean for kg in (0.0, 2.0)
             for o in ("gD", "gE", "gF")}
    paper = ", ".join(f"{table[kg, o] / table[kg, 'gD']:.2f}" for kg in (0.0, 2.0)
                      for o in ("gE", "gF"))
    spread = timing_spread(runs)
    single = "" if not once else (
        f"; from solves timed once: {', '.join(once)}"
        + (f" (this run's repeated solves vary up to {spread:.2f}× between repeats)"
           if spread is not None else ""))
    return _verdict("residual_no_slower", pipeline, count_rule(inside, n),
                    f"{inside} of {n} within a factor {SAME_SPEED_FACTOR:g} of g_D — "
                    + "; ".join(parts) + single + f" (paper: {paper})",
                    f"{inside}/{n} within 3×" + (f" ({len(once)} timed once)" if once else ""),
                    f"ratios {paper}")


def _long_table(runs: Sequence[Run], key: str, title: str,
                paper: Sequence[tuple[str, dict, str]], values: tuple[str, ...], fmt: str,
                note: str) -> Table:
    """One row per (payload, solver, objective): the paper's values (``paper``: column,
    table, format), then each pipeline's ``values``."""
    index = {(r.pipeline, r.payload_kg, r.solver, r.objective): r for r in runs}
    pipelines = list(dict.fromkeys(r.pipeline for r in runs))
    solvers = list(dict.fromkeys(r.solver for r in runs))
    objectives = list(dict.fromkeys(r.objective for r in runs))
    keys = sorted(dict.fromkeys((r.payload_kg, r.solver, r.objective) for r in runs),
                  key=lambda k: (k[0], solvers.index(k[1]), objectives.index(k[2])))
    rows = []
    for kg, solver, objective in keys:
        cells: list = [kg, solver, objective]
        cells += [_paper_value(table, column, kg, solver, objective)
                  for column, table, _ in paper]
        for name in pipelines:
            run = index.get((name, kg, solver, objective))
            cells += [None if run is None else _value(run, v) for v in values]
        rows.append(tuple(cells))
    columns = ("payload [kg]", "solver", "objective", *(c for c, _, _ in paper),
               *(f"{_PIPELINE_NAMES.get(p, p)}: {v}" for p in pipelines for v in values))
    formats = ("{:g}", "{}", "{}", *(f for _, _, f in paper),
               *(fmt if not v.startswith(("converged", "samples")) else "{}"
                 for _ in pipelines for v in values))
    return Table(key=key, title=title, columns=columns, rows=tuple(rows), formats=formats,
                 note=note)


def _paper_value(table: dict, column: str, kg: float, solver: str, objective: str) -> object:
    value = table.get((kg, solver, objective))
    if value is None or not hasattr(value, "mean"):
        return value
    return value.std if column.endswith("std [s]") else value.mean


def _value(run: Run, name: str) -> object:
    t = run.timing
    return {"CPU median [s]": t.cpu_median_s if t else None,
            "CPU min [s]": t.cpu_min_s if t else None,
            "CPU max [s]": t.cpu_max_s if t else None,
            "wall median [s]": t.wall_median_s if t else None,
            "samples": t.samples if t else None,
            "converged": run.success,
            "f evals": run.function_evals, "grad f evals": run.gradient_evals}[name]


def _runs_table(runs: Sequence[Run]) -> Table:
    columns = ("pipeline", "payload [kg]", "solver", "objective", "status", "converged",
               "iterations", "attempts", "solver wall [s]", "build wall [s]", "f evals",
               "grad f evals", "jac g evals", "pipeline calls", "objective value",
               "samples", "load min", "load max")
    rows = tuple((r.pipeline, r.payload_kg, r.solver, r.objective, r.status, r.success,
                  r.iterations, r.attempts, r.solve_s, r.build_s, r.function_evals,
                  r.gradient_evals, r.jacobian_evals, r.pipeline_calls, r.objective_value,
                  r.timing.samples if r.timing else None,
                  r.timing.load_min if r.timing else None,
                  r.timing.load_max if r.timing else None)
                 for r in runs)
    formats = ("{}", "{:g}", "{}", "{}", "{}", "{}", "{}", "{}", "{:.3f}", "{:.2f}", "{}", "{}",
               "{}", "{}", "{:.6g}", "{}", "{:.2f}", "{:.2f}")
    return Table(key="solver_runs", title="Every §7.1 solve", columns=columns, rows=rows,
                 formats=formats, note="Iterations and evaluation counts are summed over the "
                 "attempts (sqpmethod retries once with damped steps). Pipeline calls count the "
                 "paper pipeline's polytope evaluations, finite differences included. Solver "
                 "and build wall times are those of the solve that made the cached plan; load "
                 "is the 1-minute load average when each timed solve started.")


def section(ctx: Context) -> SectionResult:
    """§7.1: run and time the solves, lay out Tables 1–2, draw Fig. 6, decide the claims."""
    cfg = settings(ctx.quick)
    runs = all_runs(ctx.robot, cfg, use_cache=ctx.use_cache, progress=ctx.progress)
    pipelines = solver_pipelines(cfg)
    skipped = [s for s in map(left_out, pipelines) if s]
    text = (f"Solvers: {', '.join(_SOLVER_NAMES.get(s, s) for s in cfg.solvers)}; N = "
            f"{cfg.intervals}, payloads {', '.join(f'{kg:g} kg' for kg in cfg.payloads_kg)}. "
            + " ".join(f"**{p.label}** ({p.name}): {p.describe()}." for p in pipelines)
            + "".join(f" Not run: {s.pipeline} pipeline, {s.solver}, "
                      f"{', '.join(s.objectives)} ({s.reason})." for s in skipped)
            + f" Each problem is solved {cfg.solve_repeats} times in interleaved rounds (a "
            f"problem whose first solve took more than {cfg.solve_budget_cpu_s:g} s CPU once); "
            "times are CPU seconds of the whole solve call (time.process_time), median and "
            "range, wall time beside; samples are stored with the plan cache and reused by a "
            "re-run (`--no-cache` solves and times again). A failed solve is reported with its "
            "status and its time until it stopped. The paper's numbers are Knitro's on an "
            "i7-6700K: compare ratios, not seconds.")
    loads = [x for r in runs if r.timing for x in (r.timing.load_min, r.timing.load_max)]
    if loads:
        text += f" Load average (1 min) during the timed solves: {min(loads):.1f}–{max(loads):.1f}."
    note_time = ("CPU seconds of the repeated solves (NLP construction included), median and "
                 "range; paper: Table 1, mean and std of 4 samples (wall).")
    tables = (
        _long_table(runs, "table1_solve_time", "Table 1: time to converge [s]",
                    (("paper [s]", TABLE1_SOLVE_S, "{:.2f}"),
                     ("paper std [s]", TABLE1_SOLVE_S, "{:.2f}")),
                    ("CPU median [s]", "CPU min [s]", "CPU max [s]", "wall median [s]",
                     "samples", "converged"), "{:.3g}", note_time),
        _long_table(runs, "table2_evaluations", "Table 2: objective and gradient evaluations",
                    (("paper f evals", TABLE2_FUNCTION_EVALS, "{}"),
                     ("paper grad evals", TABLE2_GRADIENT_EVALS, "{}")),
                    ("f evals", "grad f evals"), "{}",
                    "Paper: Table 2 (function and gradient evaluations of the problem). Ours "
                    "count the objective's evaluations and gradients; the finite differences "
                    "of the paper pipeline are in `pipeline calls` of the runs table."),
        _runs_table(runs),
    )
    figure = convergence_figure(runs, ctx.out_dir, FIGURE, FEASIBILITY_TOL)
    data = {"settings": cfg.describe(),
            "runs": [{k: (v._asdict() if hasattr(v, "_asdict") else v)
                      for k, v in r._asdict().items() if k != "history"} for r in runs],
            "history": [{"pipeline": r.pipeline, "payload_kg": r.payload_kg, "solver": r.solver,
                         "objective": r.objective,
                         **({} if r.history is None else {
                             "objective_value": list(r.history.objective),
                             "infeasibility": list(r.history.infeasibility),
                             "attempt": list(r.history.attempt)})} for r in runs]}
    found = [v for p in pipelines for v in verdicts(runs, p.name)]
    return SectionResult(key="solvers", title="§7.1 Interior point vs active set (Tables 1–2, "
                         "Fig. 6)", text=text, tables=tables, figures=(figure,), data=data,
                         verdicts=tuple(found))

