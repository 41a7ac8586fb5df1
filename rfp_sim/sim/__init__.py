"""Closed-loop MuJoCo simulation: configuration, the stepping core, its log, metrics and
divergence. The controller is anything that follows :class:`Controller`.

Margins of the logged states: :func:`rfp_sim.plan.margins.state_margins`.
"""

from rfp_sim.sim.config import SimConfig as SimConfig
from rfp_sim.sim.controller import Controller as Controller
from rfp_sim.sim.controller import ControlOutput as ControlOutput
from rfp_sim.sim.divergence import DivergenceMonitor as DivergenceMonitor
from rfp_sim.sim.hooks import StepHooks as StepHooks
from rfp_sim.sim.log import SimLog as SimLog
from rfp_sim.sim.loop import ClosedLoop as ClosedLoop
from rfp_sim.sim.metrics import RunSummary as RunSummary
from rfp_sim.sim.metrics import summarize as summarize
from rfp_sim.sim.simulate import simulate as simulate
