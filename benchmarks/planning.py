"""Planner benchmark in the layout of the paper's Tables 1–2.

``python benchmarks/planning.py --json`` solves, on ``kuka_lwr4`` with N = 10, every objective
× solver (IPOPT, SQP: ``sqpmethod`` + daqp with the convexified exact Hessian, the default of
``--solver sqp``) × payload (0, 2 kg) and reports solve seconds, iterations, function and
gradient evaluations and each run's convergence status (``convergence``, ``all_converged``);
``--sqp-lbfgs`` adds SQP with L-BFGS. Then g_D and g_E in the paper-faithful mode
(finite-difference gradients of the V-rep → qhull → LP pipeline, IPOPT with L-BFGS and the
acceptable-level stop of :mod:`planners.solve`, ``--paper-max-iter`` iterations) and the
ratio of its solve time to the exact-derivative g_E's (IPOPT), both measured in this run.
Failed solves are reported with their status, not hidden. ``--quick`` uses N = 4 and smaller
iteration caps.
"""

from __future__ import annotations

import argparse
import json
import time

from planners import OBJECTIVES, plan
from rfp_sim.errors import PlanningFailed
from rfp_sim.models import DEFAULT_ROBOT
from rfp_sim.robot import Robot

#: Paper, Table 1 (Knitro, i7-6700K, no payload, interior point) [s], for reference.
PAPER_IP_SECONDS = {"gA": 0.07, "gB": 0.08, "gC": 0.11, "gD": 150.46, "gE": 261.66,
                    "gF": 384.28}


def _run(robot: Robot, objective: str, **kwargs) -> dict:
    start = time.perf_counter()
    try:
        meta = plan(robot, objective, **kwargs).meta.to_json()
    except PlanningFailed as e:
        meta = {k: v for k, v in e.stats.items() if k != "trajectory"}
        meta.setdefault("status", str(e))
        meta["success"] = False
    evals = meta.get("n_evals", {})
    return {
        "objective": objective, "solver": kwargs.get("solver", "ipopt"),
        "baseline": kwargs.get("baseline"), "status": meta.get("status"),
        "success": bool(meta.get("success")), "solve_s": meta.get("solve_time_s"),
        "wall_s": time.perf_counter() - start, "iterations": meta.get("iterations"),
        "function_evals": evals.get("f"), "gradient_evals": evals.get("grad_f"),
        "constraint_jacobian_evals": evals.get("jac_g"), "objective_value": meta.get(
            "objective_value"), "extra_evals": {k: v for k, v in evals.items() if k not in (
                "f", "grad_f", "g", "jac_g", "hess_l")},
    }


def solver_rows(intervals: int, caps: dict, *, lbfgs: bool) -> list[dict]:
    """Every objective × solver × payload; SQP with L-BFGS too when ``lbfgs``."""
    configs = [("ipopt", "exact"), ("sqp", "exact")] + ([("sqp", "limited-memory")]
                                                       if lbfgs else [])
    rows = []
    for payload in (0.0, 2.0):
        robot = Robot.load(DEFAULT_ROBOT, payload=payload)
        for solver, hessian in configs:
            for objective in OBJECTIVES:
                row = _run(robot, objective, intervals=intervals, solver=solver, hessian=hessian,
                           max_iter=caps[solver])
                rows.append({"payload_kg": payload, "intervals": intervals, "hessian": hessian,
                             **row})
    return rows


def convergence_summary(rows: list[dict]) -> dict:
    """``{"objective/solver[~]/payload kg": status}`` (``~`` marks L-BFGS) and whether all
    converged."""
    status = {f"{r['objective']}/{r['solver']}{'~' if r['hessian'] != 'exact' else ''}/"
              f"{r['payload_kg']:g}kg": r["status"] if r["success"] else f"FAILED {r['status']}"
              for r in rows}
    return {"convergence": status, "all_converged": all(r["success"] for r in rows)}


def paper_faithful_rows(intervals: int, cap: int) -> list[dict]:
    """g_D and g_E without payload in the paper-faithful mode (IPOPT, L-BFGS)."""
    robot = Robot.load(DEFAULT_ROBOT)
    return [{"payload_kg": 0.0, "intervals": intervals,
             **_run(robot, obj, intervals=intervals, baseline="paper", max_iter=cap)}
            for obj in ("gD", "gE")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="N = 4 and small iteration caps")
    parser.add_argument("--sqp-lbfgs", action="store_true",
                        help="also run SQP with the L-BFGS Hessian")
    parser.add_argument("--paper-max-iter", type=int, default=1000,
                        help="iteration cap of the paper-faithful runs")
    args = parser.parse_args()
    intervals = 4 if args.quick else 10
    caps = {"ipopt": 500, "sqp": 300 if args.quick else 3000,
            "paper": 100 if args.quick else args.paper_max_iter}
    rows = solver_rows(intervals, caps, lbfgs=args.sqp_lbfgs)
    paper = paper_faithful_rows(intervals, caps["paper"])
    fast = next(r for r in rows if r["objective"] == "gE" and r["solver"] == "ipopt"
                and r["payload_kg"] == 0.0)
    slow = next(r for r in paper if r["objective"] == "gE")
    result = {
        "robot": DEFAULT_ROBOT, "intervals": intervals, "quick": args.quick, "rows": rows,
        **convergence_summary(rows),
        "paper_faithful": paper,
        "paper_faithful_converged": {r["objective"]: r["success"] for r in paper},
        "gE_time_ratio_paper_faithful_over_exact": (
            slow["solve_s"] / fast["solve_s"] if slow["solve_s"] and fast["solve_s"] else None),
        "paper_table1_interior_point_s": PAPER_IP_SECONDS,
    }
    if args.json:
        print(json.dumps(result))
        return
    print(f"{'payload':>7} {'solver':>6} {'obj':>7} {'status':>28} {'s':>8} {'iter':>5} "
          f"{'f':>6} {'grad':>6}")
    for r in rows + paper:
        solver = r["solver"] + ("*" if r["baseline"] else "") + (
            "~" if r.get("hessian") == "limited-memory" else "")
        print(f"{r['payload_kg']:7.1f} {solver:>6} {r['objective']:>7} {r['status']!s:>28} "
              f"{r['solve_s'] or float('nan'):8.3f} {r['iterations'] or -1:5d} "
              f"{r['function_evals'] or -1:6d} {r['gradient_evals'] or -1:6d}")
    print(f"all converged: {result['all_converged']}; gE time, paper-faithful / exact: "
          f"{result['gE_time_ratio_paper_faithful_over_exact']}")


if __name__ == "__main__":
    main()
