"""Closed-loop MuJoCo simulation: configuration, the stepping core, its log, margins and
divergence. The controller is anything that follows :class:`Controller`."""

from rfp_sim.sim.config import SimConfig as SimConfig
from rfp_sim.sim.controller import Controller as Controller
from rfp_sim.sim.controller import ControlOutput as ControlOutput
from rfp_sim.sim.divergence import DivergenceMonitor as DivergenceMonitor
from rfp_sim.sim.hooks import StepHooks as StepHooks
from rfp_sim.sim.log import SimLog as SimLog
from rfp_sim.sim.loop import ClosedLoop as ClosedLoop
from rfp_sim.sim.margins import Margins as Margins
from rfp_sim.sim.margins import state_margins as state_margins
from rfp_sim.sim.metrics import RunSummary as RunSummary
from rfp_sim.sim.metrics import summarize as summarize
from rfp_sim.sim.runner import simulate as simulate
