r"""The robot a plan was made for (from its metadata); margins live in :mod:`rfp_sim.margins`."""

from __future__ import annotations

from typing import Any

from rfp_sim.robot import Robot
from rfp_sim.trajectory import Trajectory


def robot_for(traj: Trajectory) -> Robot:
    """Load the robot a trajectory was planned for (name and payload from its ``meta``)."""
    from rfp_sim.scene import Whiteboard

    meta = traj.meta
    board = (meta.get("task") or {}).get("whiteboard")
    fields: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v
                              for k, v in (board or {}).items()}
    whiteboard = Whiteboard(**fields) if board else True
    return Robot.load(meta.get("robot", "kuka_lwr4"), payload=float(meta.get("payload_kg", 0.0)),
                      whiteboard=whiteboard)
