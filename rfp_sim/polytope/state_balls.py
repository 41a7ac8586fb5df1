r"""Both largest balls and the admissibility of one state, what depends on the limits built once.

An observation of the environment needs, at every step, the margins of a single state: the
exact and pinv largest-ball radii of :func:`~rfp_sim.polytope.residual_balls` and whether
the force is admissible. On one point the batched routines spend most of their time on input
checks and batch bookkeeping, so :class:`StateBalls` evaluates the same closed forms on one
J (m, n), with the torque mid-points, half-ranges and the column pairs of the minors prepared
at construction:

.. math::

    r_{exact} = \min_i \frac{\min(\tau_i - \tau_{min,i},\; \tau_{max,i} - \tau_i)}
                           {\lVert J_i \rVert}, \qquad
    r_{pinv} = \min_p \frac{\sum_k r_k\,|w_p \cdot J_k| - |w_p \cdot J \delta|}
                           {\lVert J J^T w_p \rVert}

with :math:`w_p = J_i \times J_j` (m = 3) or :math:`J_i^\perp` (m = 2),
:math:`r_k = (\tau_{max,k} - \tau_{min,k})/2` and :math:`\delta = \tau - \tau_{mid}`
(:mod:`rfp_sim.polytope.ball`, :mod:`rfp_sim.polytope.pinv_ball`), and f admissible iff
:math:`\tau_{min} - tol \le \tau - J^T f \le \tau_{max} + tol`, with the batched routines'
rules for negligible columns and non-facet pairs. The rare states where those rules need more
than a minimum — non-finite input, J = 0, τ at or beyond a limit while a column of J is
negligible, a near-singular J Jᵀ, the smallest pinv value at a non-facet pair, an
underflowing facet normal — are handed to :func:`~rfp_sim.polytope.residual_balls`, so
every state gets the batched routines' values (and their errors).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope._checks import check_limits
from rfp_sim.polytope.ball import residual_balls
from rfp_sim.polytope.halfspaces import ZERO_ROW_RTOL
from rfp_sim.polytope.pinv_ball import GRAM_RTOL
from rfp_sim.polytope.zonotope import PARALLEL_RTOL


class StateBall(NamedTuple):
    """Largest-ball radii [N] of the exact and pinv sets of one state, and whether the force
    is in the exact admissible set."""

    radius_exact_n: float
    radius_pinv_n: float
    admissible: bool


class StateBalls:
    """:func:`~rfp_sim.polytope.residual_balls` of one state J (m, n), τ (n,) [N·m], f (m,)
    [N] for fixed limits ``tau_min``/``tau_max`` (n,) [N·m] and tolerance ``tol`` [N·m]."""

    def __init__(self, tau_min: np.ndarray, tau_max: np.ndarray, m: int,
                 tol: float = 1e-9) -> None:
        if m not in (2, 3):
            raise PolytopeError(f"J must have m = 2 or 3 task-space rows, got m = {m}")
        n = int(np.size(tau_min))
        lower, upper = check_limits(tau_min, tau_max, n)  # (n,) each
        self.m, self.n, self.tol = m, n, tol
        self.tau_min, self.tau_max = lower, upper
        self._lower, self._upper = lower.tolist(), upper.tolist()
        self._low, self._high = (lower - tol).tolist(), (upper + tol).tolist()
        self._mid = 0.5 * (upper + lower)  # (n,)
        # J @ [I | δ | Jᵀ] = [J | Jδ | J Jᵀ] (m, n + 1 + m): one product for the rows of _pinv
        self._stack = np.zeros((n, n + 1 + m))
        self._stack[:, :n] = np.eye(n)
        # w_p @ [J | Jδ | J Jᵀ] = [w_p·J_k | w_p·Jδ | (J Jᵀ w_p)ᵀ]; |·| @ spread = Σ r_k |w_p·J_k|
        # − |w_p·Jδ|, and the squares of the last m entries sum to ‖J Jᵀ w_p‖²
        self._spread = np.concatenate([0.5 * (upper - lower), [-1.0], np.zeros(m)])
        self._normal = np.concatenate([np.zeros(n + 1), np.ones(m)])
        self._ones_m = np.ones(m)
        if m == 3:  # w_p = J_i × J_j (i < j): flat indices (4, P, 3) into J (3, n) of the
            # factors of (J_i × J_j)_c = J_{c+1,i} J_{c+2,j} − J_{c+2,i} J_{c+1,j}
            i, j = np.triu_indices(n, k=1)
            nxt, prv = np.array([1, 2, 0]), np.array([2, 0, 1])
            self._cross = np.array([nxt * n + i[:, None], prv * n + j[:, None],
                                    prv * n + i[:, None], nxt * n + j[:, None]])
            self._columns = list(zip(i.tolist(), j.tolist(), strict=True))  # (i, j) of w_p
        else:  # w_k = J_k^⊥ = (−J_1k, J_0k)
            self._perp = np.array([-1.0, 1.0])
            self._columns = [(k, -1) for k in range(n)]  # w_k scaled by ‖J_k‖ alone

    def __call__(self, J: np.ndarray, tau: np.ndarray, force: np.ndarray) -> StateBall:
        """Both radii and admissibility; J (m, n), τ (n,) [N·m], f (m,) [N]."""
        if J.shape != (self.m, self.n) or tau.shape != (self.n,) or force.shape != (self.m,):
            return self._batched(J, tau, force)
        # few NumPy calls on tiny arrays: reductions as products, minima over lists
        col_norm = np.sqrt(self._ones_m.dot(J * J))  # (n,) ‖J_k‖
        norms, tau_l = col_norm.tolist(), tau.tolist()
        if not math.isfinite(sum(norms) + sum(tau_l) + sum(force.tolist())):
            return self._batched(J, tau, force)  # (an overflowing sum only costs the fast path)
        exact = self._exact(norms, tau_l)
        pinv = None if exact is None else self._pinv(J, tau, norms)
        if exact is None or pinv is None or not (math.isfinite(exact) and math.isfinite(pinv)):
            return self._batched(J, tau, force)
        needed = force.dot(J).tolist()  # Jᵀf [N·m]; admissible: τ_min − tol <= τ − Jᵀf <= …
        inside = all([lo <= t - x <= hi for t, x, lo, hi in zip(tau_l, needed, self._low,
                                                                 self._high, strict=True)])
        return StateBall(exact, pinv, inside)

    def _exact(self, norms: list[float], tau: list[float]) -> float | None:
        """r_exact [N], or None off the generic path (J = 0; τ at or beyond a limit while a
        column is negligible: its row may decide −inf or be skipped)."""
        negligible = ZERO_ROW_RTOL * max(norms)  # a column at most this long does not constrain
        slack = [t - lo if t - lo < hi - t else hi - t  # min(τ − τ_min, τ_max − τ) [N·m]
                 for t, lo, hi in zip(tau, self._lower, self._upper, strict=True)]
        if negligible == 0.0 or (min(norms) <= negligible and min(slack) <= 0.0):
            return None
        return min([s / a if a > negligible else math.inf  # a negligible row with b > 0
                    for s, a in zip(slack, norms, strict=True)])  # is skipped

    def _pinv(self, J: np.ndarray, tau: np.ndarray, norms: list[float]) -> float | None:
        """r_pinv [N] by the minors, or None off the generic path (near-singular J Jᵀ; the
        smallest value not a facet's; an underflowing normal)."""
        n, m, stack = self.n, self.m, self._stack
        np.subtract(tau, self._mid, out=stack[:, n])  # δ
        stack[:, n + 1:] = J.T
        rows = J.dot(stack)  # (m, n + 1 + m): [J | Jδ | J Jᵀ]
        g = rows[:, n + 1:].ravel().tolist()  # J Jᵀ, row-major
        if m == 3:
            det = g[0] * (g[4] * g[8] - g[5] * g[7]) - g[1] * (g[3] * g[8] - g[5] * g[6]) \
                + g[2] * (g[3] * g[7] - g[4] * g[6])
            f = J.ravel()[self._cross]  # (4, P, 3)
            w = f[0] * f[1]
            w -= f[2] * f[3]  # (P, 3): J_i × J_j
        else:
            det = g[0] * g[3] - g[1] * g[2]
            w = J.T[:, ::-1] * self._perp  # (n, 2): J_k^⊥
        if not det > GRAM_RTOL * (sum(g[:: m + 1]) / m) ** m:
            return None  # the batched path takes the spectral route
        facet_rows = np.abs(w.dot(rows))  # (P, n + 1 + m)
        top = facet_rows.dot(self._spread)  # (P,) Σ r_k |w_p·J_k| − |w_p·Jδ|
        bottom = (facet_rows * facet_rows).dot(self._normal)  # (P,) ‖J Jᵀ w_p‖²
        if min(bottom.tolist()) > 0.0:
            values = (top / np.sqrt(bottom)).tolist()  # h(u_p) [N]
        elif (w[bottom == 0.0] == 0.0).all():  # w_p = 0 (a zero column): not a facet
            values = np.divide(top, np.sqrt(bottom), out=np.full(top.shape, np.inf),
                               where=bottom > 0.0).tolist()
        else:  # underflow: the batched path's inf / NaN rules apply
            return None
        pinv = min(values)
        p = values.index(pinv)  # a facet's only if ‖w_p‖ > PARALLEL_RTOL ‖J_i‖ ‖J_j‖
        i, j = self._columns[p]
        scale = norms[i] * (norms[j] if j >= 0 else 1.0)
        w_p = w[p]  # (m,)
        return pinv if math.sqrt(w_p.dot(w_p)) > PARALLEL_RTOL * scale else None

    def _batched(self, J: np.ndarray, tau: np.ndarray, force: np.ndarray) -> StateBall:
        balls = residual_balls(J, tau, self.tau_min, self.tau_max, force, self.tol)
        return StateBall(float(balls.exact.radius_n), float(balls.pinv.radius_n),
                         bool(balls.admissible))
