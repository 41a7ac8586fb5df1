r"""Symbolic (CasADi SX) half-space rows of the residual force polytope, for the planners.

The same rows as the numeric :func:`~rfp_sim.polytope.force.exact_halfspaces` and
:func:`~rfp_sim.polytope.pinv_ball.minors_ball` (tested equal at random states), written for
CasADi so that the planners can differentiate them: the g_D/g_E epigraph and g_F.

Every row has the form :math:`a \cdot f \le b` with an (unnormalised) normal a and offset b;
the origin-centred ball of radius s fits iff :math:`s \lVert a \rVert \le b` for all rows
(:mod:`rfp_sim.polytope.ball`). The planners impose it (:mod:`rfp_sim.planners.objectives.ball`) as

.. math:: s \sqrt{\lVert a \rVert^2 + \epsilon^2} - b \le 0, \qquad s \ge 0,

linear in s and, for ``exact``, in τ; the tiny ε keeps it differentiable where a column of J
vanishes (e.g. the LWR's joint 5 column at q_6 = 0) and can only make the radius smaller.
(A squared form :math:`s^2 \lVert a \rVert^2 \le b^2` avoids the root too, but adds concave
curvature :math:`-b^2` in τ, which the root form does not.)

``exact`` — the 2n rows :math:`\pm J_i^\top f \le b` with :math:`b = \tau_i - \tau_{min,i}`,
:math:`\tau_{max,i} - \tau_i`. ``pinv`` — the zonotope :math:`J^{+T}(\tau - T)` by hyperplane
shifting, written **without a symbolic pseudo-inverse**: with :math:`A = (J J^\top)^{-1}` the
generators are :math:`g_k = \rho_k A J_k` (:math:`\rho_k` the half-width of joint k's box) and

.. math::

    g_i \times g_j \parallel n_{ij} = (J J^\top)(J_i \times J_j), \qquad
    n_{ij} \cdot g_k = \rho_k D_{ijk}, \qquad
    n_{ij} \cdot c = \textstyle\sum_k D_{ijk} (\tau_k - \tau_{mid,k}),

with :math:`D_{ijk} = (J_i \times J_j) \cdot J_k` (from :math:`(Aa) \times (Ab) = \det A \,
A^{-\top} (a \times b)`). The support rows are
:math:`\pm n_{ij} \cdot f \le \pm n_{ij} \cdot c + \sum_k \rho_k |D_{ijk}|`. The absolute value
is smoothed as :math:`\sqrt{D^2 + \epsilon_{ij}^2} - \epsilon_{ij} \le |D|`, which can only
*under*-state the offset (a conservative set), by at most
:math:`\sum_k \rho_k \epsilon_{ij} / \lVert n_{ij} \rVert` in distance. The smoothing is
relative to the pair, :math:`\epsilon_{ij} = \delta \lVert J_i \times J_j \rVert \lVert J
\rVert_F` (δ = :data:`ABS_RTOL`; :math:`\lVert J_i \times J_j \rVert \lVert J \rVert_F` bounds
every :math:`|D_{ijk}|`), so the distance error is at most
:math:`\delta \lVert J \rVert_F \sum_k \rho_k / \sigma_{min}(J J^\top)` plus the floor's
:math:`\sum_k \rho_k \epsilon_0 / \lVert n_{ij} \rVert` (ε₀ = :data:`ABS_FLOOR`, which
matters only for nearly parallel columns, where the row's normal vanishes and the row is void:
:func:`~rfp_sim.polytope.halfspaces.violated_zero_rows`): an
absolute ε shrank the facets of nearly parallel column pairs, whose D are small, by a share of
their distance (4 N of 208 N, 4 % of the volume ∩ a cone, on an LWR pose with ε = 1e-6 m³).
Only m = 3 is supported (the whiteboard task).

``columns`` selects the joints that enter: structurally zero columns of J (the EE on a joint's
axis, like the LWR's joint 7) constrain nothing and are dropped by the caller
(:func:`rfp_sim.planners.objectives.ball_rows.active_columns`).
"""

from __future__ import annotations

from itertools import combinations
from typing import NamedTuple

import casadi as cs
import numpy as np

from rfp_sim.errors import PolytopeError

#: Smoothing of |D| in the pinv rows, relative to the bound ‖J_i × J_j‖ ‖J‖_F of |D_ijk|.
ABS_RTOL = 1e-6
#: Floor of the smoothing [m³]: keeps it differentiable where J_i ∥ J_j.
ABS_FLOOR = 1e-12


class Rows(NamedTuple):
    """Rows a·f <= b of one node: normals A (K, m) SX and offsets b (K,) SX."""

    A: cs.SX
    b: cs.SX


def _smooth_abs(x: cs.SX, eps: cs.SX) -> cs.SX:
    """√(x² + ε²) − ε ≤ |x|."""
    return cs.sqrt(x * x + eps * eps) - eps


def exact_rows(J: cs.SX, tau: cs.SX, tau_min: np.ndarray, tau_max: np.ndarray,
               columns: tuple[int, ...]) -> Rows:
    """Admissible-set rows ±J_iᵀ f <= (τ_i − τ_min,i, τ_max,i − τ_i) for the given columns."""
    cols = list(columns)
    Jt = J[:, cols].T  # (n', m)
    A = cs.vertcat(Jt, -Jt)
    b = cs.vertcat(tau[cols] - tau_min[cols], tau_max[cols] - tau[cols])
    return Rows(A, b)


def pinv_rows(J: cs.SX, tau: cs.SX, tau_min: np.ndarray, tau_max: np.ndarray,
              columns: tuple[int, ...]) -> Rows:
    """Hyperplane-shifting rows of the pinv zonotope, free of a symbolic pseudo-inverse."""
    if J.shape[0] != 3:
        raise PolytopeError(f"symbolic pinv rows need a 3-D task space, got J with "
                            f"{J.shape[0]} rows")
    rho = 0.5 * (tau_max - tau_min)  # (n,)
    centre_tau = tau - 0.5 * (tau_max + tau_min)  # (n,)
    gram = cs.mtimes(J, J.T)  # (3, 3)
    size_sq = cs.sumsqr(J[:, list(columns)])  # ‖J‖_F² [m²]
    normals, offsets = [], []
    for i, j in combinations(columns, 2):
        cross = cs.cross(J[:, i], J[:, j])
        normal = cs.mtimes(gram, cross)  # (3,)
        triple = [cs.dot(cross, J[:, k]) for k in columns]  # D_ijk
        eps = cs.sqrt(ABS_RTOL**2 * cs.sumsqr(cross) * size_sq + ABS_FLOOR**2)  # ε_ij [m³]
        shift = sum(d * centre_tau[k] for d, k in zip(triple, columns, strict=True))
        spread = sum(rho[k] * _smooth_abs(d, eps)
                     for d, k in zip(triple, columns, strict=True) if k not in (i, j))
        normals += [normal.T, -normal.T]
        offsets += [spread + shift, spread - shift]
    return Rows(cs.vertcat(*normals), cs.vertcat(*offsets))


def residual_rows(method: str, J: cs.SX, tau: cs.SX, tau_min: np.ndarray, tau_max: np.ndarray,
              columns: tuple[int, ...]) -> Rows:
    """Rows of the residual force polytope P'(q, τ) by ``method`` (``exact`` or ``pinv``)."""
    builder = exact_rows if method == "exact" else pinv_rows
    return builder(J, tau, tau_min, tau_max, columns)


def squared_norms(A: cs.SX) -> cs.SX:
    """‖a_i‖² of each row, (K,)."""
    return cs.sum2(A * A)
