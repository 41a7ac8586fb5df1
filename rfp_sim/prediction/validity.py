r"""When an onset prediction applies: checks of its assumptions, each with a stated rule.

Every method predicts the onset on the reference (:mod:`.predict`), as if the arm stayed on it
(``static``, ``pinv``) or deviated from it linearly (``linear``). The linearised response of
the loop (:mod:`.response`) says how far the arm actually moves under the predicted push
s* û p(t): the joint error s* ε(t). A prediction is flagged (``reliable`` False, with the
reason and the name of each check in :attr:`Validity.flags`) by these rules:

* ``range`` — a joint reaches its **range limit**, q_ref − s* ε outside [q_min, q_max] at
  some step of the run: the range stop then carries part of the load instead of the motor,
  which no method models. Since q_ref − s ε is linear in s and the range is an interval, a
  joint inside its range on the reference and at s* is inside it for every smaller push too,
  so this is also the test "before onset".
* ``deflection`` — a large **deflection** max_t,i |s* ε_i(t)| above
  :data:`MAX_DEFLECTION_RAD`: the change of the arm's configuration is no longer small.
* ``deflected`` — the prediction is inconsistent with the state it implies: the plant's own
  torque at the deflected state (full inverse dynamics and the push's moment arms at
  q_ref − s* ε, :mod:`.deflected`) implies an onset more than :data:`CLAIMED_RTOL` away from
  s*. For ``linear`` this is the second-order part it drops (the moment arm frozen at the
  reference); for ``static`` and ``pinv`` also the loop's transient, which they assume away.
* ``zonotope`` — (``pinv`` only) its margin exceeds the exact set's (``static``) by more than
  :data:`CLAIMED_RTOL`: the zonotope contains the exact set, so it promises forces the joints
  cannot balance.
* ``unassessed`` — the controller's loop is not one the linear model covers
  (:mod:`.feedback`), no onset is predicted within the run, or the reference alone leaves the
  limits: the checks above cannot be made.

:func:`range_headroom` is a plan's smallest distance to the range limits: a plan that rides
within a few hundredths of a radian of a limit makes most pushes' predictions fragile.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.prediction.deflected import deflected_onset
from rfp_sim.prediction.grid import ReferenceGrid
from rfp_sim.prediction.response import LinearResponse

#: Largest predicted joint deflection [rad] at which a prediction is trusted. The linearisation
#: drops terms of second order in the deflection δ (1 − cos δ, δ − sin δ relative to δ: 1.1 %
#: and 0.4 % at 0.15 rad) and the static methods drop the first-order ones too; above this the
#: change of the arm's configuration under the push is no longer small against the 0.5 %–2 %
#: resolution of a measured onset.
MAX_DEFLECTION_RAD = 0.15

#: The accuracy [relative] an onset prediction claims: the ``deflected`` and ``zonotope`` checks
#: flag a prediction whose own model, evaluated where its assumption is weakest, puts the onset
#: further from it than this (the tolerance within which a researcher treats a predicted onset
#: as the measured one; four times the 0.5 % bracket of a measured onset).
CLAIMED_RTOL = 0.02

#: Names of the checks (module docstring), in the order their reasons are given.
FLAGS = ("unassessed", "range", "deflection", "deflected", "zonotope")


@dataclass(frozen=True)
class Validity:
    """Whether a prediction applies (module docstring); joints counted from 1."""

    deflection_rad: float  # max over the run and joints of |s* ε(t)| [rad]; NaN: not modelled
    deflection_joint: int | None  # the joint of that maximum
    range_joint: int | None  # first joint whose q_ref − s* ε leaves its range; None: none does
    range_t_s: float  # plan time [s] it first does (NaN if none)
    deflected_onset_n: float  # [N] the onset the torque at the deflected state implies (NaN: none)
    reliable: bool
    reason: str  # why the prediction is not reliable ("" when it is), "; "-separated
    flags: tuple[str, ...] = ()  # the checks that fired, from FLAGS

    def flagged(self, flag: str, reason: str) -> Validity:
        """This validity with the check ``flag`` (one of :data:`FLAGS`) fired for ``reason``."""
        return replace(self, reliable=False, flags=(*self.flags, flag),
                       reason="; ".join(r for r in (self.reason, reason) if r))


def unassessed(reason: str) -> Validity:
    """A prediction whose validity cannot be assessed (the reason says why): not reliable."""
    return Validity(float("nan"), None, None, float("nan"), float("nan"), True, ""
                    ).flagged("unassessed", reason)


def assess(robot: Robot, grid: ReferenceGrid, response: LinearResponse, direction: np.ndarray,
           onset_n: float, tau_min: np.ndarray, tau_max: np.ndarray) -> Validity:
    """The ``range``, ``deflection`` and ``deflected`` checks (module docstring) of the onset
    ``onset_n`` [N] predicted along ``direction`` (3,) against the limits ``tau_min``,
    ``tau_max`` (n,) [N·m]."""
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
    if steps.size:
        range_joint = int(np.flatnonzero(beyond[steps[0]])[0]) + 1
        range_t = float(grid.t_s[steps[0]])
    implied = deflected_onset(robot, grid, response, direction, onset_n, tau_min, tau_max)
    out = Validity(max_rad, int(i) + 1, range_joint, range_t, implied.onset_n, True, "")
    if range_joint is not None:
        out = out.flagged("range", f"joint {range_joint} reaches its range limit at "
                                   f"t = {range_t:.3f} s")
    if max_rad > MAX_DEFLECTION_RAD:
        out = out.flagged("deflection", f"deflection {max_rad:.3f} rad (joint {i + 1}) exceeds "
                                        f"{MAX_DEFLECTION_RAD:g} rad")
    change = implied.onset_n / onset_n - 1.0
    if not abs(change) <= CLAIMED_RTOL:
        out = out.flagged("deflected", f"at the state it deflects the arm to, the plant's "
                                       f"torque reaches the limits at {implied.onset_n:.1f} N "
                                       f"({100 * change:+.1f} % of the prediction)")
    return out


def zonotope_check(validity: Validity, pinv_n: float, static_n: float) -> Validity:
    """``validity`` of the ``pinv`` onset ``pinv_n`` [N] with the ``zonotope`` check against
    the exact set's ``static_n`` [N] (module docstring)."""
    excess = pinv_n / static_n - 1.0 if static_n > 0.0 else float("inf")
    if np.isfinite(pinv_n) and not excess <= CLAIMED_RTOL:
        return validity.flagged("zonotope", f"the zonotope contains the exact set and promises "
                                            f"{100 * excess:+.1f} % over it ({static_n:.1f} N): "
                                            f"forces the joints cannot balance")
    return validity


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
