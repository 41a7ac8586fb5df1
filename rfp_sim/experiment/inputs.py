"""What a scenario tracks and with what: the plant, the plan (a file or planned) and the
controller."""

from __future__ import annotations

import argparse
import warnings

from rfp_sim.controllers import ComputedTorque, default_controller
from rfp_sim.planners.tracking import tracking_plan
from rfp_sim.errors import ModelError, RfpSimWarning, TrajectoryError
from rfp_sim.model.compose import DEFAULT_ROBOT, resolve_model_path
from rfp_sim.model.robot import Robot
from rfp_sim.model.variants import bundled_variant
from rfp_sim.plan.limits import limit_violations
from rfp_sim.plan.plant import robot_for_plan
from rfp_sim.plan.tracked import DEFAULT_OBJECTIVE
from rfp_sim.plan.trajectory import Trajectory


def load_inputs(args: argparse.Namespace) -> tuple[Robot, Trajectory]:
    """The plant and the trajectory to track (from ``--traj`` or planned).

    A plan file is tracked on the model it names (:func:`~rfp_sim.plan.plant.robot_for_plan`: same
    content hash). ``--payload`` overrides the plan's payload with a warning; ``--robot``
    naming another model is refused unless ``--allow-other-robot`` (then it warns too). A plan
    outside the plant's joint range or torque limits is tracked with a warning.
    """
    if not args.traj:
        robot = Robot.load(args.robot or DEFAULT_ROBOT, payload=args.payload or 0.0)
        objective = args.objective or DEFAULT_OBJECTIVE
        return robot, tracking_plan(robot, objective, use_cache=not args.no_cache)
    traj = Trajectory.load(args.traj)
    if args.robot is not None and not args.allow_other_robot:
        _refuse_other_robot(traj, args.robot, args.traj)
    robot = robot_for_plan(traj, robot=args.robot, payload_kg=args.payload, source=args.traj)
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


def _refuse_other_robot(traj: Trajectory, requested: str, source: str) -> None:
    """Raise unless ``--robot`` names the model the plan was made for (the same bundled name,
    or the same MJCF file)."""
    planned = traj.meta.model_source or traj.meta.robot
    if planned is None or _same_model(requested, planned):
        return
    raise TrajectoryError(
        f"{source} was planned for {planned}, not for --robot {requested}; tracking it on "
        "another arm (other limits and dynamics) needs --allow-other-robot")


def _same_model(requested: str, planned: str) -> bool:
    """The same name, or the same MJCF file (a bundled variant is its own model, not its
    base's file)."""
    if requested == planned:
        return True
    path = resolve_model_path(requested).resolve()  # an unknown --robot is its own error
    if bundled_variant(requested) is not None or bundled_variant(planned) is not None:
        return False
    try:
        return resolve_model_path(planned).resolve() == path
    except ModelError:  # the plan's model is gone: robot_for_plan says so
        return False


def make_controller(args: argparse.Namespace, robot: Robot) -> ComputedTorque:
    """Computed torque (with ∫e unless ``--no-integral``) on the plant or payload-free model."""
    model = (Robot.load(robot.source, ee_site=robot.ee_site, payload=None)
             if args.unknown_payload else None)
    return default_controller(robot, bandwidth_rad_s=args.bandwidth, damping=args.damping,
                              integral=not args.no_integral, model=model)
