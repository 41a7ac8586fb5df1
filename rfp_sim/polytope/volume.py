"""Volumes of cone ∩ residual force polytope and the volume gradient for the planner's g_F.

For :math:`V(A, b) = \\mathrm{vol}\\{f : a_i \\cdot f \\le b_i\\}` moving row i changes V only
through facet :math:`F_i` (area :math:`S_i`, centroid :math:`\\bar f_i`): the facet moves along
its unit normal by :math:`\\delta b_i / \\lVert a_i \\rVert`, and under :math:`\\delta a_i` a
point f on it moves by :math:`-\\delta a_i \\cdot f / \\lVert a_i \\rVert`, so

.. math::

    \\frac{\\partial V}{\\partial b_i} = \\frac{S_i}{\\lVert a_i \\rVert}, \\qquad
    \\frac{\\partial V}{\\partial a_i} = -\\frac{S_i \\, \\bar f_i}{\\lVert a_i \\rVert}

(consistent: scaling a row leaves V unchanged, and :math:`a_i \\cdot \\bar f_i = b_i`). For
m = 2, S_i is an edge length and :math:`\\bar f_i` its midpoint. Redundant rows get zero.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope._checks import check_inputs
from rfp_sim.polytope.cone import Cone
from rfp_sim.polytope.errors import UnboundedPolytopeError
from rfp_sim.polytope.force import residual_halfspaces
from rfp_sim.polytope.halfspaces import (
    convex_hull,
    halfspace_vertices,
    ray_interior_points,
    row_norms,
    violated_zero_rows,
)
from rfp_sim.polytope.hpolytope import HPolytope
from rfp_sim.polytope.pinv_ball import well_posed_gram

#: Facet planes of the hull match a row when unit normals and offsets agree to this.
MATCH_TOL = 1e-6


class VolumeGradient(NamedTuple):
    """Volume [N³] (area for m = 2), dV_db (K,) [N²], dV_dA (K, m) [N²·N]."""

    volume: float
    dV_db: np.ndarray  # noqa: N815 (the maths name)
    dV_dA: np.ndarray  # noqa: N815


def _bounded_volume(A: np.ndarray, b: np.ndarray, interior: np.ndarray | None) -> float:
    """Volume of ``A f <= b`` from a known interior point, else the general (LP) path."""
    if interior is None:
        return HPolytope(A, b).volume()
    try:
        points = halfspace_vertices(A, b, interior)
    except UnboundedPolytopeError:
        return float("inf")
    return float(convex_hull(points).volume)


def _pinv_axis_support(J: np.ndarray, tau: np.ndarray, tau_min: np.ndarray,
                       tau_max: np.ndarray, axis: np.ndarray) -> np.ndarray:
    r"""Support :math:`h(d)` of the pinv zonotope along ``axis`` d, per point (M,); inf where
    :math:`J J^T` is near-singular. With :math:`y = (J J^T)^{-1} d`:

    .. math:: h(d) = y \cdot J(\tau - \tau_{mid}) + \textstyle\sum_k r_k |y \cdot J_k|

    It bounds the exact set too, which the pinv zonotope contains.
    """
    m = J.shape[-2]
    gram, ok = well_posed_gram(J)  # (M, m, m), (M,)
    y = np.zeros((len(J), m))
    y[ok] = np.linalg.solve(gram[ok], np.broadcast_to(axis, (int(ok.sum()), m))[..., None])[..., 0]
    yj = np.einsum("mi,min->mn", y, J)  # (M, n): y · J_k
    delta = tau - 0.5 * (tau_max + tau_min)  # (M, n)
    support = np.einsum("mn,mn->m", yj, delta) + np.abs(yj) @ (0.5 * (tau_max - tau_min))
    return np.where(ok, support, np.inf)


def _outside_pyramid(A: np.ndarray, b: np.ndarray, cone: Cone,
                     height: np.ndarray) -> np.ndarray:
    r"""Rows (M, K) that may cut C ∩ P: not satisfied, with margin, by every vertex of the
    pyramid :math:`C \cap \{d \cdot f \le h\}` ⊇ C ∩ P (apex 0, k edge points)."""
    edges = cone.edges()  # (k, m) unit edges
    reach = height[:, None] / (edges @ cone.axis)[None, :]  # (M, k) edge length to the cut
    tips = reach[..., None] * edges[None]  # (M, k, m)
    worst = np.einsum("mki,mji->mkj", A, tips).max(axis=-1)  # (M, K): max_v a_i · v
    margin = 1e-9 * (1.0 + np.abs(b))
    return ~((worst <= b - margin) & (b > margin)) | ~np.isfinite(height)[:, None]


def cone_volume(J: np.ndarray, tau: np.ndarray | None, tau_min: np.ndarray, tau_max: np.ndarray,
                cone: Cone, method: str = "exact") -> float | np.ndarray:
    """Volume [N³] of the residual force polytope ∩ cone (area [N²] for m = 2).

    J (m, n), tau (n,) → float; J (M, m, n), tau (M, n) → (M,). 0 for empty or flat sets,
    inf if unbounded (exact set of a rank-deficient J whose null space meets the cone). The
    qhull interior points are found on the cone axis for the whole batch at once, without an
    LP (:func:`~rfp_sim.polytope.halfspaces.ray_interior_points`); the Chebyshev LP is the
    fallback when τ lies on or beyond a limit and the apex is not interior. Before qhull, rows
    that cannot cut the pyramid C ∩ {d·f ≤ h(d)} ⊇ C ∩ P (h the pinv zonotope's support along
    the axis d, an upper bound for both methods) are dropped: the same set, fewer halfspaces.
    """
    A, b = residual_halfspaces(J, tau, tau_min, tau_max, method)  # (..., K, m), (..., K)
    if A.shape[-1] != cone.dim:
        raise PolytopeError(f"J has m = {A.shape[-1]} rows but the cone has dimension {cone.dim}")
    jacobian, torque, lower, upper = check_inputs(J, tau, tau_min, tau_max)
    cone_A, cone_b = cone.halfspaces()  # (k, m), (k,)
    batch = A.shape[:-2]
    A, b = A.reshape(-1, *A.shape[-2:]), b.reshape(-1, b.shape[-1])  # (M, K, m), (M, K)
    height = _pinv_axis_support(jacobian.reshape(-1, *jacobian.shape[-2:]),
                                np.broadcast_to(torque, (*batch, lower.shape[0])).reshape(
                                    len(A), -1), lower, upper, cone.axis)  # (M,)
    cutting = _outside_pyramid(A, b, cone, height)  # (M, K)
    A = np.concatenate([A, np.broadcast_to(cone_A, (len(A), *cone_A.shape))], axis=-2)
    b = np.concatenate([b, np.broadcast_to(cone_b, (len(b), len(cone_b)))], axis=-1)
    interior, ok = ray_interior_points(A, b, cone.axis)  # (M, m), (M,)
    _, used = row_norms(A)  # (M, K + k) drop unused pinv and negligible rows once
    violated_zero_row = np.any(violated_zero_rows(b, used), axis=1)  # before pruning
    used[:, :cutting.shape[1]] &= cutting
    volumes = np.array([0.0 if violated_zero_row[p] else  # a violated zero row
                        _bounded_volume(A[p][used[p]], b[p][used[p]],
                                        interior[p] if ok[p] else None)
                        for p in range(len(A))])  # qhull is per polytope
    return float(volumes[0]) if batch == () else volumes.reshape(batch)


def _facet_pieces(points: np.ndarray, simplices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Measure (F,) and centroid (F, m) of each boundary simplex (triangle or segment)."""
    corners = points[simplices]  # (F, m, m)
    if points.shape[1] == 3:
        measure = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                                corners[:, 2] - corners[:, 0]), axis=1)
    else:
        measure = np.linalg.norm(corners[:, 1] - corners[:, 0], axis=1)
    return measure, corners.mean(axis=1)


