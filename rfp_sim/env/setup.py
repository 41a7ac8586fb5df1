"""Build the parts of an episode from :class:`~rfp_sim.env.settings.EpisodeSettings`.

The plant, the controller's model, the trajectory and the :class:`~rfp_sim.sim.ClosedLoop`
are made once per distinct setting and reused across episodes (loading a robot composes its
MJCF and builds Pinocchio; planning takes a solve). Robots are kept per process in
:func:`~rfp_sim.model.robot.cached_robot`'s cache, so study workers load each model once.

The planners (CasADi) are imported only when a plan must be made, and the controllers when the
loop is built, so making the environment from a saved plan stays light.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass

import numpy as np

from rfp_sim.disturbance.profiles import Disturbance
from rfp_sim.disturbance.specs import DisturbanceSpec
from rfp_sim.env.settings import EpisodeSettings
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot, cached_robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim import ClosedLoop, SimConfig
from rfp_sim.sim.buffers import planned_ee
from rfp_sim.sim.controller import Controller
from rfp_sim.sim.failure import FailureCriteria
from rfp_sim.sim.loop import DisturbanceDraw


def load_trajectory(settings: EpisodeSettings, robot: Robot) -> Trajectory:
    """The settings' trajectory: as given, from its file, or the cached plan of the objective."""
    traj = settings.trajectory
    if isinstance(traj, Trajectory):
        traj.check_robot(robot)
        return traj
    if traj is not None:
        if not os.path.isfile(traj):
            raise RfpSimError(f"trajectory file {os.fspath(traj)!r} does not exist; give a .npz "
                              "written by `rfp-sim plan`, or an objective to plan")
        return Trajectory.load(traj, robot=robot)
    from rfp_sim.planners.tracking import tracking_plan

    return tracking_plan(robot, settings.objective, use_cache=settings.use_cache)


@dataclass(frozen=True, eq=False)
class EpisodeParts:
    """The built plant, plan, closed loop and failure bounds of a setting."""

    robot: Robot
    trajectory: Trajectory
    loop: ClosedLoop
    criteria: FailureCriteria
    ee_planned: np.ndarray  # (K + 1, 3) [m] FK of the reference at every row of the loop


def disturbance_draw(scripted: DisturbanceSpec | Disturbance | None,
                     duration_s: float) -> Disturbance | DisturbanceDraw | None:
    """What :class:`ClosedLoop` takes: the disturbance itself, or a seeded draw of a spec."""
    if isinstance(scripted, DisturbanceSpec):
        return functools.partial(_draw, scripted, duration_s)
    return scripted


def _draw(spec: DisturbanceSpec, duration_s: float,
          rng: np.random.Generator) -> Disturbance | None:
    return spec.draw(rng, duration_s)


def episode_controller(settings: EpisodeSettings, robot: Robot) -> Controller:
    """A new controller of ``settings`` for the plant ``robot`` (its model leaves the payload
    out with ``unknown_payload``); a new object each call, since a controller keeps state."""
    from rfp_sim.controllers import default_controller

    model = cached_robot(settings.robot_name, 0.0) if settings.unknown_payload else None
    return default_controller(robot, bandwidth_rad_s=settings.bandwidth_rad_s,
                              damping=settings.damping, integral=settings.integral, model=model)


def build(settings: EpisodeSettings) -> EpisodeParts:
    """Plant, plan, controller and loop of ``settings`` (see the module docstring)."""
    robot = cached_robot(settings.robot_name, float(settings.payload_kg))
    traj = load_trajectory(settings, robot)
    controller = episode_controller(settings, robot)
    config = SimConfig(dt_s=settings.dt_s, control_period_s=settings.control_period_s)
    scripted = settings.spec()
    if isinstance(scripted, DisturbanceSpec):
        scripted.check_inside_run(traj.duration)  # a push after the plan's end is a mistake
    loop = ClosedLoop(robot, traj, controller, config,
                      disturbance=disturbance_draw(scripted, traj.duration))
    rows = traj.t[0] + config.dt_s * np.arange(loop.steps_planned + 1)
    criteria = FailureCriteria(settings.max_err_ee_m, settings.max_saturated_s)
    return EpisodeParts(robot, traj, loop, criteria, planned_ee(robot, traj.sample(rows).q))
