"""Largest ball centred at the end-effector (paper §5.1): closed forms, batched, and an LP check.

For any H-rep the radius is the smallest row distance from the origin,

.. math:: r = \\min_i \\frac{b_i}{\\lVert a_i \\rVert}, \\qquad
          \\hat d = \\frac{a_{i^*}}{\\lVert a_{i^*} \\rVert}

with the rows of :func:`~rfp_sim.polytope.force.residual_halfspaces`: for ``exact``
:math:`r = \\min_i \\min(\\tau_i - \\tau_{min,i}, \\tau_{max,i} - \\tau_i) / \\lVert J_i \\rVert`;
for ``pinv`` the hyperplane-shifting rows, so :math:`r = \\min_u h(u)` over the ± unit facet
normals. ``r * direction`` lies on the hyperplane of the minimising row (on the boundary when
r >= 0). r < 0 means τ is already outside its limits; it is never clamped.

Zero-norm rows — a zero column of J, or one negligible against the largest (relative
:data:`~rfp_sim.polytope.halfspaces.ZERO_ROW_RTOL`, e.g. a joint axis through the EE point):
ignored unless b < 0 beyond rounding (:func:`~rfp_sim.polytope.halfspaces.violated_zero_rows`);
then no force can fix the violation and the radius is ``-inf``. If
no row constrains (J = 0, exact) the radius is ``+inf``. For an infinite radius ``direction``
is the zero vector.

SciPy's LP solver is imported by the LP reference only.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope._checks import check_force, check_inputs, check_method
from rfp_sim.polytope.force import (
    METHODS,
    admissible_unchecked,
    exact_halfspaces,
    pinv_frame,
    residual_halfspaces,
)
from rfp_sim.polytope.halfspaces import (
    convex_hull,
    row_distances,
    row_norms,
    violated_zero_rows,
)
from rfp_sim.polytope.pinv_ball import MinorsRows, minors_ball, rows_ball
from rfp_sim.polytope.zonotope import Halfspaces, frame_ball


class Ball(NamedTuple):
    """Radius [N] — scalar or (M,) — and worst direction, unit outward (m,) or (M, m)."""

    radius_n: float | np.ndarray
    direction: np.ndarray


def halfspace_ball(A: np.ndarray, b: np.ndarray) -> Ball:
    """Origin-centred ball of a batched H-rep; A (..., K, m), b (..., K) → radius (...)."""
    norms, _, distance = row_distances(A, b)  # (..., K)
    batch = distance.reshape(-1, distance.shape[-1])  # (M, K)
    points = np.arange(batch.shape[0])
    worst = batch.argmin(axis=-1)  # (M,)
    radius = batch[points, worst]  # (M,)
    row = A.reshape(-1, *A.shape[-2:])[points, worst]  # (M, m)
    row_norm = norms.reshape(batch.shape)[points, worst][:, None]  # (M, 1)
    direction = np.where(np.isfinite(radius)[:, None],
                         row / np.where(row_norm > 0.0, row_norm, 1.0), 0.0)  # (M, m)
    if np.ndim(distance) == 1:
        return Ball(float(radius[0]), direction[0])
    return Ball(radius.reshape(distance.shape[:-1]),
                direction.reshape(*distance.shape[:-1], A.shape[-1]))


def largest_ball(J: np.ndarray, tau: np.ndarray | None, tau_min: np.ndarray,
                 tau_max: np.ndarray, method: str = "exact") -> Ball:
    """Closed-form largest origin-centred ball of the residual force polytope.

    J (m, n), tau (n,) → scalar radius [N], direction (m,); J (M, m, n), tau (M, n) →
    radius (M,), direction (M, m). ``tau=None`` gives the force polytope's ball.
    """
    check_method(method, METHODS)
    return largest_ball_unchecked(*check_inputs(J, tau, tau_min, tau_max), method)


def largest_ball_unchecked(J: np.ndarray, tau: np.ndarray, tau_min: np.ndarray,
                           tau_max: np.ndarray, method: str, *,
                           rows: Halfspaces | MinorsRows | None = None) -> Ball:
    """:func:`largest_ball` of inputs already validated (``check_inputs``; tau not None).

    ``rows``: the point's rows if the caller built them already — the exact
    :func:`~rfp_sim.polytope.force.exact_halfspaces`, or the pinv
    :func:`~rfp_sim.polytope.pinv_ball.minors_rows` of the batch J (M, m, n).
    """
    if method == "exact":
        exact_rows = exact_halfspaces(J, tau, tau_min, tau_max) if rows is None else rows
        return halfspace_ball(*exact_rows)
    single = J.ndim == 2
    batch_j = J.reshape(-1, *J.shape[-2:])  # (M, m, n)
    batch_tau = tau.reshape(batch_j.shape[0], -1)  # (M, n)
    fast = minors_ball(batch_j, batch_tau, tau_min, tau_max) if rows is None else \
        rows_ball(rows)  # type: ignore[arg-type]
    radius, direction = fast.radius_n, fast.direction
    if not fast.ok.all():  # near-singular J Jᵀ: the spectral path handles flat zonotopes
        bad = ~fast.ok
        frame = pinv_frame(batch_j[bad], batch_tau[bad], tau_min, tau_max)
        radius[bad], direction[bad] = frame_ball(frame)
    if single:
        return Ball(float(radius[0]), direction[0])
    return Ball(radius.reshape(J.shape[:-2]), direction.reshape(*J.shape[:-2], -1))


class ResidualBalls(NamedTuple):
    """Both methods' balls of one batch and whether the force is in the exact admissible set
    (bool, or (M,) for a batch)."""

    exact: Ball
    pinv: Ball
    admissible: bool | np.ndarray


def residual_balls(J: np.ndarray, tau: np.ndarray | None, tau_min: np.ndarray,
                   tau_max: np.ndarray, force: np.ndarray, tol: float = 1e-9) -> ResidualBalls:
    """:func:`largest_ball` for ``exact`` and ``pinv`` and :func:`admissible` of ``force``
    [N], shapes as there, with the inputs validated once for all three."""
    jacobian, torque, lower, upper = check_inputs(J, tau, tau_min, tau_max)
    f = check_force(force, jacobian)
    return ResidualBalls(largest_ball_unchecked(jacobian, torque, lower, upper, "exact"),
                         largest_ball_unchecked(jacobian, torque, lower, upper, "pinv"),
                         admissible_unchecked(jacobian, torque, lower, upper, f, tol))


def halfspace_ball_lp(A: np.ndarray, b: np.ndarray) -> Ball:
    """LP twin of :func:`halfspace_ball` for one H-rep: max r s.t. r‖a_i‖ <= b_i by HiGHS; the
    active row gives the direction."""
    from scipy.optimize import linprog

    norms, used = row_norms(A)  # (K,)
    m = A.shape[1]
    if np.any(violated_zero_rows(b, used)):
        return Ball(-np.inf, np.zeros(m))
    if not np.any(used):
        return Ball(np.inf, np.zeros(m))
    result = linprog([-1.0], A_ub=norms[used, None], b_ub=b[used], bounds=[(None, None)],
                     method="highs")
    if result.status != 0:
        raise PolytopeError(f"largest-ball LP failed: {result.message}")
    radius = float(result.x[0])
    slack = b[used] / norms[used] - radius
    active = int(np.argmin(slack))
    return Ball(radius, A[used][active] / norms[used][active])


def largest_ball_lp(J: np.ndarray, tau: np.ndarray | None, tau_min: np.ndarray,
                    tau_max: np.ndarray, method: str = "exact") -> Ball:
    """Reference radius by an LP (scipy HiGHS), one point J (m, n) at a time.

    ``exact`` uses the 2n rows of the admissible set. ``pinv`` follows the paper's pipeline and
    shares nothing with the closed form: the 2ⁿ box vertices mapped by :math:`J^{+T}`
    (``np.linalg.pinv``), their qhull hull for the H-rep, then the LP. A flat (rank-deficient)
    pinv polytope raises :class:`~rfp_sim.polytope.errors.QhullError`.
    """
    check_method(method, METHODS)
    if np.ndim(J) != 2:
        raise PolytopeError(f"largest_ball_lp takes one Jacobian J (m, n), got {np.shape(J)}")
    if method == "exact":
        return halfspace_ball_lp(*residual_halfspaces(J, tau, tau_min, tau_max, "exact"))
    jacobian, torque, lower, upper = check_inputs(J, tau, tau_min, tau_max)
    pinv_t = np.linalg.pinv(jacobian).T  # (m, n)
    n = lower.shape[0]
    pick = ((np.arange(2**n)[:, None] >> np.arange(n)) & 1).astype(bool)  # (2ⁿ, n)
    residual_box = torque - np.where(pick, upper, lower)  # τ − T vertices (2ⁿ, n)
    hull = convex_hull(residual_box @ pinv_t.T)  # (2ⁿ, m) mapped vertices
    return halfspace_ball_lp(hull.equations[:, :-1], -hull.equations[:, -1])
