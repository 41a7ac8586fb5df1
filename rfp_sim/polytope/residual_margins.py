"""Both largest balls, admissibility and both directional margins of a batch of states.

What a logged simulator state needs (:func:`rfp_sim.plan.margins.state_margins`):
:func:`~rfp_sim.polytope.residual_balls` of every state and, where a force acts,
:func:`~rfp_sim.polytope.directional_margin` along it for both methods. Each method's rows are
built once for the batch — the exact set's 2n rows (:func:`~rfp_sim.polytope.force.
exact_halfspaces`) and the pinv zonotope's facet rows in minors of J
(:func:`~rfp_sim.polytope.pinv_ball.minors_rows`) — and serve the ball of every state and the
ray exit of the pushed ones, instead of being rebuilt by each call. The values are those of
the separate calls: the same closed forms on the same rows.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rfp_sim.polytope._checks import check_force, check_inputs
from rfp_sim.polytope.ball import ResidualBalls, largest_ball_unchecked
from rfp_sim.polytope.directional import pinv_exit, ray_exit, unit_direction
from rfp_sim.polytope.force import admissible_unchecked, exact_halfspaces
from rfp_sim.polytope.halfspaces import row_norms
from rfp_sim.polytope.pinv_ball import MinorsRows, minors_rows


class ResidualMargins(NamedTuple):
    """Both methods' balls and the admissibility of the force (:class:`ResidualBalls`), and
    the directional margins along the force [N] (M,) each, NaN where the force is zero or
    they were not asked for."""

    balls: ResidualBalls
    along_exact_n: np.ndarray
    along_pinv_n: np.ndarray


def residual_margins(J: np.ndarray, tau: np.ndarray, tau_min: np.ndarray,
                     tau_max: np.ndarray, force: np.ndarray, *, tol: float = 1e-9,
                     directional: bool = True) -> ResidualMargins:
    """Margins of M states: J (M, m, n), τ (M, n) [N·m], limits (n,) [N·m], force (M, m) [N];
    ``tol`` [N·m] as in :func:`~rfp_sim.polytope.admissible` (module docstring)."""
    jacobian, torque, lower, upper = check_inputs(J, tau, tau_min, tau_max)
    f = check_force(force, jacobian)
    exact_rows = exact_halfspaces(jacobian, torque, lower, upper)  # (M, 2n, m), (M, 2n)
    pinv_rows = minors_rows(jacobian, torque, lower, upper)
    balls = ResidualBalls(
        largest_ball_unchecked(jacobian, torque, lower, upper, "exact", rows=exact_rows),
        largest_ball_unchecked(jacobian, torque, lower, upper, "pinv", rows=pinv_rows),
        admissible_unchecked(jacobian, torque, lower, upper, f, tol))
    along_exact, along_pinv = np.full(len(f), np.nan), np.full(len(f), np.nan)
    pushed = (f != 0.0).any(axis=1)  # (M,) the direction of f is defined
    if directional and pushed.any():
        u = unit_direction(f[pushed])  # (P, m)
        A, b = exact_rows.A[pushed], exact_rows.b[pushed]
        along_exact[pushed] = ray_exit(A, b, row_norms(A)[1], u)
        along_pinv[pushed] = pinv_exit(jacobian[pushed], torque[pushed], lower, upper, u,
                                       MinorsRows(*(a[pushed] for a in pinv_rows)))
    return ResidualMargins(balls, along_exact, along_pinv)
