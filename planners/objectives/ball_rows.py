"""Joints whose EE Jacobian column is not identically zero: the columns that enter the rows.

The symbolic rows themselves are :mod:`rfp_sim.polytope.symbolic_rows`. A structurally zero
column (the EE on a joint's axis, like the LWR's joint 7) constrains nothing; it is found by
evaluating J at random configurations and dropped.
"""

from __future__ import annotations

import numpy as np

from rfp_sim.model.robot import Robot


def active_columns(robot: Robot, samples: int = 8, seed: int = 0) -> tuple[int, ...]:
    """Joints whose Jacobian column is not identically zero (checked at random q)."""
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.limits.q_min, -np.pi)
    hi = np.minimum(robot.limits.q_max, np.pi)
    norms = np.zeros(robot.nq)
    for _ in range(samples):
        jac = robot.ee_jacobian(rng.uniform(lo, hi))
        norms = np.maximum(norms, np.linalg.norm(jac, axis=0))
    return tuple(int(i) for i in np.flatnonzero(norms > 1e-9))
