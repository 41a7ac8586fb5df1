r"""The measured saturation onset: the smallest push peak at which the closed loop saturates.

A push F p(t) û (:mod:`.pushes`, peak 1 at t*, û a unit force direction in the world frame) of
peak F [N] *saturates* the loop when :class:`~rfp_sim.sim.ClosedLoop` with the given controller
— started on the reference at the last node at rest before the push and run until the push is
over plus ``tail_s`` (:mod:`.window`, the run the predictions of :mod:`.predict` describe) —
commands a torque outside the controller's limits at some step, or diverges; a run stops at its
first saturated step. The *measured onset* is the smallest such F, found by bisection in
MuJoCo: from the bracket [g(1 − b), g(1 + b)] around a first guess g (by default the ``linear``
prediction, or ``static`` where the linear model does not cover the controller), widened
geometrically until its lower end holds and its upper end saturates, then halved until
(hi − lo) ≤ ``rtol``·lo (:data:`ONSET_RTOL`, 0.5 %); ``onset_n`` is the bracket's midpoint.
The run at the upper end gives the first saturated step's time and joint.

For a slow ramp and a stiff loop the feedback balances the push quasi-statically and the
``static`` prediction meets the onset; a fast push or a soft loop saturates earlier (the
feedback lags and overshoots, the arm deflects), which ``linear`` accounts for to first order.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from rfp_sim.disturbance.directions import unit_vector
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.prediction.predict import OnsetPredictor
from rfp_sim.prediction.pushes import PushProfile, RampPush
from rfp_sim.prediction.window import TAIL_S
from rfp_sim.sim import ClosedLoop, SimConfig
from rfp_sim.sim.controller import Controller

#: Relative width of the final bracket of a measured onset, (hi − lo) / lo.
ONSET_RTOL = 0.005


class MeasuredOnset(NamedTuple):
    """The bisected onset along one direction of a push peaking at t*; joints from 1."""

    t_s: float  # t*, the push's peak [s], plan time
    direction: np.ndarray  # (3,) unit force direction, world frame
    onset_low_n: float  # [N] largest peak tried that did not saturate
    onset_high_n: float  # [N] smallest peak tried that saturated
    saturation_t_s: float  # plan time [s] of the first saturated command at onset_high_n
    joint: int | None  # the joint of that command (largest excess); None if the run diverged
    diverged: bool  # the run at onset_high_n diverged instead of saturating
    simulations: int  # closed-loop runs used

    @property
    def onset_n(self) -> float:
        """Measured onset [N]: the midpoint of the final bracket."""
        return 0.5 * (self.onset_low_n + self.onset_high_n)


class _Run(NamedTuple):
    """One run's outcome: its first saturated step (-1: none) and joint (-1: none)."""

    step: int
    joint: int
    diverged: bool

    @property
    def saturated(self) -> bool:
        return self.step >= 0 or self.diverged


def _run(loop: ClosedLoop, chunk: int = 25) -> _Run:
    """Run ``loop`` until a command leaves the limits, it diverges or it ends."""
    loop.reset()
    lo, hi = loop.controller.saturation.tau_min, loop.controller.saturation.tau_max
    while not loop.done:
        k0 = loop.k
        loop.step(steps=chunk)
        tau = loop.current().tau_cmd[k0:loop.k]  # (chunk, n) commands of these steps
        excess = np.maximum(lo - tau, tau - hi)  # (chunk, n) [N·m], > 0 outside the limits
        rows = np.flatnonzero(np.any(excess > 0.0, axis=1))
        if rows.size:
            row = int(rows[0])
            return _Run(k0 + row, int(np.argmax(excess[row])), False)
    return _Run(-1, -1, loop.diverged)


def saturation_onset(robot: Robot, traj: Trajectory, controller: Controller,
                     direction: np.ndarray, t_s: float, *, push: PushProfile | None = None,
                     rtol: float = ONSET_RTOL, bracket: float = 0.05, tail_s: float = TAIL_S,
                     config: SimConfig | None = None, guess_n: float | None = None,
                     max_simulations: int = 40) -> MeasuredOnset:
    """Bisect the smallest push along ``direction`` (3,) peaking at ``t_s`` that saturates.

    ``robot`` is the plant, ``controller`` tracks ``traj``; ``push`` defaults to a 150 ms
    :class:`~rfp_sim.prediction.pushes.RampPush`; ``config`` sets dt and the control period
    (its duration is replaced by the window's); ``guess_n`` [N] centres the first bracket
    (default: a prediction, see the module docstring). See the module docstring.
    """
    traj.check_robot(robot)
    if not (0 < rtol < 1 and 0 < bracket < 1):
        raise RfpSimError(f"rtol and bracket must lie in (0, 1), got {rtol} and {bracket}")
    u = unit_vector(direction, "force direction")
    if u.shape != (3,):
        raise RfpSimError(f"force direction must be a 3-vector, got {u.tolist()}")
    push = push or RampPush()
    config = config or SimConfig()
    predictor = OnsetPredictor(robot, traj, controller, t_s, push=push, config=config,
                               tail_s=tail_s)
    if guess_n is None:
        method = "static" if predictor.response is None else "linear"
        guess_n = predictor.predict(u, method).onset_n
    if not (np.isfinite(guess_n) and guess_n > 0):
        raise RfpSimError(f"the first guess of the onset at t* = {t_s} s along {u.tolist()} "
                          f"is {guess_n} N: no finite onset to bracket")
    window = predictor.window
    part, center = window.part(traj), window.center_s - window.start_s
    run_config = replace(config, duration_s=window.duration_s, compute_margins=False)
    runs: dict[float, _Run] = {}

    def saturates(magnitude_n: float) -> bool:
        if len(runs) >= max_simulations:
            raise RfpSimError(f"no {100 * rtol:g} % bracket of the onset after "
                              f"{max_simulations} simulations (last bracket up to "
                              f"{magnitude_n:.4g} N)")
        loop = ClosedLoop(robot, part, controller, run_config,
                          disturbance=push.disturbance(u, magnitude_n, center))
        runs[magnitude_n] = _run(loop)
        return runs[magnitude_n].saturated

    lo, hi = guess_n * (1.0 - bracket), guess_n * (1.0 + bracket)
    if saturates(lo):  # widen downward; hi is then always a magnitude seen to saturate
        if saturates(0.0):
            raise RfpSimError(f"the plan saturates near t* = {t_s} s without any push")
        lo, hi = lo * (1.0 - 2 * bracket), lo
        while saturates(lo):
            lo, hi = lo * (1.0 - 2 * bracket), lo
    else:
        while not saturates(hi):
            lo, hi = hi, hi * (1.0 + 2 * bracket)
    while hi - lo > rtol * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if saturates(mid) else (mid, hi)
    top = runs[hi]
    when = float(window.start_s + top.step * config.dt_s) if top.step >= 0 else float("nan")
    return MeasuredOnset(float(t_s), u, float(lo), float(hi), when,
                         top.joint + 1 if top.joint >= 0 else None, top.diverged, len(runs))
