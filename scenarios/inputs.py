"""What a scenario tracks and with what: the plant, the plan (a file or planned) and the
controller."""

from __future__ import annotations

import argparse
import warnings

from controllers import ComputedTorque, default_controller
from planners.cache import cached_plan
from rfp_sim.errors import RfpSimWarning
from rfp_sim.models import DEFAULT_ROBOT
from rfp_sim.plan_limits import limit_violations
from rfp_sim.robot import Robot
from rfp_sim.trajectory import Trajectory

#: Objective planned when a scenario gets neither ``--traj`` nor ``--objective``.
DEFAULT_OBJECTIVE = "gE"
#: Plans made on the fly are tracked, so they use the transcription whose motion the
#: simulator reproduces with the planned torques (see :mod:`planners.transcription`), as the
#: smoothest motion that keeps 95 % of the objective's gain over g_A
#: (``PlanningProblem.smoothing``).
PLAN_INTEGRATOR, PLAN_SMOOTHING = "trapezoidal", 0.05


def tracking_plan(robot: Robot, objective: str, *, use_cache: bool = True) -> Trajectory:
    """The plan the scenarios and the demo track: the default task and horizon, planned with
    :data:`PLAN_INTEGRATOR` and :data:`PLAN_SMOOTHING`, reused from the plan cache."""
    return cached_plan(robot, objective, use_cache=use_cache, integrator=PLAN_INTEGRATOR,
                       smoothing=PLAN_SMOOTHING)


def load_inputs(args: argparse.Namespace) -> tuple[Robot, Trajectory]:
    """The plant and the trajectory to track (from ``--traj`` or planned).

    A plan file is tracked on the model it names (:meth:`Robot.from_plan`: same content hash);
    ``--robot``/``--payload`` override it with a warning. A plan outside the plant's joint
    range or torque limits is tracked with a warning.
    """
    if not args.traj:
        robot = Robot.load(args.robot or DEFAULT_ROBOT, payload=args.payload or 0.0)
        objective = args.objective or DEFAULT_OBJECTIVE
        return robot, tracking_plan(robot, objective, use_cache=not args.no_cache)
    traj = Trajectory.load(args.traj)
    robot = Robot.from_plan(traj, robot=args.robot, payload_kg=args.payload, source=args.traj)
    if robot.sha256 != traj.meta.model_sha256 and traj.meta.model_sha256 is not None:
        traj = traj.retarget(robot)  # an explicit override, already warned about
    traj.check_robot(robot, source=args.traj)
    for problem in limit_violations(traj, robot):
        warnings.warn(f"{args.traj}: {problem}; tracking it anyway", RfpSimWarning,
                      stacklevel=2)
    if traj.failed:
        warnings.warn(f"{args.traj} is marked failed by its planner", RfpSimWarning,
                      stacklevel=2)
    return robot, traj


def make_controller(args: argparse.Namespace, robot: Robot) -> ComputedTorque:
    """Computed torque (with ∫e unless ``--no-integral``) on the plant or payload-free model."""
    model = (Robot.load(robot.source, ee_site=robot.ee_site, payload=None)
             if args.unknown_payload else None)
    return default_controller(robot, bandwidth_rad_s=args.bandwidth, damping=args.damping,
                              integral=not args.no_integral, model=model)
