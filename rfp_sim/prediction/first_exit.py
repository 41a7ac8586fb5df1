r"""The smallest push that takes a command out of its limits, when the command is affine in it.

Every prediction of :mod:`.predict` (and the check of :mod:`.deflected`) models the command at
the run's control steps t_j as τ(t_j) + s c(t_j), affine in the push's peak s ≥ 0; the onset
is the smallest s at which some joint i leaves [τ_min,i, τ_max,i]:

.. math:: s^* = \min_{j,i}\; \frac{\tau_{max,i} - \tau_i(t_j)}{c_i(t_j)}\ [c_i > 0],\;
          \frac{\tau_{min,i} - \tau_i(t_j)}{c_i(t_j)}\ [c_i < 0].
"""

from __future__ import annotations

import numpy as np


def first_exit(tau: np.ndarray, slope: np.ndarray, tau_min: np.ndarray,
               tau_max: np.ndarray) -> tuple[float, int, int]:
    """Smallest s ≥ 0 with τ + s c outside the limits, and its (step, joint) indices; τ, c
    (J, n) with τ inside the limits. (inf, -1, -1) if c never leaves them."""
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(slope > 0.0, (tau_max - tau) / slope, np.inf)  # (J, n)
        down = np.where(slope < 0.0, (tau_min - tau) / slope, np.inf)  # (J, n)
    exits = np.minimum(up, down)
    flat = int(np.argmin(exits))
    j, i = np.unravel_index(flat, exits.shape)
    s = float(exits[j, i])
    return (s, int(j), int(i)) if np.isfinite(s) else (float("inf"), -1, -1)
