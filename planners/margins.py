r"""The robot a plan was made for; per-node margins live in :mod:`rfp_sim.plan_margins`.

``NodeMargins``, ``node_margins`` and ``node_torques`` are imported here for the planner's
callers (``rfp-sim margins``, the tests).
"""

from __future__ import annotations

from rfp_sim.plan_margins import NodeMargins as NodeMargins
from rfp_sim.plan_margins import node_margins as node_margins
from rfp_sim.plan_margins import node_torques as node_torques
from rfp_sim.robot import Robot
from rfp_sim.trajectory import Trajectory


def robot_for(traj: Trajectory) -> Robot:
    """The robot a trajectory was planned for: :meth:`Robot.from_plan`."""
    return Robot.from_plan(traj)
