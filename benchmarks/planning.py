"""Planner benchmark in the layout of the paper's Tables 1–2.

``python benchmarks/planning.py --json`` solves, on ``kuka_lwr4`` with N = 10, every objective
× solver (IPOPT, SQP: ``sqpmethod`` + daqp with the convexified exact Hessian, the default of
``--solver sqp``) × payload (0, 2 kg) and reports solve seconds, iterations, function and
gradient evaluations and each run's convergence status (``convergence``, ``all_converged``);
``--sqp-lbfgs`` adds SQP with L-BFGS. Then g_D and g_E in the paper-faithful mode
(finite-difference gradients of the V-rep → qhull → LP pipeline, IPOPT with L-BFGS and the
acceptable-level stop of :mod:`rfp_sim.planners.solve.single`, ``--paper-max-iter`` iterations; both in
``paper_faithful_settings``) and the ratio of its solve time to the exact-derivative g_E's
(IPOPT), both measured in this run (``gE_time_ratio_both_converged`` says whether both
converged).
Failed solves are reported with their status, not hidden. ``--quick`` uses N = 4 and smaller
iteration caps.

**g_F over the direction grid** (:func:`gf_direction_grid`, run by ``--gf-grid``): the cone
from every side 0:360:45 and from above and below, both polytope methods, both integrators,
with and without the 2 kg payload, N = 10. Per plan: solve status, seconds (build and solve,
wall and CPU of the process), iterations, attempts (2 when the start from the g_A plan
was needed, 3 when the g_E plan's was too), and the volume [N³] of the residual polytope
within the expected cone C and within the reversed cone −C, summed over the nodes; the
summary counts converged plans per method/integrator/payload (and those within 3 s of CPU)
and lists the failures. A line per plan goes to stderr as it ends.
``specialisation`` pairs opposite directions d, −d: the g_F(d) plan's volume in C(d) against
the g_F(−d) plan's volume in C(d). If the g_F(d) plan is the better one at its own cone while
it still holds more in −C than in C, the imbalance is the objective's (the physics), not a
local optimum.
"""

from __future__ import annotations

from rfp_sim.process.blas_threads import single_threaded_blas

single_threaded_blas()  # before NumPy and CasADi load OpenBLAS, as the command line does

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402

import numpy as np  # noqa: E402

from rfp_sim.planners import OBJECTIVES, plan  # noqa: E402
from rfp_sim.errors import PlanningFailed  # noqa: E402
from rfp_sim.model.compose import DEFAULT_ROBOT  # noqa: E402
from rfp_sim.model.robot import Robot  # noqa: E402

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
        "attempts": meta.get("attempts"), "function_evals": evals.get("f"),
        "gradient_evals": evals.get("grad_f"),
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


def paper_faithful_settings(cap: int) -> dict:
    """How the paper-faithful rows were solved and when they count as converged."""
    from rfp_sim.planners.objectives.paper_baseline import FD_STEP
    from rfp_sim.planners.solve.single import PAPER_STOP

    return {"solver": "ipopt", "hessian": "limited-memory, history 10",
            "objective_gradient": f"forward differences, step {FD_STEP:g}, one node per call",
            "max_iter": cap, "tol": 1e-6, "acceptable_stop": PAPER_STOP,
            "converged_means": "IPOPT Solved_To_Acceptable_Level or better, feasible to 1e-7"}


#: g_F grid: sides the push comes from [deg], then force vectors from above and below.
GF_DIRECTIONS: tuple[tuple[str, object], ...] = (
    *((f"from {a:g} deg", float(a)) for a in range(0, 360, 45)),
    ("down (0, 0, -1)", (0.0, 0.0, -1.0)), ("up (0, 0, 1)", (0.0, 0.0, 1.0)))


def _gf_row(task: tuple) -> dict:
    """One g_F plan of the grid and its expected / reversed cone volumes."""
    from rfp_sim.planners.objectives.ball_rows import active_columns
    from rfp_sim.plan.margins import node_torques
    from rfp_sim.polytope import Cone, cone_volume

    label, direction, method, integrator, payload, intervals = task
    robot = Robot.load(DEFAULT_ROBOT, payload=payload)
    kwargs = ({"cone_direction_deg": direction} if isinstance(direction, float)
              else {"cone_vectors": direction})
    cpu, wall = time.process_time(), time.perf_counter()
    try:
        traj = plan(robot, "gF", intervals=intervals, polytope=method, integrator=integrator,
                    one_sided=False, **kwargs)
        meta = traj.meta.to_json()
    except PlanningFailed as e:
        traj, meta = None, {k: v for k, v in e.stats.items() if k != "trajectory"}
    row = {"direction": label, "polytope": method, "integrator": integrator,
           "payload_kg": payload, "status": meta.get("status"),
           "success": bool(meta.get("success")), "solve_s": meta.get("solve_time_s"),
           "wall_s": time.perf_counter() - wall, "cpu_s": time.process_time() - cpu,
           "iterations": meta.get("iterations"), "attempts": meta.get("attempts"),
           "build_s": meta.get("build_time_s"), "objective_value": meta.get("objective_value")}
    if traj is not None:
        from rfp_sim.planners.cone_spec import ConeSpec

        axis = ConeSpec(**({"direction_deg": direction} if isinstance(direction, float)
                           else {"vectors": direction})).axes(1)[0]
        cols = list(active_columns(robot))
        lim = robot.limits
        jac = np.stack([robot.ee_jacobian(q)[:, cols] for q in traj.q])
        tau = node_torques(traj, robot)[:, cols]
        for key, sign in (("expected_volume", 1.0), ("reversed_volume", -1.0)):
            row[key] = float(np.sum(cone_volume(jac, tau, lim.tau_min[cols], lim.tau_max[cols],
                                                Cone.from_vector(sign * axis, 30.0), method)))
    return row


