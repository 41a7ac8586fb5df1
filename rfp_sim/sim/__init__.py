"""Closed-loop MuJoCo simulation: configuration, the loop, its log, metrics and divergence.

Margins of the logged states: :func:`rfp_sim.margins.state_margins`.
"""

from rfp_sim.sim.config import SimConfig as SimConfig
from rfp_sim.sim.divergence import DivergenceMonitor as DivergenceMonitor
from rfp_sim.sim.log import SimLog as SimLog
from rfp_sim.sim.metrics import RunSummary as RunSummary
from rfp_sim.sim.metrics import summarize as summarize
from rfp_sim.sim.runner import StepHooks as StepHooks
from rfp_sim.sim.runner import simulate as simulate
