"""The robot a plan was made for: its composed model reloaded and checked by content hash."""

from __future__ import annotations

import warnings
from pathlib import Path

from rfp_sim.errors import RfpSimWarning, TrajectoryError
from rfp_sim.model.compose import DEFAULT_ROBOT, bundled_robots
from rfp_sim.model.robot import Robot
from rfp_sim.plan.meta import PlanMeta
from rfp_sim.plan.trajectory import Trajectory


def robot_for_plan(plan: Trajectory | PlanMeta, *, robot: str | None = None,
               payload_kg: float | None = None, source: str = "the plan") -> Robot:
    """Reload the composed model a plan was made for, and check it is the same model.

    The model is the plan's ``model_source`` (a bundled name or an MJCF path; the robot name
    for files without one), with its payload, whiteboard and EE site. Raises
    :class:`~rfp_sim.errors.TrajectoryError` when the file is gone or its content hash
    differs from the plan's ``model_sha256``; a plan without a hash (an older file) warns
    (:class:`~rfp_sim.errors.RfpSimWarning`) and is not checked.

    ``robot`` or ``payload_kg`` override the plan's (the ``--robot``/``--payload`` options):
    that model is loaded with a warning and not compared by content; pair it with
    :meth:`~rfp_sim.plan.trajectory.Trajectory.retarget`.
    """
    meta = plan.meta if isinstance(plan, Trajectory) else plan
    name = meta.model_source or meta.robot or DEFAULT_ROBOT
    payload = meta.payload_kg if payload_kg is None else payload_kg
    board = meta.whiteboard if meta.whiteboard is not None else True
    overridden = (robot is not None and robot != name) or payload != meta.payload_kg
    if overridden:
        loaded = Robot.load(robot or name, ee_site=meta.ee_site, payload_kg=payload,
                            whiteboard=board)
        warnings.warn(f"{source} was planned on {name} with payload {meta.payload_kg:g} kg; "
                      f"using {loaded.source} with payload {payload:g} kg as asked",
                      RfpSimWarning, stacklevel=2)
        return loaded
    if meta.model_source is not None and meta.model_source not in bundled_robots() \
            and not Path(meta.model_source).is_file():
        raise TrajectoryError(
            f"{source} was planned on {meta.model_source}, which no longer exists; "
            "pass --robot NAME_OR_PATH to evaluate it on another model")
    loaded = Robot.load(name, ee_site=meta.ee_site, payload_kg=payload, whiteboard=board)
    if meta.model_sha256 is None:
        warnings.warn(f"{source} has no model hash (an older file): assuming it was planned "
                      f"on {loaded.source}, payload {payload:g} kg", RfpSimWarning,
                      stacklevel=2)
    elif meta.model_sha256 != loaded.sha256:
        raise TrajectoryError(
            f"{source} was planned on {name} with content hash {meta.model_sha256[:12]}, "
            f"but that model now hashes to {loaded.sha256[:12]} (the file changed); plan "
            "again, or pass --robot NAME_OR_PATH to evaluate it on the current model")
    return loaded
