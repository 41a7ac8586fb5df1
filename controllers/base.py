r"""A base for joint-torque controllers that implements :class:`rfp_sim.sim.controller.Controller`.

A :class:`TorqueController` maps the measured state and the reference to an unsaturated command
τ_cmd [N·m]; its :class:`~rfp_sim.controllers.saturation.TorqueSaturation` clips it to the limits,

.. math:: \tau_{applied} = \mathrm{clip}(\tau_{cmd}, \tau_{min}, \tau_{max})

and flags each joint whose command was outside. Calling the controller returns all three as a
:class:`~rfp_sim.sim.controller.ControlOutput`. The simulation loop calls
:meth:`TorqueController.command` on the hot path and clips into MuJoCo's ``ctrl`` itself (same
result, fewer temporaries).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np

from rfp_sim.controllers.saturation import TorqueSaturation
from rfp_sim.sim.controller import ControlOutput

if TYPE_CHECKING:
    from rfp_sim.plan.trajectory import Reference


class TorqueController(ABC):
    """A joint-space torque controller with actuator saturation."""

    def __init__(self, saturation: TorqueSaturation) -> None:
        self.saturation = saturation
        self.control_period_s = 1e-3

    @abstractmethod
    def command(self, q: np.ndarray, v: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray,
                a_ref: np.ndarray) -> np.ndarray:
        """Unsaturated τ_cmd (n,) [N·m] from state q [rad], v [rad/s] and the reference."""

    def __call__(self, q: np.ndarray, v: np.ndarray, ref: Reference) -> ControlOutput:
        """τ_cmd, τ_applied and the saturation flags for one state and reference."""
        return self.saturation(self.command(q, v, ref.q, ref.v, ref.a))

    def reset(self, control_period_s: float = 1e-3) -> None:
        """Forget internal state (integrators, filters) before a run; ``command`` will then be
        called every ``control_period_s`` [s]."""
        self.control_period_s = float(control_period_s)
