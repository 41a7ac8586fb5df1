r"""Computed-torque (inverse-dynamics) control with PD feedback on the acceleration.

.. math:: \tau_{cmd} = \hat M(q)\,\big(a_{ref} + K_d (v_{ref} - v) + K_p (q_{ref} - q)\big)
          + \hat h(q, v)

evaluated by Pinocchio's RNEA on the *controller's* model :math:`\hat M, \hat h`, which may
differ from the simulated one (e.g. a payload the controller does not know about). With a
perfect model the error obeys :math:`\ddot e + K_d \dot e + K_p e = 0`; gains from
:func:`rfp_sim.controllers.gains.design_gains`. With ``gains.ki`` the acceleration also gets
:math:`K_i \int e\,dt`, integrated by the rectangle rule over the control period (no
anti-windup: under saturation the integral keeps growing, which is what a test of "can the
robot hold this force" wants to see).

Hot path (every control step): the errors (e, ė, Σe) live in one preallocated (3n,) buffer,
with the rectangle rule :math:`\int e\,dt = \Delta t \sum_j e_j` folded into the gains, and
the feedback is one product with the stacked gains
:math:`[\mathrm{diag}\,K_p \;\; \mathrm{diag}\,K_d \;\; \mathrm{diag}\,K_i \Delta t]`
(n, 3n): a command is five small numpy calls and one RNEA — the same sum as above up to the
order of the floating-point operations.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rfp_sim.controllers.base import TorqueController
from rfp_sim.controllers.gains import PDGains
from rfp_sim.controllers.saturation import TorqueSaturation
from rfp_sim.model.robot import Robot


class ComputedTorque(TorqueController):
    """Inverse dynamics of ``model`` plus PD acceleration feedback; gains [1/s²], [1/s]."""

    def __init__(self, model: Robot, gains: PDGains,
                 saturation: TorqueSaturation | None = None) -> None:
        super().__init__(saturation or TorqueSaturation.from_robot(model))
        self.model = model
        self.gains = gains.checked(model.nq, model.name)
        n = model.nq
        self._errors = np.zeros(3 * n)  # (3n,): e [rad], ė [rad/s], Σe over control steps [rad]
        self._e, self._e_dot, self._error_sum = (self._errors[i * n:(i + 1) * n]
                                                 for i in range(3))
        self._gain_matrix = np.zeros((n, 3 * n))  # (n, 3n), set with the period in reset()
        self._integrating = self.gains.ki is not None
        self._pin_model = model.pin_model
        self._pin_data = model.pin_model.createData()  # own workspace: model.pin_data stays free
        self.reset(self.control_period_s)

    @property
    def acceleration_gains(self) -> PDGains:
        """(K_p [1/s²], K_d [1/s], K_i [1/s³] or None), each (n,): the feedback on the
        acceleration, which :mod:`rfp_sim.prediction`'s linear model of the loop reads."""
        return self.gains

    def command(self, q: np.ndarray, v: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray,
                a_ref: np.ndarray) -> np.ndarray:
        e = self._e
        np.subtract(q_ref, q, e)  # (n,) [rad]
        np.subtract(v_ref, v, self._e_dot)  # (n,) [rad/s]
        if self._integrating:
            np.add(self._error_sum, e, self._error_sum)  # Δt Σe = ∫e dt
        a_cmd = np.dot(self._gain_matrix, self._errors)  # (n,) [rad/s²] K_p e + K_d ė + K_i ∫e
        a_cmd += a_ref
        return pin.rnea(self._pin_model, self._pin_data, q, v, a_cmd)  # a new array each call

    def reset(self, control_period_s: float = 1e-3) -> None:
        super().reset(control_period_s)
        self._errors[:] = 0.0
        kp, kd, ki = self.gains
        n = kp.shape[0]
        self._gain_matrix[:, :n] = np.diag(kp)
        self._gain_matrix[:, n:2 * n] = np.diag(kd)
        self._gain_matrix[:, 2 * n:] = 0.0 if ki is None else np.diag(ki * self.control_period_s)
