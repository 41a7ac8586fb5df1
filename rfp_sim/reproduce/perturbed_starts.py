"""Plans from perturbed initial guesses: how much a result depends on where the solver starts.

The planner starts from the board-path guess (:func:`rfp_sim.planners.initial_guess.board_path_guess`):
inverse kinematics at every node of the straight EE path, chained from a documented seed
configuration. Start ``k`` (1, 2, …) replaces that seed by the seed plus a Gaussian offset
of :data:`SEED_STD_RAD` per joint (``numpy.random.default_rng(k)``), then chains the IK along
the same path, so the guess is again on the board and satisfies the task, but on another
branch of the arm's redundancy; its velocities are the forward differences of the node
configurations (v_M = 0) and its torques the inverse dynamics of that motion. The problem is
then solved from it as a warm start (:func:`rfp_sim.planners.solve.solve`).

The paper pipeline's finite-difference derivatives take minutes a solve; its perturbed
starts are solved with exact derivatives (:attr:`Pipeline.finite_differences` off), which
changes the path of the solver, not the problem. Plans are stored beside the plan cache under
the problem's key and the start's number; a start that does not converge is stored as such.
"""

from __future__ import annotations

import contextlib
from dataclasses import replace
from pathlib import Path

import numpy as np

from rfp_sim.planners.api import planning_problem
from rfp_sim.planners.cache import cache_dir, cache_key
from rfp_sim.planners.initial_guess import IkSolver, seed_for, timing
from rfp_sim.planners.solve import solve
from rfp_sim.errors import PlanningFailed, RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.meta import PlanMeta
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.process.files import OutputError, write_json_atomic
from rfp_sim.reproduce.pipelines import Pipeline

#: Standard deviation of the offset added to each joint of the IK seed [rad].
SEED_STD_RAD = 0.3


def perturbed_guess(robot: Robot, problem: object, start: int) -> Trajectory:
    """The initial guess of start ``start`` (module docstring) as a trajectory."""
    p0, p1 = problem.task.p_start_m, problem.task.p_end_m  # type: ignore[attr-defined]
    rng = np.random.default_rng(start)
    seed = np.clip(seed_for(robot, p0) + rng.normal(0.0, SEED_STD_RAD, robot.nq),
                   robot.limits.q_min, robot.limits.q_max)
    ik = IkSolver(robot)
    q = []
    for s in timing(problem.num_points):  # type: ignore[attr-defined]
        seed = ik(p0 + s * (p1 - p0), seed=seed)
        q.append(seed)
    q_nodes = np.array(q)  # (M, n)
    h = problem.step_s  # type: ignore[attr-defined]
    v = np.zeros_like(q_nodes)
    v[:-1] = np.diff(q_nodes, axis=0) / h
    tau = np.array([robot.inverse_dynamics(q_nodes[k], v[k], (v[k + 1] - v[k]) / h)
                    for k in range(len(q_nodes) - 1)])  # (M-1, n)
    t = np.arange(len(q_nodes)) * h
    meta = PlanMeta.from_json({"robot": robot.name, "joint_names": list(robot.joint_names),
                               "integrator": "euler"})
    return Trajectory(t, q_nodes, v, tau, meta=meta)


def _paths(robot: Robot, problem: object, start: int) -> tuple[Path, Path]:
    digest = cache_key(robot, problem)[:16]  # type: ignore[arg-type]
    stem = f"{robot.name}-{problem.objective}-{digest}-start{start}"  # type: ignore[attr-defined]
    folder = cache_dir().parent / "perturbed"
    return folder / f"{stem}.npz", folder / f"{stem}.failed.json"


def perturbed_plan(robot: Robot, objective: str, pipeline: Pipeline, intervals: int,
                   start: int, *, use_cache: bool = True,
                   cone_kwargs: dict | None = None) -> Trajectory | None:
    """The plan of ``pipeline`` from start ``start`` (module docstring); None if that solve
    did not converge."""
    if start < 1:
        raise RfpSimError(f"start must be >= 1 (0 is the default guess), got {start}")
    exact = replace(pipeline, finite_differences=False)
    name = exact.objective(objective)
    kwargs = {"intervals": intervals, **exact.plan_kwargs(name, "ipopt")}
    if name == "gF":
        kwargs.update(cone_kwargs or {})
    robot, problem = planning_problem(robot, name, **kwargs)
    path, failed = _paths(robot, problem, start)
    if use_cache:
        if failed.is_file():
            return None
        try:
            if path.is_file():
                return Trajectory.load(path, robot=robot)
        except (RfpSimError, OSError):
            pass  # plan again below
    try:
        traj = solve(problem, robot, warm_start=perturbed_guess(robot, problem, start))
    except PlanningFailed as e:
        if use_cache:  # best effort, like the plan cache
            with contextlib.suppress(OSError, OutputError):
                write_json_atomic(failed, {"status": str(e.stats.get("status")),
                                           "iterations": e.stats.get("iterations")})
        return None
    if use_cache:
        with contextlib.suppress(OSError, OutputError):
            traj.save(path)
    return traj
