r"""What the polytope predicts for an impulse sweep: the largest push each direction can take.

At the impulse's peak time t_c the plan's state (q, v, a) = reference(t_c) needs
:math:`\tau_{req} = M(q)\,a + h(q, v)` of the plant; a force f is admissible when
:math:`\tau_{min} \le \tau_{req} - J(q)^T f \le \tau_{max}`. Along the force direction
:math:`\hat u(\theta)` of a push from angle θ, the largest admissible magnitude is the directional
margin :math:`s^*(\hat u)` (:func:`rfp_sim.polytope.directional_margin`, exact set): a peak
above it cannot be balanced by the joints at t_c, so the controller saturates.
"""

from __future__ import annotations

import numpy as np

from rfp_sim.disturbance.directions import force_direction_from_angle
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.polytope import directional_margin


def predicted_peak_n(robot: Robot, trajectory: Trajectory, center_s: float,
                     angles_deg: np.ndarray) -> np.ndarray:
    """Directional margins [N] (A,) at t_0 + ``center_s`` for pushes from ``angles_deg`` (A,);
    NaN where the push has no component in the task space."""
    ref = trajectory.sample(float(trajectory.t[0] + center_s))
    tau = robot.inverse_dynamics(ref.q, ref.v, ref.a)  # (n,) [N·m]
    J = robot.ee_jacobian(ref.q)  # (m, n), task axes
    axes = list(robot.task_axes)
    angles = np.atleast_1d(np.asarray(angles_deg, dtype=float))
    u = np.stack([force_direction_from_angle(float(a), dim=3)[axes] for a in angles])  # (A, m)
    lim = robot.limits
    out = np.full(len(angles), np.nan)  # a push with no component in the task space: NaN
    ok = np.linalg.norm(u, axis=1) > 1e-12
    if ok.any():
        count = int(ok.sum())
        out[ok] = directional_margin(np.broadcast_to(J, (count, *J.shape)),
                                     np.broadcast_to(tau, (count, tau.shape[0])),
                                     lim.tau_min, lim.tau_max, u[ok], "exact")
    return out
