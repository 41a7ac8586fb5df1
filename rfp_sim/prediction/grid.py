r"""The reference along a run's control steps: what every prediction method is evaluated on.

At each control step t_j of the :class:`~rfp_sim.prediction.window.RunWindow`
(:meth:`~rfp_sim.prediction.window.RunWindow.control_offsets`) the grid holds the reference the
controller sees — q_ref(t_j), a_ref(t_j) and v_ref(t_j − Δt/2), the half-step shift of
:class:`~rfp_sim.sim.ClosedLoop` (``SimConfig.integrator_consistent_reference``; v_ref(t_j)
without it) — sampled on the run's part of the plan, the torque that motion needs,

.. math:: \tau_{ref}(t_j) = M(q_{ref})\,a_{ref} + h(q_{ref}, v_{ref}),

which is what a loop tracking the reference exactly commands, the EE point's linear Jacobian
J(q_ref) (3, n) in world axes, and the push's unit-peak profile p(t_j).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.prediction.pushes import PushProfile
from rfp_sim.prediction.window import RunWindow
from rfp_sim.sim import SimConfig


class ReferenceGrid(NamedTuple):
    """The reference at the J control steps of one run (module docstring); n joints."""

    t_s: np.ndarray  # (J,) plan time [s]
    q: np.ndarray  # (J, n) [rad]
    v: np.ndarray  # (J, n) [rad/s], as the controller sees it
    a: np.ndarray  # (J, n) [rad/s²]
    tau_nm: np.ndarray  # (J, n) [N·m] τ_ref
    jacobian: np.ndarray  # (J, 3, n) EE point, world axes
    shape: np.ndarray  # (J,) push profile p(t_j), peak 1
    period_s: float  # control period Δt_c [s]


def reference_grid(robot: Robot, traj: Trajectory, window: RunWindow, push: PushProfile,
                   config: SimConfig) -> ReferenceGrid:
    """The :class:`ReferenceGrid` of ``window`` (its own Pinocchio data: ``robot`` is not
    touched)."""
    part = window.part(traj)
    offsets = window.control_offsets(config)  # (J,) [s] from the run's start
    t = window.start_s + offsets  # (J,) plan time, as the loop samples its reference
    q, v, a = part.sample(t)
    if config.integrator_consistent_reference:
        v = part.sample(t - 0.5 * config.dt_s).v  # as rfp_sim.sim.buffers does
    model = robot.pin_model
    data = model.createData()
    n, frame = robot.nq, robot.pin_frame_id
    tau = np.empty((t.shape[0], n))
    jac = np.empty((t.shape[0], 3, n))
    for j in range(t.shape[0]):
        tau[j] = pin.rnea(model, data, q[j], v[j], a[j])
        jac[j] = pin.computeFrameJacobian(model, data, q[j], frame,
                                          pin.LOCAL_WORLD_ALIGNED)[:3]
    shape = push.shape(offsets, window.center_s - window.start_s)  # (J,)
    return ReferenceGrid(t, q, v, a, tau, jac, shape, config.dt_s * config.control_every)
