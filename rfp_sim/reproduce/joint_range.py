"""How far a plan's motion leaves the joint range between its nodes.

Direct transcription constrains the joint range at the nodes only (the paper's eq. 13, and
ours with a headroom of ``range_headroom_rad``); between nodes the motion the plan describes
(:meth:`~rfp_sim.plan.trajectory.Trajectory.sample`) may pass a limit. A tracked motion that
does so runs into MuJoCo's joint limit, whose constraint force then acts on the arm beside
the motors, so the report states the excursion of every plan it simulates.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory

#: Sampling step of the motion [s] (the simulation's physics step).
STEP_S = 1e-3


class RangeExcursion(NamedTuple):
    """The largest excursion beyond the joint range, at the nodes and along the motion."""

    node_rad: float  # max over nodes and joints of the distance beyond the range (≤ 0: inside)
    motion_rad: float  # the same over the motion sampled every STEP_S
    joint: int  # counting from 1: the joint of ``motion_rad``
    t_s: float  # when [s]


def range_excursion(traj: Trajectory, robot: Robot) -> RangeExcursion:
    r"""max over joints of :math:`\max(q - q_{max}, q_{min} - q)` at the nodes and along the
    motion (negative: the distance to the nearest limit, all inside)."""
    lim = robot.limits

    def beyond(q: np.ndarray) -> np.ndarray:  # (T, n) [rad]
        return np.maximum(q - lim.q_max, lim.q_min - q)

    t = np.arange(float(traj.t[0]), float(traj.t[-1]) + 0.5 * STEP_S, STEP_S)
    t = np.unique(np.concatenate([t, traj.t]))
    along = beyond(traj.sample(t).q)  # (T, n)
    k, j = np.unravel_index(int(np.argmax(along)), along.shape)
    return RangeExcursion(float(beyond(traj.q).max()), float(along[k, j]), int(j) + 1,
                          float(t[k]))
