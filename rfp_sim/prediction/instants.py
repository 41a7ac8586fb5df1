"""Where and along what to probe a plan: one-sided instants and the worst force direction.

A trapezoidal plan's torque jumps at its interior nodes (the acceleration changes there), so an
instant is a time t* [s] and a side: ``"right"`` the motion just after t* (the default of
:meth:`~rfp_sim.plan.trajectory.Trajectory.sample`), ``"left"`` the limit from before it.
:func:`plan_instants` lists both sides of every node and the middle of every interval;
:func:`worst_direction` is the unit force direction of the smallest margin there (the
minimising row of :func:`~rfp_sim.polytope.largest_ball`), as a world 3-vector.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Reference, Trajectory
from rfp_sim.polytope import largest_ball

SIDES = ("right", "left")


class Instant(NamedTuple):
    """A time t* [s] of a plan and the side of it whose motion counts."""

    t_s: float
    side: str


def reference_at(traj: Trajectory, t_s: float, side: str = "right") -> Reference:
    """The plan's sampled motion at t* [s]; ``side="left"`` the limit from before t*.

    The right side of the last node is the rest the reference holds after the plan (v = a = 0,
    the node-torque convention's g(q_M)); the left side of the first node is the first node.
    """
    if side not in SIDES:
        raise RfpSimError(f"side must be one of {', '.join(SIDES)}, got {side!r}")
    if not (np.isfinite(t_s) and traj.t[0] <= t_s <= traj.t[-1]):
        raise RfpSimError(f"instant t* = {t_s} s lies outside the plan's "
                          f"[{traj.t[0]:g}, {traj.t[-1]:g}] s")
    if side == "left":
        at = float(np.nextafter(t_s, -np.inf)) if t_s > traj.t[0] else t_s
    else:
        at = float(np.nextafter(t_s, np.inf)) if t_s == traj.t[-1] else t_s
    return traj.sample(at)


def plan_instants(traj: Trajectory) -> list[Instant]:
    """Both sides of each node (only the right of the first, at rest before it) and the middle
    of each interval, in time order."""
    t = traj.t
    out = [Instant(float(t[0]), "right")]
    for k in range(1, traj.num_nodes):
        out.append(Instant(float(0.5 * (t[k - 1] + t[k])), "right"))
        out += [Instant(float(t[k]), "left"), Instant(float(t[k]), "right")]
    return out


def worst_direction(robot: Robot, ref: Reference, method: str = "exact") -> np.ndarray:
    """Unit force direction (3,) [world] of the smallest ``method`` margin of the reference
    state: M(q)a + h(q, v) against the limits, the EE Jacobian at q."""
    tau = robot.inverse_dynamics(ref.q, ref.v, ref.a)  # (n,)
    lim = robot.limits
    ball = largest_ball(robot.ee_jacobian(ref.q), tau, lim.tau_min, lim.tau_max, method)
    if not np.isfinite(ball.radius_n):
        raise RfpSimError(f"the {method} margin is {ball.radius_n} N here: no worst direction")
    u = np.zeros(3)
    u[list(robot.task_axes)] = ball.direction
    return u
