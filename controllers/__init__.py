"""Joint-space torque controllers for the closed loop: computed torque, feedforward + PD.

Each implements the simulator's :class:`rfp_sim.sim.controller.Controller` protocol (re-exported
here with :class:`~rfp_sim.sim.controller.ControlOutput`) through :class:`TorqueController`.
"""

from rfp_sim.controllers.base import TorqueController as TorqueController
from rfp_sim.controllers.computed_torque import ComputedTorque as ComputedTorque
from rfp_sim.controllers.defaults import default_controller as default_controller
from rfp_sim.controllers.feedforward_pd import FeedforwardPD as FeedforwardPD
from rfp_sim.controllers.gains import PDGains as PDGains
from rfp_sim.controllers.gains import design_gains as design_gains
from rfp_sim.controllers.saturation import TorqueSaturation as TorqueSaturation
from rfp_sim.sim.controller import Controller as Controller
from rfp_sim.sim.controller import ControlOutput as ControlOutput
