r"""Feedforward inverse dynamics along the reference plus a joint PD on torques.

.. math:: \tau_{cmd} = \hat M(q_{ref})\, a_{ref} + \hat h(q_{ref}, v_{ref})
          + K_p (q_{ref} - q) + K_d (v_{ref} - v)

Unlike :class:`~rfp_sim.controllers.computed_torque.ComputedTorque` the feedback is not shaped by
M(q), so the gains are torques per error: K_p [N·m/rad], K_d [N·m·s/rad] — e.g.
``design_gains(ω, ζ, n).scaled(np.diag(model.mass_matrix(q0)))``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rfp_sim.controllers.base import TorqueController
from rfp_sim.controllers.gains import PDGains
from rfp_sim.controllers.saturation import TorqueSaturation
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot


class FeedforwardPD(TorqueController):
    """τ_ff(reference) from ``model`` plus PD; gains [N·m/rad], [N·m·s/rad]."""

    def __init__(self, model: Robot, gains: PDGains,
                 saturation: TorqueSaturation | None = None) -> None:
        super().__init__(saturation or TorqueSaturation.from_robot(model))
        self.model = model
        if gains.ki is not None:
            raise RfpSimError("FeedforwardPD has no integral term; pass gains with ki=None")
        self.gains = gains.checked(model.nq, model.name)
        self._pin_model = model.pin_model
        self._pin_data = model.pin_model.createData()

    def command(self, q: np.ndarray, v: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray,
                a_ref: np.ndarray) -> np.ndarray:
        kp, kd, _ = self.gains
        tau_ff = pin.rnea(self._pin_model, self._pin_data, q_ref, v_ref, a_ref)  # (n,) [N·m]
        return tau_ff + kp * (q_ref - q) + kd * (v_ref - v)
