"""``rfp-sim plan`` (trajectory optimisation) and ``rfp-sim margins`` (per-node margins).

``plan`` exits 0 and writes ``--out`` atomically on success. A solve that does not converge
prints the solver status and exits 2 without writing, unless ``--keep-failed`` (then the last
iterate is written with ``meta.failed`` true). Live progress (iteration, objective,
infeasibility) goes to stderr when stdout is a terminal or with ``--verbose``.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from rfp_sim.planners.problem import (
    DEFAULT_END_ST_M,
    DEFAULT_START_ST_M,
    HESSIANS,
    INTEGRATORS,
    OBJECTIVES,
    RANGE_HEADROOM_RAD,
    SOLVERS,
    TORQUE_HEADROOM,
)
from rfp_sim.cli import cone_options
from rfp_sim.errors import PlanningFailed, RfpSimError
from rfp_sim.model.compose import DEFAULT_ROBOT
from rfp_sim.model.scene import Whiteboard
from rfp_sim.options import argtypes
from rfp_sim.polytope import METHODS
from rfp_sim.process.files import check_outputs


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan", help="optimise a whiteboard trajectory (paper §6)")
    for add in (_objective_options, _task_options, _cone_options, _solver_options,
                _output_options):
        add(p)
    p.set_defaults(func=_plan)

    p = sub.add_parser("margins", help="margin (largest-ball radius) of a plan at each node (§7.2)")
    p.add_argument("file", metavar="FILE", help="trajectory .npz")
    p.add_argument("--robot", default=None, metavar="NAME_OR_PATH",
                   help="evaluate on this model instead of the one the plan names (warns)")
    p.add_argument("--polytope", default="exact", choices=METHODS)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_margins)


def _objective_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("the objective")
    g.add_argument("--objective", required=True, choices=OBJECTIVES)
    g.add_argument("--polytope", default="exact", choices=METHODS)
    g.add_argument("--one-sided", action=argparse.BooleanOptionalAction, default=None,
                   help="bound the motion's torque on both sides of each node, where a "
                        "trapezoidal plan's acceleration jumps, and count both in gE (default "
                        "on for trapezoidal); gF counts both sides only with --one-sided")
    g.add_argument("--smoothing", type=argtypes.share, default=0.0, metavar="EPS",
                   help="plan the smoothest motion (least Σ h‖a_k‖²) that keeps 1 - EPS of "
                        "the objective's improvement over the gA plan (default 0, the "
                        "paper's problem)")
    g.add_argument("--baseline", choices=("paper",), default=None,
                   help="paper-faithful derivatives for gD-gF (finite differences, L-BFGS)")


def _task_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("the task and the robot")
    g.add_argument("--robot", default=DEFAULT_ROBOT, help=f"default {DEFAULT_ROBOT}")
    g.add_argument("--payload", type=argtypes.non_negative, default=0.0, metavar="KG",
                   help="cylinder mass at the EE [kg] (default 0; the paper used 2)")
    g.add_argument("--intervals", type=argtypes.intervals, default=10, metavar="N",
                   help=f"N intervals, N + 1 nodes; 2 to {argtypes.MAX_INTERVALS} (default 10)")
    g.add_argument("--duration", type=argtypes.plan_duration, default=1.0, metavar="S",
                   help=f"T [s], at most {argtypes.MAX_PLAN_DURATION_S:g} (default 1)")
    g.add_argument("--start", type=argtypes.finite, nargs=2, default=DEFAULT_START_ST_M,
                   metavar=("S", "T"), help="p_I in whiteboard coordinates [m] (default -0.25 0)")
    g.add_argument("--end", type=argtypes.finite, nargs=2, default=DEFAULT_END_ST_M,
                   metavar=("S", "T"), help="p_F in whiteboard coordinates [m] (default 0.25 0)")
    g.add_argument("--board-center", type=argtypes.finite, nargs=3, metavar=("X", "Y", "Z"),
                   help="whiteboard centre [m] (default 0.55 0 0.45)")
    g.add_argument("--board-half-size", type=argtypes.positive, nargs=2, metavar=("A", "B"),
                   help="whiteboard half width and half height [m] (default 0.35 0.2)")
    g.add_argument("--velocity-scale", type=argtypes.positive, default=1.0, metavar="F",
                   help="fraction of the model's velocity limits (default 1)")
    g.add_argument("--torque-scale", type=argtypes.positive, default=1.0, metavar="F",
                   help="fraction of the model's torque limits (default 1)")
    g.add_argument("--torque-headroom", type=argtypes.share, default=TORQUE_HEADROOM,
                   metavar="R", help="plan every torque within (1 - R) of its limits, leaving "
                                     f"R to the controller's feedback (default {TORQUE_HEADROOM:g};"
                                     " 0 is the paper's bound)")
    g.add_argument("--range-headroom", type=argtypes.non_negative, default=RANGE_HEADROOM_RAD,
                   metavar="RAD", help="keep every q_k this far inside its joint range [rad] "
                                       f"(default {RANGE_HEADROOM_RAD:g}; 0 the full range)")


def _cone_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("g_F: the cone of expected forces")
    g.add_argument("--direction", type=argtypes.finite, default=0.0, metavar="DEG",
                   help="gF: side the expected push comes from, about +z (0 = front)")
    g.add_argument("--direction-vector", type=argtypes.finite, nargs=3, metavar=("X", "Y", "Z"),
                   help="gF: expected force as a 3-D vector (overrides --direction)")
    g.add_argument("--direction-vector-end", type=argtypes.finite, nargs=3,
                   metavar=("X", "Y", "Z"),
                   help="gF: with --direction-vector, a cone that turns from that vector to "
                        "this one over the motion (one direction per node)")
    g.add_argument("--direction-file", metavar="FILE",
                   help="gF: text file of N + 1 rows 'x y z', the force direction at each node")
    g.add_argument("--half-angle", type=argtypes.finite, default=30.0, metavar="DEG",
                   help="gF: cone half-angle (default 30)")
    g.add_argument("--cone-planes", type=argtypes.count(argtypes.MAX_CONE_PLANES, low=3),
                   default=8, metavar="K", help="gF (default 8)")


def _solver_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("the solver and the transcription")
    g.add_argument("--solver", default="ipopt", choices=SOLVERS)
    g.add_argument("--hessian", default="exact", choices=HESSIANS,
                   help="exact (default) or L-BFGS with 10 pairs (the paper's setup)")
    g.add_argument("--max-iter", type=argtypes.iterations, default=500)
    g.add_argument("--integrator", default="trapezoidal", choices=INTEGRATORS,
                   help="kinematic defect: trapezoidal (default; exact for constant "
                        "acceleration, so the simulator needs exactly the planned torques at "
                        "the nodes) or euler (the paper's explicit Euler scheme)")
    g.add_argument("--warm-start", metavar="FILE", help="initial guess from a trajectory file")


def _output_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("output")
    g.add_argument("--out", required=True, metavar="FILE", help="trajectory .npz to write")
    g.add_argument("--json", action="store_true", help="print the metadata as one JSON object")
    g.add_argument("--keep-failed", action="store_true",
                   help="write the last iterate (marked failed) when the solve fails")
    g.add_argument("--verbose", action="store_true", help="live progress even without a TTY")

def _board(args: argparse.Namespace) -> Whiteboard | bool:
    if args.board_center is None and args.board_half_size is None:
        return True
    kwargs: dict = {}
    if args.board_center is not None:
        kwargs["center_m"] = tuple(args.board_center)
    if args.board_half_size is not None:
        kwargs["half_width_m"], kwargs["half_height_m"] = args.board_half_size
    return Whiteboard(**kwargs)


def _plan(args: argparse.Namespace) -> int:
    from rfp_sim.planners import plan
    from rfp_sim.model.robot import Robot

    check_outputs({"--out": args.out}, {"--warm-start": args.warm_start, "--robot": args.robot,
                                        "--direction-file": args.direction_file})
    cone_vectors = cone_options.cone_vectors(args)
    robot = Robot.load(args.robot, payload=args.payload, whiteboard=_board(args))
    progress = args.verbose or sys.stdout.isatty()
    try:
        traj = plan(robot, args.objective, intervals=args.intervals, duration_s=args.duration,
                    solver=args.solver, hessian=args.hessian, polytope=args.polytope,
                    start_st_m=tuple(args.start), end_st_m=tuple(args.end),
                    cone_direction_deg=args.direction, cone_vectors=cone_vectors,
                    cone_half_angle_deg=args.half_angle, cone_planes=args.cone_planes,
                    velocity_scale=args.velocity_scale, torque_scale=args.torque_scale,
                    torque_headroom=args.torque_headroom,
                    range_headroom_rad=args.range_headroom,
                    baseline=args.baseline, warm_start=args.warm_start,
                    max_iter=args.max_iter, integrator=args.integrator,
                    one_sided=args.one_sided,
                    smoothing=args.smoothing, progress=progress)
    except PlanningFailed as e:
        failed = e.stats.get("trajectory")
        if args.keep_failed and failed is not None:
            failed.save(args.out)
            print(f"rfp-sim plan: wrote the failed last iterate to {args.out}", file=sys.stderr)
        raise
    traj.save(args.out)
    meta = traj.meta
    if args.json:
        print(json.dumps(meta.to_json()))
        return 0
    evals = ", ".join(f"{k} {v}" for k, v in (meta.n_evals or {}).items())
    print(f"{meta.objective} on {meta.robot} (payload {meta.payload_kg:g} kg, "
          f"{meta.solver}): {meta.status} in {meta.iterations} iterations, "
          f"{meta.solve_time_s or 0.0:.3f} s")
    print(f"objective value {meta.objective_value or float('nan'):.6g}; max constraint "
          f"violation {meta.max_constraint_violation or 0.0:.2e}; evaluations: {evals}")
    print(f"wrote {args.out}")
    return 0


def _margins(args: argparse.Namespace) -> int:
    from rfp_sim.plan.limits import limit_violations
    from rfp_sim.plan.margins import plan_margins
    from rfp_sim.plan.plant import robot_for_plan
    from rfp_sim.plan.trajectory import Trajectory

    traj = Trajectory.load(args.file)
    robot = robot_for_plan(traj, robot=args.robot, source=args.file)
    if args.robot is not None:
        traj = traj.retarget(robot)
    traj.check_robot(robot, source=args.file)
    outside = limit_violations(traj, robot)
    if outside:
        raise RfpSimError(f"{args.file} leaves the limits of {robot.name}: {'; '.join(outside)}"
                          " (its residual set is empty there; margins are not defined)")
    margins = plan_margins(traj, robot, args.polytope)
    if args.json:
        print(json.dumps({
            "file": args.file, "robot": robot.name, "objective": traj.meta.objective,
            "payload_kg": traj.meta.payload_kg, "polytope": args.polytope,
            "integrator": traj.integrator, "t": margins.t.tolist(),
            "margin_n": margins.margin_n.tolist(),
            "margin_before_n": margins.margin_before_n.tolist(),
            "margin_after_n": margins.margin_after_n.tolist(),
            "direction": margins.direction.tolist(), "mean_margin_n": margins.mean_n,
            "min_margin_n": margins.min_n, "motion_min_margin_n": margins.motion_min_n,
            "motion_min_t_s": margins.motion_min_t_s,
            "motion_mean_margin_n": margins.motion_mean_n, "failed": traj.failed}))
        return 0
    print(f"{args.file}: {traj.meta.objective} on {robot.name} ({traj.integrator}), "
          f"residual force polytope ({args.polytope}); margin (largest ball) at each node at "
          "the planned node torque, and along the motion just before and just after the node")
    print(f"{'node':>4} {'t [s]':>7} {'margin [N]':>11} {'before [N]':>11} {'after [N]':>10}"
          "  worst direction")
    for k, (t, r, b, a, d) in enumerate(zip(margins.t, margins.margin_n,
                                             margins.margin_before_n, margins.margin_after_n,
                                             margins.direction, strict=True)):
        print(f"{k + 1:4d} {t:7.3f} {r:11.2f} {b:11.2f} {a:10.2f}  {np.round(d, 3).tolist()}")
    print(f"nodes: mean {margins.mean_n:.2f} N, min {margins.min_n:.2f} N; along the motion: "
          f"mean {margins.motion_mean_n:.2f} N, min {margins.motion_min_n:.2f} N at "
          f"t = {margins.motion_min_t_s:.4f} s")
    return 0

