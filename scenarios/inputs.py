"""What a scenario tracks and with what: the plant, the plan (a file or planned) and the
controller."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from controllers import ComputedTorque, default_controller
from planners.cache import cached_plan
from rfp_sim.errors import RfpSimError
from rfp_sim.robot import Robot
from rfp_sim.trajectory import Trajectory

#: Objective planned when a scenario gets neither ``--traj`` nor ``--objective``.
DEFAULT_OBJECTIVE = "gE"
#: Plans made on the fly are tracked, so they use the transcription whose motion the
#: simulator reproduces with the planned torques (see :mod:`planners.transcription`), with a
#: small tie-break toward smooth motion (``PlanningProblem.smoothing``).
PLAN_INTEGRATOR, PLAN_SMOOTHING = "trapezoidal", 0.1


def tracking_plan(robot: Robot, objective: str, *, use_cache: bool = True) -> Trajectory:
    """The plan the scenarios and the demo track: the default task and horizon, planned with
    :data:`PLAN_INTEGRATOR` and :data:`PLAN_SMOOTHING`, reused from the plan cache."""
    return cached_plan(robot, objective, use_cache=use_cache, integrator=PLAN_INTEGRATOR,
                       smoothing=PLAN_SMOOTHING)


def load_inputs(args: argparse.Namespace) -> tuple[Robot, Trajectory]:
    """The plant and the trajectory to track (from ``--traj`` or planned)."""
    if not (np.isfinite(args.payload) and args.payload >= 0):
        raise RfpSimError(f"--payload must be a non-negative mass in kg, got {args.payload}")
    robot = Robot.load(args.robot, payload=args.payload)
    if args.traj:
        traj = Trajectory.load(args.traj, robot=robot)
        if traj.failed:
            print(f"warning: {args.traj} is marked failed by its planner", file=sys.stderr)
        return robot, traj
    objective = args.objective or DEFAULT_OBJECTIVE
    return robot, tracking_plan(robot, objective, use_cache=not args.no_cache)


def make_controller(args: argparse.Namespace, robot: Robot) -> ComputedTorque:
    """Computed torque (with ∫e unless ``--no-integral``) on the plant or payload-free model."""
    model = Robot.load(args.robot, payload=None) if args.unknown_payload else None
    return default_controller(robot, bandwidth_rad_s=args.bandwidth, damping=args.damping,
                              integral=not args.no_integral, model=model)
