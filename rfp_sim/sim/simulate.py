"""One whole closed-loop run: :func:`simulate` steps a :class:`~rfp_sim.sim.loop.ClosedLoop`
from the first node to the end (or a divergence) and returns its :class:`SimLog`."""

from __future__ import annotations

import numpy as np

from rfp_sim.disturbance.profiles import Disturbance
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim.config import SimConfig
from rfp_sim.sim.controller import Controller
from rfp_sim.sim.hooks import StepHooks
from rfp_sim.sim.log import SimLog
from rfp_sim.sim.loop import ClosedLoop


def simulate(robot: Robot, trajectory: Trajectory, controller: Controller,
             disturbance: Disturbance | None = None, config: SimConfig | None = None, *,
             hooks: StepHooks | None = None, q0: np.ndarray | None = None,
             v0: np.ndarray | None = None) -> SimLog:
    """Track ``trajectory`` on ``robot``'s MuJoCo model; returns the per-step :class:`SimLog`.

    ``robot`` is the plant (its payload is simulated); the controller carries its own model.
    The initial state defaults to the first node (q_1, v_1). The loop itself is described in
    :mod:`rfp_sim.sim.loop`.
    """
    loop = ClosedLoop(robot, trajectory, controller, config, disturbance=disturbance,
                      hooks=hooks)
    loop.reset(q0=q0, v0=v0)
    loop.step(steps=loop.steps_planned)
    return loop.log()
