r"""Whether a plan stays inside the joint range and the torque limits of a robot.

A plan made for one model and evaluated on another (or edited by hand) may leave them:
``rfp-sim margins`` refuses such a plan (the margins of a torque outside the limits are
meaningless: the residual set is empty), the scenarios warn and track it anyway.

A node k violates the joint range when :math:`q_{k,j} < q_{\min,j} - \epsilon_j` or
:math:`q_{k,j} > q_{\max,j} + \epsilon_j`, with
:math:`\epsilon_j = \text{tol}\,\max(1, |q_{\lim,j}|)` (IPOPT meets bounds to its own
relative tolerance); likewise for each planned τ_k.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rfp_sim.model.robot import Robot
    from rfp_sim.plan.trajectory import Trajectory

#: Relative slack on each limit.
LIMIT_RTOL = 1e-6


def _worst(values: np.ndarray, low: np.ndarray, high: np.ndarray, names: tuple[str, ...],
           label: str, unit: str) -> str | None:
    """One line on the worst excursion of ``values`` (K, n) outside [low, high] (n,), or None."""
    slack_low = LIMIT_RTOL * np.maximum(1.0, np.abs(np.where(np.isfinite(low), low, 0.0)))
    slack_high = LIMIT_RTOL * np.maximum(1.0, np.abs(np.where(np.isfinite(high), high, 0.0)))
    excess = np.maximum(low - slack_low - values, values - high - slack_high)  # (K, n)
    bad = excess > 0
    if not np.any(bad):
        return None
    k, j = np.unravel_index(int(np.argmax(np.where(bad, excess, -np.inf))), excess.shape)
    # 7 significant digits round each number by at most 5e-8 of it, well inside the 1e-6
    # slack it exceeds, so the printed value is outside the printed range too
    return (f"{label} of joint {names[j]} at node {k + 1} is {values[k, j]:.7g} {unit}, "
            f"outside [{low[j]:.7g}, {high[j]:.7g}] {unit} ({int(bad.sum())} values outside)")


def limit_violations(traj: Trajectory, robot: Robot) -> list[str]:
    """One message per violated kind (joint range, torque limits); empty when inside."""
    lim = robot.limits
    found = (_worst(traj.q, lim.q_min, lim.q_max, robot.joint_names, "q", "rad"),
             _worst(traj.tau, lim.tau_min, lim.tau_max, robot.joint_names, "tau", "N m"))
    return [msg for msg in found if msg is not None]
