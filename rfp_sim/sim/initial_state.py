"""An initial state given by a user (``q0`` / ``v0`` of a reset), checked before MuJoCo sees it.

MuJoCo copies whatever array it is given and resets the state on its first non-finite value;
a wrong length is a raw NumPy error. Here ``q0`` must be n finite joint angles [rad] within the
model's joint ranges and ``v0`` n finite joint speeds [rad/s]; anything else is a
:class:`~rfp_sim.errors.SimulationError` naming the setting.
"""

from __future__ import annotations

import numpy as np

from rfp_sim.errors import SimulationError
from rfp_sim.model.robot import Robot
from rfp_sim.sim.shown import shown_pair


def _vector(name: str, value: object, n: int, what: str) -> np.ndarray:
    try:
        x = np.array(value, dtype=float)  # a copy: the caller's array is left alone
    except (TypeError, ValueError):
        raise SimulationError(f"{name} must be {n} finite {what}, got {value!r}") from None
    if x.shape != (n,):
        raise SimulationError(f"{name} must be {n} finite {what}, got shape {x.shape}")
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise SimulationError(f"{name} must be {n} finite {what}, got {name}[{bad[0]}] = "
                              f"{x[bad[0]]}")
    return x


def checked_q0(robot: Robot, q0: object) -> np.ndarray:
    """``q0`` (n,) [rad]: finite and inside every joint's range."""
    q = _vector("q0", q0, robot.nq, "joint angles [rad]")
    lim = robot.limits
    outside = np.flatnonzero((q < lim.q_min) | (q > lim.q_max))
    if outside.size:
        j = int(outside[0])
        low, high = float(lim.q_min[j]), float(lim.q_max[j])
        shown, bound = shown_pair(float(q[j]), low if q[j] < low else high)
        lo, hi = (bound, f"{high:.3g}") if q[j] < low else (f"{low:.3g}", bound)
        raise SimulationError(
            f"q0 of joint {j + 1} ({robot.joint_names[j]}) is {shown} rad, outside its "
            f"range [{lo}, {hi}] rad")
    return q


def checked_v0(robot: Robot, v0: object) -> np.ndarray:
    """``v0`` (n,) [rad/s]: finite."""
    return _vector("v0", v0, robot.nq, "joint speeds [rad/s]")