def gf_direction_grid(intervals: int, workers: int = 2) -> dict:
    """Every direction × method × integrator × payload (module docstring)."""
    tasks = [(label, d, method, integ, kg, intervals) for label, d in GF_DIRECTIONS
             for method in ("exact", "pinv") for integ in ("trapezoidal", "euler")
             for kg in (0.0, 2.0)]
    with ProcessPoolExecutor(workers) as pool:
        rows = []
        for row in pool.map(_gf_row, tasks):  # one progress line per plan, in task order
            rows.append(row)
            print(f"gF {len(rows)}/{len(tasks)} {row['direction']} {row['polytope']} "
                  f"{row['integrator']} {row['payload_kg']:g} kg: {row['status']} "
                  f"{row['iterations']} it {row['cpu_s']:.1f} s", file=sys.stderr, flush=True)
    opposite = {f"from {a:g} deg": f"from {(a + 180) % 360:g} deg" for a in range(0, 360, 45)}
    opposite.update({"down (0, 0, -1)": "up (0, 0, 1)", "up (0, 0, 1)": "down (0, 0, -1)"})
    index = {(r["direction"], r["polytope"], r["integrator"], r["payload_kg"]): r for r in rows}
    pairs = []
    for r in rows:
        other = index[(opposite[r["direction"]], r["polytope"], r["integrator"], r["payload_kg"])]
        if "expected_volume" in r and "reversed_volume" in other:
            pairs.append({
                "direction": r["direction"], "polytope": r["polytope"],
                "integrator": r["integrator"], "payload_kg": r["payload_kg"],
                "own_plan_in_own_cone": r["expected_volume"],
                "opposite_plan_in_this_cone": other["reversed_volume"],
                "own_plan_in_reversed_cone": r["reversed_volume"],
                "own_plan_is_best_at_its_cone": r["expected_volume"] >= other["reversed_volume"],
                "expected_over_reversed": r["expected_volume"] / r["reversed_volume"]})
    done = [r for r in rows if r["success"]]
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(f"{r['polytope']}/{r['integrator']}/{r['payload_kg']:g}kg", []).append(r)
    return {
        "intervals": intervals, "rows": rows, "specialisation": pairs,
        "converged": f"{len(done)}/{len(rows)}",
        "converged_by_group": {k: f"{sum(r['success'] for r in g)}/{len(g)}"
                               for k, g in groups.items()},
        "first_start_converged": f"{sum(r['success'] and r['attempts'] == 1 for r in rows)}"
                                 f"/{len(rows)}",
        "failed": [f"{r['direction']} {r['polytope']} {r['integrator']} {r['payload_kg']:g} kg"
                   for r in rows if not r["success"]],
        "median_cpu_s": float(np.median([r["cpu_s"] for r in done])) if done else None,
        "max_cpu_s": float(max(r["cpu_s"] for r in done)) if done else None,
        "cpu_s_within_3": f"{sum(r['success'] and r['cpu_s'] <= 3.0 for r in rows)}/{len(rows)}",
        "median_solve_s": float(np.median([r["solve_s"] for r in done])) if done else None,
        "max_solve_s": float(max(r["solve_s"] for r in done)) if done else None,
        "own_plan_best_at_own_cone": f"{sum(p['own_plan_is_best_at_its_cone'] for p in pairs)}"
                                     f"/{len(pairs)}",
        "expected_exceeds_reversed": f"{sum(p['expected_over_reversed'] > 1 for p in pairs)}"
                                     f"/{len(pairs)}",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="N = 4 and small iteration caps")
    parser.add_argument("--sqp-lbfgs", action="store_true",
                        help="also run SQP with the L-BFGS Hessian")
    parser.add_argument("--paper-max-iter", type=int, default=1000,
                        help="iteration cap of the paper-faithful runs")
    parser.add_argument("--gf-grid", action="store_true",
                        help="only the g_F direction grid (N = 10, gf_direction_grid)")
    parser.add_argument("--workers", type=int, default=2, help="processes for the g_F grid")
    args = parser.parse_args()
    if args.gf_grid:
        grid = gf_direction_grid(10, args.workers)
        print(json.dumps(grid) if args.json else json.dumps(
            {k: v for k, v in grid.items() if k not in ("rows", "specialisation")}, indent=1))
        return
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
        "paper_faithful_settings": paper_faithful_settings(caps["paper"]),
        "paper_faithful_converged": {r["objective"]: r["success"] for r in paper},
        "gE_time_ratio_paper_faithful_over_exact": (
            slow["solve_s"] / fast["solve_s"] if slow["solve_s"] and fast["solve_s"] else None),
        "gE_time_ratio_both_converged": slow["success"] and fast["success"],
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
