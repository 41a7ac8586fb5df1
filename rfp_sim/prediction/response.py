r"""The tracking loop's response to a push, linearised along the reference (DESIGN.md §5).

Computed torque with a perfect model under a push f = s û p(t) on the EE: linearised about the
reference (q = q_ref − e, v = v_ref − ė), the error is linear in the magnitude, e = s ε(t), and
the command is :math:`\tau \approx \tau_{ref} + s\,g(t)` with

.. math::

    \ddot\varepsilon &= -(K_p \varepsilon + K_d \dot\varepsilon + K_i \textstyle\int\varepsilon)
                        - M^{-1} J^T \hat u\, p(t), \\
    g &= M\,(K_p \varepsilon + K_d \dot\varepsilon + K_i \textstyle\int\varepsilon)
         - \frac{\partial \tau_{ID}}{\partial q}\varepsilon
         - \frac{\partial \tau_{ID}}{\partial v}\dot\varepsilon

(M, J and the RNEA derivatives of ``pinocchio.computeRNEADerivatives`` at the reference of
:mod:`.grid`). ε is integrated with the loop's own discrete scheme at the control step Δt:
the controller's rectangle rule for ∫ε (Σ includes the current step) and MuJoCo's
semi-implicit Euler,

.. math::

    \Sigma_j = \Sigma_{j-1} + \varepsilon_j, \quad
    b_j = K_p\varepsilon_j + K_d\dot\varepsilon_j + K_i\,\Delta t\,\Sigma_j, \quad
    \dot\varepsilon_{j+1} = \dot\varepsilon_j - \Delta t\,(b_j + M_j^{-1}J_j^T\hat u\,p_j), \quad
    \varepsilon_{j+1} = \varepsilon_j + \Delta t\,\dot\varepsilon_{j+1},

from ε = ε̇ = 0 at the run's start (on the reference, at rest). With the controller run every
physics step this is the loop's own recursion to first order in s; with a longer control period
it treats the held torque as if the plant stepped at the control period.

The response is linear in û, so :class:`LinearResponse` holds the three unit responses to a
push along world x, y and z (ε, ε̇, the command's change g and the error's acceleration
ε̈_j = −(b_j + M_j⁻¹J_jᵀû p_j) over the step after t_j, where :mod:`.deflected` evaluates the
plant), and :meth:`LinearResponse.along` combines them for any direction
(a few (J, n) sums). It ignores the change of M, J and the derivatives with the deflection and
any contact with the joint range limits, which is why :mod:`.validity` checks the deflection
s ε, the range along it and the plant's torque at the deflected state (:mod:`.deflected`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rfp_sim.model.robot import Robot
from rfp_sim.prediction.feedback import FeedbackGains
from rfp_sim.prediction.grid import ReferenceGrid


@dataclass(frozen=True, eq=False)
class LinearResponse:
    """Unit responses to a push along world x, y, z at the grid's J control steps."""

    eps_rad_per_n: np.ndarray  # (J, n, 3) ε: joint error q_ref − q per N of push [rad/N]
    eps_dot_per_n: np.ndarray  # (J, n, 3) ε̇ [rad/(s·N)]
    torque_nm_per_n: np.ndarray  # (J, n, 3) g: change of the command per N [N·m/N]
    eps_ddot_per_n: np.ndarray  # (J, n, 3) ε̈ over the step after t_j [rad/(s²·N)]

    def along(self, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """ε (J, n) [rad/N] and g (J, n) [N·m/N] for a push along ``direction`` (3,) [world]."""
        u = np.asarray(direction, dtype=float)
        return self.eps_rad_per_n @ u, self.torque_nm_per_n @ u

    def motion_along(self, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """ε [rad/N], ε̇ [rad/(s·N)] and ε̈ [rad/(s²·N)], each (J, n), along ``direction``
        (3,) [world]: the joint error's motion per N of push."""
        u = np.asarray(direction, dtype=float)
        return self.eps_rad_per_n @ u, self.eps_dot_per_n @ u, self.eps_ddot_per_n @ u


def linear_response(robot: Robot, grid: ReferenceGrid, gains: FeedbackGains) -> LinearResponse:
    """The three unit responses of the loop with ``gains`` along ``grid`` (module docstring)."""
    model = robot.pin_model
    data = model.createData()
    count, n = grid.q.shape
    mass = np.empty((count, n, n))  # (J, n, n) M = ∂τ_ID/∂a
    d_q = np.empty((count, n, n))  # (J, n, n) ∂τ_ID/∂q
    d_v = np.empty((count, n, n))  # (J, n, n) ∂τ_ID/∂v
    drive = np.empty((count, n, 3))  # (J, n, 3) M⁻¹ Jᵀ: joint acceleration per N along x, y, z
    for j in range(count):
        dq, dv, da = pin.computeRNEADerivatives(model, data, grid.q[j], grid.v[j], grid.a[j])
        d_q[j], d_v[j], mass[j] = dq, dv, da
        drive[j] = np.linalg.solve(mass[j], grid.jacobian[j].T)
    dt = grid.period_s
    kp, kd, ki_dt = gains.kp[:, None], gains.kd[:, None], gains.ki[:, None] * dt  # (n, 1)
    eps = np.zeros((count, n, 3))
    eps_dot = np.zeros((count, n, 3))
    eps_ddot = np.zeros((count, n, 3))
    feedback = np.zeros((count, n, 3))  # (J, n, 3) b_j [rad/s² per N]
    e, e_dot, total = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    for j in range(count):
        total += e
        eps[j], eps_dot[j] = e, e_dot
        b = kp * e + kd * e_dot + ki_dt * total
        feedback[j] = b
        eps_ddot[j] = -(b + drive[j] * grid.shape[j])
        e_dot = e_dot + dt * eps_ddot[j]
        e = e + dt * e_dot
    torque = mass @ feedback - d_q @ eps - d_v @ eps_dot  # (J, n, 3)
    return LinearResponse(eps, eps_dot, torque, eps_ddot)
