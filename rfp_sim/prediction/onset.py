r"""Saturation onset by bisection, beside the directional margins that predict it.

At an instant t* of a plan, along a unit force direction û, the *predicted* onset is the
directional margin of the admissible set (:func:`~rfp_sim.polytope.directional_margin`)

.. math:: s^*(t^*) = \max\{ s \ge 0 : \tau_{min} \le \tau_{ref}(t^*) - J(q_{ref})^T s\hat u
          \le \tau_{max} \}

built on the torque the *reference* needs there, :math:`\tau_{ref} = M(q)a + h(q, v)` at
(q, v, a) = the plan's sampled motion at t* (:meth:`~rfp_sim.trajectory.Trajectory.sample`;
for a trapezoidal plan at a node this is the planned τ_k). ``side="left"`` takes the motion's
limit from before t* — the acceleration of the previous interval at a node — where the planned
torque jumps.

The *measured* onset is the smallest magnitude F of a push F p(t) û (:mod:`.pushes`, peak at
t*) for which the closed loop — :class:`~rfp_sim.sim.ClosedLoop` with the given controller,
started on the reference at the last node at rest before the push (the plan's start, for a
motion) and run until the push is over plus ``tail_s`` — commands a torque outside the limits
at any step (or diverges); a run stops at its first saturated step. The bisection starts from
the bracket [s*(1 − b), s*(1 + b)], widens it geometrically until its lower end holds and its
upper end saturates, and halves it until (hi − lo) ≤ ``rtol``·lo; ``onset_n`` is the bracket's
midpoint.

For a slow ramp and a stiff loop the feedback balances the push quasi-statically and the exact
margin predicts the onset; a fast push, a soft loop or the pinv zonotope (which contains the
exact set) do not, and the result says by how much. On a moving plan the push stays near its
peak for a while around t* while the margin changes, so the loop saturates where F p(t) first
meets the margin along u — at most s*(t*), and below it where the margin falls near t* (the
left and right sides of a node where the planned torque jumps).
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from rfp_sim.directions import unit_vector
from rfp_sim.errors import RfpSimError
from rfp_sim.polytope import directional_margin
from rfp_sim.robot import Robot
from rfp_sim.sim import ClosedLoop, SimConfig
from rfp_sim.sim.controller import Controller
from rfp_sim.trajectory import Reference, Trajectory
from rfp_sim.prediction.instants import reference_at
from rfp_sim.prediction.pushes import PushProfile, RampPush


class OnsetResult(NamedTuple):
    """Predicted and measured saturation onset along one direction at one instant."""

    t_s: float  # t* [s], plan time
    side: str  # which one-sided motion the prediction used at t*
    direction: np.ndarray  # (3,) unit force direction, world frame
    directional_margin_exact_n: float  # [N] prediction of the exact set
    directional_margin_pinv_n: float  # [N] prediction of the pinv zonotope
    onset_low_n: float  # [N] largest magnitude tried that did not saturate
    onset_high_n: float  # [N] smallest magnitude tried that saturated
    simulations: int  # closed-loop runs used

    @property
    def onset_n(self) -> float:
        """Measured onset [N]: the midpoint of the final bracket."""
        return 0.5 * (self.onset_low_n + self.onset_high_n)

    def relative_error(self, method: str = "exact") -> float:
        """(prediction − measured) / measured: > 0 where the margin promises too much."""
        predicted = self.directional_margin_exact_n if method == "exact" else \
            self.directional_margin_pinv_n
        return predicted / self.onset_n - 1.0


def predicted_margins(robot: Robot, ref: Reference, direction: np.ndarray) -> tuple[float, float]:
    """Exact and pinv directional margins [N] along ``direction`` (3,) of the reference state."""
    tau = robot.inverse_dynamics(ref.q, ref.v, ref.a)  # (n,)
    J = robot.ee_jacobian(ref.q)  # (m, n), task axes
    u = direction[list(robot.task_axes)]  # (m,)
    lim = robot.limits
    return tuple(float(directional_margin(J, tau, lim.tau_min, lim.tau_max, u, method))
                 for method in ("exact", "pinv"))  # type: ignore[return-value]


def _window(traj: Trajectory, t_s: float, push: PushProfile,
            tail_s: float) -> tuple[Trajectory, float, float]:
    """The plan from its last rest node before the push, the push centre and the run length
    [s]. A run starts at rest because the simulator compares the first state with the
    reference half a step earlier, where a sampled plan holds its first node at rest."""
    before, after = push.window()
    at_rest = np.flatnonzero(np.all(traj.v[:-1] == 0.0, axis=1) & (traj.t[:-1] <= t_s - before))
    k0 = int(at_rest[-1]) if at_rest.size else 0
    part = Trajectory(traj.t[k0:], traj.q[k0:], traj.v[k0:], traj.tau[k0:], traj.meta)
    start = float(traj.t[k0])
    return part, t_s - start, t_s + after + tail_s - start


def _saturates(loop: ClosedLoop, chunk: int = 25) -> bool:
    """Run ``loop`` until a command leaves the limits (True), it diverges (True) or it ends."""
    loop.reset()
    lo, hi = loop.controller.saturation.tau_min, loop.controller.saturation.tau_max
    while not loop.done:
        k0 = loop.k
        loop.step(steps=chunk)
        tau = loop.current().tau_cmd[k0:loop.k]  # (chunk, n) commands of these steps
        if np.any((tau < lo) | (tau > hi)):
            return True
    return loop.diverged


def saturation_onset(robot: Robot, traj: Trajectory, controller: Controller,
                     direction: np.ndarray, t_s: float, *, push: PushProfile | None = None,
                     side: str = "right", rtol: float = 0.01, bracket: float = 0.05,
                     tail_s: float = 0.05, config: SimConfig | None = None,
                     max_simulations: int = 40) -> OnsetResult:
    """Bisect the smallest push along ``direction`` (3,) peaking at ``t_s`` that saturates.

    ``robot`` is the plant, ``controller`` tracks ``traj``; ``push`` defaults to a 150 ms
    :class:`~rfp_sim.prediction.pushes.RampPush`; ``config`` sets dt and the control period
    (its duration is replaced by the window's). See the module docstring.
    """
    traj.check_robot(robot)
    if not (0 < rtol < 1 and 0 < bracket < 1):
        raise RfpSimError(f"rtol and bracket must lie in (0, 1), got {rtol} and {bracket}")
    u = unit_vector(direction, "force direction")
    if u.shape != (3,):
        raise RfpSimError(f"force direction must be a 3-vector, got {u.tolist()}")
    push = push or RampPush()
    exact, pinv = predicted_margins(robot, reference_at(traj, t_s, side), u)
    if not (np.isfinite(exact) and exact > 0):
        raise RfpSimError(f"the exact directional margin at t* = {t_s} s along {u.tolist()} "
                          f"is {exact} N: no finite onset to bracket")
    part, center, duration = _window(traj, t_s, push, tail_s)
    run_config = replace(config or SimConfig(), duration_s=duration, compute_margins=False)
    runs = 0

    def saturates(magnitude_n: float) -> bool:
        nonlocal runs
        if runs >= max_simulations:
            raise RfpSimError(f"no 1 % bracket of the onset after {max_simulations} simulations "
                              f"(last bracket up to {magnitude_n:.4g} N)")
        runs += 1
        loop = ClosedLoop(robot, part, controller, run_config,
                          disturbance=push.disturbance(u, magnitude_n, center))
        return _saturates(loop)

    lo, hi = exact * (1.0 - bracket), exact * (1.0 + bracket)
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
    return OnsetResult(float(t_s), side, u, exact, pinv, float(lo), float(hi), runs)
