r"""When an onset prediction applies: the arm's deflection at onset and the joint range limits.

Every method predicts the onset on the reference (:mod:`.predict`), as if the arm stayed on it
(``static``, ``pinv``) or deviated from it linearly (``linear``). The linearised response of
the loop (:mod:`.response`) says how far the arm actually moves under the predicted push
s* û p(t): the joint error s* ε(t). Two things break the predictions there:

* a large **deflection** max_t,i |s* ε_i(t)| — the torque the loop needs changes with the
  state (M, J and the bias forces), which the static methods ignore altogether and the linear
  one to first order only; beyond :data:`MAX_DEFLECTION_RAD` neither is trusted;
* a joint reaching its **range limit**, q_ref − s* ε outside [q_min, q_max] at some step of
  the run — the range stop then carries part of the load instead of the motor, which no method
  models. Since q_ref − s ε is linear in s and the range is an interval, a joint that is inside
  its range on the reference and at s* is inside it for every smaller push too, so this is also
  the test "before onset".

:class:`Validity` reports both beside a prediction, with ``reliable`` False and a reason when
either applies — or when the controller's loop is not one the linear model covers
(:mod:`.feedback`), so the deflection is unknown. :func:`range_headroom` is a plan's smallest
distance to the range limits: a plan that rides within a few hundredths of a radian of a limit
makes most pushes' predictions fragile.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.prediction.grid import ReferenceGrid
from rfp_sim.prediction.response import LinearResponse

#: Largest predicted joint deflection [rad] at which a prediction is trusted. The linearisation
#: drops terms of second order in the deflection δ (1 − cos δ, δ − sin δ relative to δ: 1.1 %
#: and 0.4 % at 0.15 rad) and the static methods drop the first-order ones too; above this the
#: change of the arm's configuration under the push is no longer small against the 0.5 %–2 %
#: resolution of a measured onset.
MAX_DEFLECTION_RAD = 0.15


@dataclass(frozen=True)
class Validity:
    """Whether a prediction applies (module docstring); joints counted from 1."""

    deflection_rad: float  # max over the run and joints of |s* ε(t)| [rad]; NaN: not modelled
    deflection_joint: int | None  # the joint of that maximum
    range_joint: int | None  # first joint whose q_ref − s* ε leaves its range; None: none does
    range_t_s: float  # plan time [s] it first does (NaN if none)
    reliable: bool
    reason: str  # why the prediction is not reliable ("" when it is)


def unassessed(reason: str) -> Validity:
    """A prediction whose validity cannot be assessed (the reason says why): not reliable."""
    return Validity(float("nan"), None, None, float("nan"), False, reason)


def assess(robot: Robot, grid: ReferenceGrid, response: LinearResponse, direction: np.ndarray,
           onset_n: float) -> Validity:
    """Deflection and range limits under the push of ``onset_n`` [N] along ``direction`` (3,)."""
    if not np.isfinite(onset_n):
        return unassessed("no onset predicted within the run")
    eps, _ = response.along(direction)  # (J, n) [rad/N]
    deflection = onset_n * np.abs(eps)  # (J, n) [rad]
    j, i = np.unravel_index(int(np.argmax(deflection)), deflection.shape)
    max_rad = float(deflection[j, i])
    q = grid.q - onset_n * eps  # (J, n) [rad] the arm under the predicted push
    lim = robot.limits
    beyond = (q < lim.q_min) | (q > lim.q_max)  # (J, n)
    steps = np.flatnonzero(beyond.any(axis=1))
    range_joint, range_t = None, float("nan")
    reasons = []
    if steps.size:
        range_joint = int(np.flatnonzero(beyond[steps[0]])[0]) + 1
        range_t = float(grid.t_s[steps[0]])
        reasons.append(f"joint {range_joint} reaches its range limit at t = {range_t:.3f} s")
    if max_rad > MAX_DEFLECTION_RAD:
        reasons.append(f"deflection {max_rad:.3f} rad (joint {i + 1}) exceeds "
                       f"{MAX_DEFLECTION_RAD:g} rad")
    return Validity(max_rad, int(i) + 1, range_joint, range_t, not reasons, "; ".join(reasons))


class RangeHeadroom(NamedTuple):
    """A plan's smallest distance to the joint range limits; joints counted from 1."""

    headroom_rad: float  # min over the reference and joints of the distance to a limit [rad]
    joint: int | None  # the joint of that minimum (None: no joint has a finite range)
    t_s: float  # plan time [s] of that minimum
    limit: str  # "lower" or "upper" ("" without a finite range)


def range_headroom(robot: Robot, traj: Trajectory, *, dt_s: float = 1e-3) -> RangeHeadroom:
    """min over t and i of min(q_i(t) − q_min,i, q_max,i − q_i(t)) [rad] of the reference,
    sampled at the nodes and every ``dt_s`` [s] between them; negative when a joint is
    outside its range."""
    traj.check_robot(robot)
    t = np.union1d(traj.t, np.arange(traj.t[0], traj.t[-1], dt_s))  # (K,)
    q = traj.sample(t).q  # (K, n)
    lim = robot.limits
    room = np.stack([q - lim.q_min, lim.q_max - q])  # (2, K, n) [rad]
    if not np.isfinite(room).any():
        return RangeHeadroom(float("inf"), None, float("nan"), "")
    side, k, i = np.unravel_index(int(np.argmin(room)), room.shape)
    return RangeHeadroom(float(room[side, k, i]), int(i) + 1, float(t[k]),
                         ("lower", "upper")[int(side)])
