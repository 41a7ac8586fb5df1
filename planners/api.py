"""``planners.plan``: the one-call Python API used by ``rfp-sim plan``, ``rfp-sim demo`` and
the closed-loop scenarios.

.. code-block:: python

    from rfp_sim.planners import plan
    traj = plan("kuka_lwr4", "gE", payload_kg=2.0)      # -> rfp_sim.plan.trajectory.Trajectory
    traj.save("ge.npz")

Raises :class:`~rfp_sim.errors.PlanningFailed` (with ``.problem`` and ``.stats``; the last
iterate, marked failed, is ``.stats["trajectory"]``) when the solver does not converge.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from rfp_sim.planners.cone_spec import unit_rows
from rfp_sim.planners.problem import (
    DEFAULT_END_ST_M,
    DEFAULT_START_ST_M,
    RANGE_HEADROOM_RAD,
    TORQUE_HEADROOM,
    ConeSpec,
    PlanningProblem,
    ProblemError,
    Task,
)
from rfp_sim.planners.solve import solve
from rfp_sim.model.compose import DEFAULT_ROBOT
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory


def planning_problem(
    robot: Robot | str = DEFAULT_ROBOT,
    objective: str = "gA",
    *,
    intervals: int = 10,
    duration_s: float = 1.0,
    solver: str = "ipopt",
    hessian: str = "exact",
    polytope: str = "exact",
    payload_kg: float | None = None,
    start_st_m: tuple[float, float] = DEFAULT_START_ST_M,
    end_st_m: tuple[float, float] = DEFAULT_END_ST_M,
    cone_direction_deg: float = 0.0,
    cone_vectors: Sequence[float] | Sequence[Sequence[float]] | None = None,
    cone_half_angle_deg: float = 30.0,
    cone_planes: int = 8,
    velocity_scale: float = 1.0,
    torque_scale: float = 1.0,
    torque_headroom: float = TORQUE_HEADROOM,
    range_headroom_rad: float = RANGE_HEADROOM_RAD,
    baseline: str | None = None,
    max_iter: int = 500,
    integrator: str = "trapezoidal",
    smoothing: float = 0.0,
    one_sided: bool | None = None,
) -> tuple[Robot, PlanningProblem]:
    """The robot and the :class:`PlanningProblem` on its whiteboard that :func:`plan` solves.

    ``robot`` is a loaded :class:`Robot` (its payload and whiteboard are used; ``payload_kg``
    must then be None or equal) or a model name (loaded with ``payload_kg``, default 0).
    Start/end are whiteboard coordinates (s, t) [m]; the cone parameters apply to g_F: a push
    from ``cone_direction_deg``, or ``cone_vectors`` — one 3-D force vector, or one per node
    (N + 1 of them) for a time-varying cone (:mod:`rfp_sim.planners.cone_spec`).
    """
    if not isinstance(robot, Robot):
        robot = Robot.load(robot, payload=payload_kg or 0.0)
    carried = robot.payload.mass_kg if robot.payload else 0.0
    if payload_kg is not None and abs(payload_kg - carried) > 1e-12:
        raise ProblemError(f"payload_kg={payload_kg} differs from the loaded robot's payload "
                           f"{carried} kg; load the robot with Robot.load(..., payload=kg)")
    board = robot.whiteboard
    if board is None:
        raise ProblemError(f"robot {robot.name!r} has no whiteboard (task space of dimension "
                           f"{robot.task_dim}); the planner needs the 3-D whiteboard task")
    problem = PlanningProblem(
        robot=robot.name, payload_kg=carried, objective=objective, intervals=intervals,
        duration_s=duration_s, task=Task(board, start_st_m, end_st_m),
        polytope=polytope, cone=ConeSpec(cone_direction_deg, cone_half_angle_deg, cone_planes,
                                          unit_rows(cone_vectors)),
        velocity_scale=velocity_scale, torque_scale=torque_scale,
        torque_headroom=torque_headroom, range_headroom_rad=range_headroom_rad, solver=solver,
        hessian=hessian,
        baseline=baseline, max_iter=max_iter, integrator=integrator,
        smoothing=smoothing, one_sided=one_sided)
    return robot, problem


def plan(
    robot: Robot | str = DEFAULT_ROBOT,
    objective: str = "gA",
    *,
    warm_start: Trajectory | str | os.PathLike[str] | None = None,
    progress: bool = False,
    history: bool = False,
    **options: Any,
) -> Trajectory:
    """Plan one trajectory on the robot's whiteboard.

    ``options`` are the keywords of :func:`planning_problem` (``intervals``, ``duration_s``,
    ``solver``, ``integrator``, ...). ``warm_start`` is a trajectory (or its file) to start
    the solver from; ``progress`` prints the iterations; ``history`` records them in
    ``meta.history`` (objective and infeasibility per iterate, the paper's Fig. 6).
    """
    robot, problem = planning_problem(robot, objective, **options)
    if warm_start is not None and not isinstance(warm_start, Trajectory):
        warm_start = Trajectory.load(warm_start)  # checked as a guess by warm_start_guess
    return solve(problem, robot, warm_start=warm_start, progress=progress, history=history)

