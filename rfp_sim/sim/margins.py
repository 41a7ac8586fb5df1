r"""Residual-polytope margins of logged states, batched (planned nodes:
:mod:`rfp_sim.plan_margins`).

The margin of a state is the largest-ball radius of the residual force polytope built from the
**required torque of the current state**, :math:`\tau_{req} = M(q)\,a_{ref} + h(q, v)` of the
simulated plant — the torque this state needs to follow the reference, before feedback and
before any disturbance. Not τ_cmd: under a force f the controller already commands about
:math:`\tau_{req} - J^T f`, so a polytope built on τ_cmd would count f twice. With this choice
``inside_exact`` (f ∈ A(q, τ_req)) says whether computed torque can balance f within the limits,
i.e. it predicts saturation. All rows at once: one ``largest_ball`` call per method.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rfp_sim.polytope import admissible, largest_ball
from rfp_sim.robot import Robot


class Margins(NamedTuple):
    """Each (K,): radii [N] of both methods and whether the force is admissible (exact)."""

    exact_n: np.ndarray
    pinv_n: np.ndarray
    inside_exact: np.ndarray


def state_margins(robot: Robot, jac_full: np.ndarray, tau_required: np.ndarray,
                  f_world: np.ndarray) -> Margins:
    """Margins of K states: jac_full (K, 3, n) EE point Jacobians, tau (K, n), f (K, 3) [N]."""
    lim = robot.limits
    axes = list(robot.task_axes)
    J = jac_full[:, axes, :]  # (K, m, n)
    if J.shape[0] == 0:
        empty = np.zeros(0)
        return Margins(empty, empty, np.zeros(0, dtype=bool))
    exact = largest_ball(J, tau_required, lim.tau_min, lim.tau_max, "exact").radius_n
    pinv = largest_ball(J, tau_required, lim.tau_min, lim.tau_max, "pinv").radius_n
    inside = admissible(J, tau_required, lim.tau_min, lim.tau_max, f_world[:, axes])
    return Margins(np.asarray(exact), np.asarray(pinv), np.asarray(inside))