def volume_gradient(A: np.ndarray, b: np.ndarray,
                    interior_point: np.ndarray | None = None) -> VolumeGradient:
    """Volume of ``{f : A f <= b}`` and its exact gradient w.r.t. ``b`` (K,) and ``A`` (K, m).

    Each boundary simplex of the qhull hull is assigned to the row whose plane it lies on
    (the first one among duplicates); negligible rows (see
    :func:`~rfp_sim.polytope.halfspaces.row_norms`) get zero. ``interior_point`` (m,), a
    strictly interior point the caller knows
    (e.g. on the cone axis from :func:`~rfp_sim.polytope.halfspaces.ray_interior_points`),
    skips the Chebyshev LP; a point that is not strictly inside raises
    :class:`~rfp_sim.errors.PolytopeError`. Without it, empty or flat sets return zeros (V is
    not differentiable there). An unbounded set raises
    :class:`~rfp_sim.polytope.errors.UnboundedPolytopeError`.
    """
    polytope = HPolytope(A, b)
    A, b = polytope.A, polytope.b
    if interior_point is None:
        if polytope.is_empty() or polytope.is_flat():
            return VolumeGradient(0.0, np.zeros(len(b)), np.zeros(A.shape))
        points = polytope.vertices()
    else:
        points = polytope.vertices(interior_point)
    hull = convex_hull(points)
    norms, used = row_norms(A)  # (K,)
    safe = np.where(used, norms, 1.0)
    unit, offset = A / safe[:, None], b / safe  # (K, m), (K,)
    plane_normal, plane_offset = hull.equations[:, :-1], -hull.equations[:, -1]  # (F, m), (F,)
    scale = 1.0 + np.max(np.abs(plane_offset))
    mismatch = (np.linalg.norm(plane_normal[:, None, :] - unit[None], axis=2)
                + np.abs(plane_offset[:, None] - offset[None]) / scale)  # (F, K)
    mismatch[:, ~used] = np.inf
    row = np.argmin(mismatch, axis=1)  # (F,)
    if np.any(mismatch[np.arange(len(row)), row] > MATCH_TOL):
        raise PolytopeError("a hull facet matches no halfspace row (inconsistent H-rep)")
    measure, centroid = _facet_pieces(points, hull.simplices)
    area = np.bincount(row, weights=measure, minlength=len(b))  # (K,)
    moment = np.zeros(A.shape)
    np.add.at(moment, row, measure[:, None] * centroid)
    return VolumeGradient(float(hull.volume), area / safe * used, -moment / safe[:, None])
