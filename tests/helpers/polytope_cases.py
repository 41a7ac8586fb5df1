"""Random polytope cases: a Jacobian, asymmetric torque limits and a torque in the box."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

#: Hypothesis strategies of the random cases: task dimension m, joint count n, seed.
DIMS = st.sampled_from([2, 3])
JOINTS = st.sampled_from([3, 6, 7])
SEEDS = st.integers(0, 2**32 - 1)


def random_case(m: int, n: int, seed: int, inside: float = 0.9, max_cond: float | None = 1e3
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """J (m, n) ~ U(-0.8, 0.8) (redrawn until cond(J) < ``max_cond`` unless None), limits
    τ_max ~ U(20, 200) [N m] and τ_min = −τ_max·U(0.5, 1.5), and τ at ``inside`` × the box's
    half-width around its middle (``inside`` > 1 puts some joints beyond their limits).
    Returns J, τ, τ_min, τ_max."""
    rng = np.random.default_rng(seed)
    while True:
        J = rng.uniform(-0.8, 0.8, size=(m, n))
        if max_cond is None or np.linalg.cond(J) < max_cond:
            break
    tau_max = rng.uniform(20.0, 200.0, n)
    tau_min = -tau_max * rng.uniform(0.5, 1.5, n)
    mid, half = 0.5 * (tau_max + tau_min), 0.5 * (tau_max - tau_min)
    tau = mid + inside * half * rng.uniform(-1.0, 1.0, n)
    return J, tau, tau_min, tau_max
