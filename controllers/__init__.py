"""Joint-space torque controllers for the closed loop: computed torque, feedforward + PD."""

from controllers.base import Controller as Controller
from controllers.base import ControlOutput as ControlOutput
from controllers.computed_torque import ComputedTorque as ComputedTorque
from controllers.defaults import default_controller as default_controller
from controllers.feedforward_pd import FeedforwardPD as FeedforwardPD
from controllers.gains import PDGains as PDGains
from controllers.gains import design_gains as design_gains
from controllers.saturation import TorqueSaturation as TorqueSaturation
