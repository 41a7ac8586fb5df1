"""Planner benchmark in the layout of the paper's Tables 1–2.

``python benchmarks/planning.py --json`` solves, on ``kuka_lwr4`` with N = 10, every objective
× solver (IPOPT exact Hessian, SQP exact convexified Hessian, SQP L-BFGS) × payload (0, 2 kg)
and reports solve seconds, iterations, function and gradient evaluations; then g_D and g_E
in the paper-faithful mode (finite-difference gradients of the V-rep → qhull → LP pipeline,
L-BFGS) and the ratio of its solve time to the exact-derivative g_E. Failed solves are
reported with their status, not hidden. ``--quick`` uses N = 4 and smaller iteration caps.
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="N = 4 and small iteration caps")
    args = parser.parse_args()
    intervals = 4 if args.quick else 10
    caps = {"ipopt": 500, "sqp": 100 if args.quick else 1000, "gF": 200,
            "paper": 40 if args.quick else 300}
    rows = []
    for payload in (0.0, 2.0):
        robot = Robot.load(DEFAULT_ROBOT, payload=payload)
        for solver, hessian in (("ipopt", "exact"), ("sqp", "exact"), ("sqp", "limited-memory")):
            for objective in OBJECTIVES:
                cap = caps["gF"] if objective == "gF" else caps[solver]
                row = _run(robot, objective, intervals=intervals, solver=solver, hessian=hessian,
                           max_iter=cap)
                rows.append({"payload_kg": payload, "intervals": intervals, "hessian": hessian,
                             **row})
    robot = Robot.load(DEFAULT_ROBOT)
    paper = [{"payload_kg": 0.0, "intervals": intervals,
              **_run(robot, obj, intervals=intervals, baseline="paper", max_iter=caps["paper"])}
             for obj in ("gD", "gE")]
    fast = next(r for r in rows if r["objective"] == "gE" and r["solver"] == "ipopt"
                and r["payload_kg"] == 0.0 and r["hessian"] == "exact")
    slow = next(r for r in paper if r["objective"] == "gE")
    result = {
        "robot": DEFAULT_ROBOT, "intervals": intervals, "quick": args.quick, "rows": rows,
        "paper_faithful": paper,
        "gE_speedup_vs_paper_faithful": (slow["solve_s"] / fast["solve_s"]
                                         if slow["solve_s"] and fast["solve_s"] else None),
        "gE_paper_faithful_converged": slow["success"],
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
    print(f"gE speed-up vs paper-faithful: {result['gE_speedup_vs_paper_faithful']}")


if __name__ == "__main__":
    main()
