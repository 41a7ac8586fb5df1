"""The closed-loop scenarios' controller: computed torque with poles placed by python-control."""

from __future__ import annotations

from typing import TYPE_CHECKING

from rfp_sim.controllers.computed_torque import ComputedTorque
from rfp_sim.controllers.gains import design_gains

if TYPE_CHECKING:
    from rfp_sim.model.robot import Robot


def default_controller(robot: Robot, *, bandwidth_rad_s: float = 50.0, damping: float = 1.0,
                       integral: bool = True, model: Robot | None = None) -> ComputedTorque:
    r"""Computed torque for ``robot`` with error poles at bandwidth ω [rad/s] and damping ζ.

    ``integral=True`` adds ∫e with the third pole at −ω (see :mod:`rfp_sim.controllers.gains`).
    ``model`` is the controller's own model of the plant (for example the robot without its
    payload); None uses ``robot`` itself, a perfect model. The torque limits are the model's.
    """
    gains = design_gains(bandwidth_rad_s, damping, robot.nq, integral=integral)
    return ComputedTorque(model if model is not None else robot, gains)
