r"""The closed-loop run a push's onset is measured on, and the control steps it is predicted at.

A push f(t) = s p(t) û peaking at t* [s] (plan time; p from :mod:`.pushes`) is nonzero in
[t* − before, t* + after] (:meth:`~rfp_sim.prediction.pushes.RampPush.window`). The run
starts on the reference at the plan's last node *at rest* at or before t* − before (the plan's
first node if none is), because the simulator compares its first state with the reference half
a step earlier, where a sampled plan holds that node at rest; it ends ``tail_s`` after the push.
Measurement (:func:`~rfp_sim.prediction.onset.saturation_onset`) and prediction
(:mod:`~rfp_sim.prediction.predict`) use this one window, so they look at the same commands:
the control steps

.. math:: t_j = t_{start} + j\,\Delta t_c, \qquad j = 0, 1, \dots, \quad
          j\,\Delta t_c < t_{end} - t_{start}

with Δt_c the control period (:attr:`rfp_sim.sim.SimConfig.control_every` physics steps), the
times at which :class:`~rfp_sim.sim.ClosedLoop` evaluates its controller.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rfp_sim.errors import RfpSimError
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.prediction.pushes import PushProfile
from rfp_sim.sim import SimConfig

#: Time the runs go on after the push has ended [s] (the feedback torque is still settling).
TAIL_S = 0.05


class RunWindow(NamedTuple):
    """Where a push's run starts and ends, in plan time [s]."""

    start_node: int  # index of the node at rest the run starts on
    start_s: float  # plan time of that node [s]
    center_s: float  # t*, the push's peak [s]
    end_s: float  # end of the run [s]

    @property
    def duration_s(self) -> float:
        """Length of the run [s]."""
        return self.end_s - self.start_s

    def part(self, traj: Trajectory) -> Trajectory:
        """The plan from the run's start node on (the run's trajectory, time from its start)."""
        k0 = self.start_node
        return Trajectory(traj.t[k0:], traj.q[k0:], traj.v[k0:], traj.tau[k0:], traj.meta)

    def control_offsets(self, config: SimConfig) -> np.ndarray:
        """Times t_j − t_start [s] (J,) of the run's control steps, as the loop computes them
        (the scripted force is evaluated there)."""
        steps = config.num_steps(self.duration_s)  # physics steps the loop runs
        return config.dt_s * np.arange(0, steps, config.control_every)  # (J,)


def run_window(traj: Trajectory, center_s: float, push: PushProfile,
               tail_s: float = TAIL_S) -> RunWindow:
    """The :class:`RunWindow` of ``push`` peaking at ``center_s`` [s] on ``traj``."""
    if not (np.isfinite(center_s) and traj.t[0] <= center_s <= traj.t[-1]):
        raise RfpSimError(f"push peak t* = {center_s} s lies outside the plan's "
                          f"[{traj.t[0]:g}, {traj.t[-1]:g}] s")
    if not (np.isfinite(tail_s) and tail_s >= 0):
        raise RfpSimError(f"tail must be a number of seconds >= 0, got {tail_s}")
    before, after = push.window()
    at_rest = np.flatnonzero(np.all(traj.v[:-1] == 0.0, axis=1)
                             & (traj.t[:-1] <= center_s - before))
    k0 = int(at_rest[-1]) if at_rest.size else 0
    return RunWindow(k0, float(traj.t[k0]), float(center_s), float(center_s + after + tail_s))
