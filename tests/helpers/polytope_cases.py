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


def state_batch(seed: int, count: int, *, zero_forces: tuple[int, ...],
                degenerate: bool = False
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``count`` states of one arm's limits (those of ``random_case(3, 7, seed)``) for the
    batched routines: random J (3, 7) and τ at 0.9 × the box's half-width around its middle,
    state 1's J Jᵀ singular (two parallel task rows: the spectral path), forces [N] of random
    size and direction, zero at the states ``zero_forces``. ``degenerate`` adds a zero column
    of J at state 2, a negligible one (a joint axis through the EE point) at state 3, and τ
    beyond a limit (1.2 ×) at states 3, 7, .... Returns J, τ, τ_min, τ_max, f."""
    _, _, lo, hi = random_case(3, 7, seed)
    rng = np.random.default_rng(seed)
    J = np.stack([random_case(3, 7, seed + 1 + i)[0] for i in range(count)])  # (S, 3, 7)
    J[1, 2] = 2.0 * J[1, 1]  # rank 2
    beyond = np.zeros((count, 1), dtype=bool)
    if degenerate:
        J[2, :, 6] = 0.0
        J[3, :, 6] *= 1e-14
        beyond = np.arange(count)[:, None] % 4 == 3
    mid, half = 0.5 * (hi + lo), 0.5 * (hi - lo)
    tau = mid + half * rng.uniform(-1.0, 1.0, (count, 7)) * np.where(beyond, 1.2, 0.9)
    force = rng.normal(size=(count, 3)) * rng.uniform(1.0, 300.0, (count, 1))
    force[list(zero_forces)] = 0.0
    return J, tau, lo, hi, force
