"""Half-space primitives shared by the polytope routines: row norms, interior points, qhull.

Negligible rows — :math:`\\lVert a_i \\rVert \\le` ``ZERO_ROW_RTOL`` :math:`\\max_j \\lVert a_j
\\rVert` — count as zero rows everywhere (see :mod:`rfp_sim.polytope.hpolytope`): this module
holds that one rule (:func:`row_norms`), the Chebyshev-ball LP, LP-free interior points on a
ray, and the qhull calls, whose failures are raised as :class:`QhullError` (no joggling).
SciPy is imported by the LP and qhull calls, so the closed forms load with NumPy alone.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope.errors import QhullError, UnboundedPolytopeError

if TYPE_CHECKING:
    from scipy.spatial import ConvexHull

#: Interior (Chebyshev) radius below ``FLAT_RTOL`` × the set's scale counts as flat
#: (:meth:`HPolytope._flat_tol`); an interior point on a ray needs slack above it.
FLAT_RTOL = 1e-9

#: A row with ``||a_i|| <= ZERO_ROW_RTOL * max_j ||a_j||`` is negligible (treated as zero).
ZERO_ROW_RTOL = 1e-12


class ChebyshevBall(NamedTuple):
    """Largest ball inside a polytope: ``centre`` (m,) and ``radius`` (inf if unbounded)."""

    centre: np.ndarray
    radius: float


def row_norms(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row norms (..., K) of A (..., K, m) and the mask (..., K) of rows that constrain.

    .. math:: \\text{used}_i = \\lVert a_i \\rVert > \\text{ZERO\\_ROW\\_RTOL}
              \\cdot \\max_j \\lVert a_j \\rVert

    (the max over the rows of the same polytope); an all-zero A has no used row.
    """
    norms = np.sqrt((A * A).sum(axis=-1))  # (..., K)
    largest = norms.max(axis=-1, keepdims=True) if norms.shape[-1] else norms
    return norms, norms > ZERO_ROW_RTOL * largest


def violated_zero_rows(b: np.ndarray, used: np.ndarray) -> np.ndarray:
    """Negligible rows (not ``used``) that make the set empty (..., K): 0 · f <= b_i with

    .. math:: b_i < -\\text{ZERO\\_ROW\\_RTOL} \\cdot \\max_j |b_j|

    A negligible row's b of rounding size and either sign is void, not a violation: the pinv
    rows of two parallel Jacobian columns have a ≈ 0 and b = ±1e-16 of rounding.
    """
    scale = np.max(np.abs(b), axis=-1, keepdims=True) if b.shape[-1] else b
    return ~used & (b < -ZERO_ROW_RTOL * scale)


def row_distances(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row norms and used mask (:func:`row_norms`) and the rows' distances b_i / ‖a_i‖ from
    the origin (..., K); a negligible row's is −inf when it empties the set
    (:func:`violated_zero_rows`), +inf when it is void."""
    norms, used = row_norms(A)  # (..., K)
    with np.errstate(divide="ignore", invalid="ignore"):
        distance = np.where(used, b / np.where(used, norms, 1.0),
                            np.where(violated_zero_rows(b, used), -np.inf, np.inf))
    return norms, used, distance


def rows_in_use(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """Rows that constrain, and whether a negligible row makes the set empty
    (:func:`violated_zero_rows`)."""
    _, used = row_norms(A)  # (K,)
    return A[used], b[used], bool(np.any(violated_zero_rows(b, used)))


def chebyshev_ball(A: np.ndarray, b: np.ndarray) -> ChebyshevBall | None:
    """Chebyshev centre by an LP (HiGHS); None when the set is empty.

    .. math::

        \\max_{x, r \\ge 0} r \\quad \\text{s.t.} \\quad
        a_i \\cdot x + r \\lVert a_i \\rVert \\le b_i
    """
    from scipy.optimize import linprog

    A_used, b_used, empty = rows_in_use(A, b)
    m = A.shape[1]
    if empty:
        return None
    if A_used.shape[0] == 0:
        return ChebyshevBall(np.zeros(m), np.inf)
    norms = np.linalg.norm(A_used, axis=1, keepdims=True)  # (K, 1)
    cost = np.zeros(m + 1)
    cost[-1] = -1.0
    bounds = [(None, None)] * m + [(0.0, None)]
    result = linprog(cost, A_ub=np.hstack([A_used, norms]), b_ub=b_used, bounds=bounds,
                     method="highs")
    if result.status == 2:
        return None
    if result.status == 3:
        return ChebyshevBall(np.zeros(m), np.inf)
    if result.status != 0:
        raise PolytopeError(f"Chebyshev-centre LP failed: {result.message}")
    return ChebyshevBall(result.x[:m], float(result.x[-1]))


def ray_interior_points(A: np.ndarray, b: np.ndarray,
                        direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interior points on the rays ``t * direction`` (t > 0) without an LP, batched.

    A (..., K, m), b (..., K) → points (..., m) and ok (...,). With the normalised slacks
    :math:`s_i(t) = (b_i - t\\, a_i \\cdot d) / \\lVert a_i \\rVert`, the ray leaves the set
    at :math:`t_{exit} = \\min_{a_i \\cdot d > 0} b_i / a_i \\cdot d`; of 8 points evenly inside
    (0, t_exit) the one with the largest smallest slack is returned. ``ok`` is False when a row
    with ``b_i <= 0`` does not open along d (the apex is not interior, e.g. τ at or beyond a
    limit), the ray never leaves the set, or the best slack is below
    ``FLAT_RTOL * (1 + t_exit)``.
    """
    norms, used, offset = row_distances(A, b)  # (..., K)
    safe = np.where(used, norms, 1.0)
    slope = np.where(used, (A @ direction) / safe, 0.0)  # (..., K)
    with np.errstate(divide="ignore", invalid="ignore"):
        exit_t = np.min(np.where(slope > 0.0, offset / np.where(slope > 0.0, slope, 1.0),
                                 np.inf), axis=-1)  # (...,)
    apex_ok = np.all((offset > 0.0) | ((slope < 0.0) & (offset >= 0.0)), axis=-1)
    fractions = np.arange(1, 9) / 9.0  # (8,)
    t = np.where(np.isfinite(exit_t), exit_t, 0.0)[..., None] * fractions  # (..., 8)
    worst = np.min(offset[..., None, :] - t[..., None] * slope[..., None, :], axis=-1)
    best = np.argmax(worst, axis=-1)  # (...,)
    best_t = np.take_along_axis(t, best[..., None], axis=-1)  # (..., 1)
    best_slack = np.take_along_axis(worst, best[..., None], axis=-1)[..., 0]
    scale = 1.0 + np.where(np.isfinite(exit_t), exit_t, 0.0)  # extent along d (..., )
    ok = apex_ok & np.isfinite(exit_t) & (best_slack > FLAT_RTOL * scale)
    return best_t * np.asarray(direction, dtype=float), ok


def halfspace_vertices(A: np.ndarray, b: np.ndarray, interior: np.ndarray) -> np.ndarray:
    """Vertices (V, m) of a bounded ``A f <= b`` around a strictly interior point (qhull)."""
    from scipy.spatial import HalfspaceIntersection
    from scipy.spatial import QhullError as ScipyQhullError

    A_used, b_used, _ = rows_in_use(A, b)
    halfspaces = np.hstack([A_used, -b_used[:, None]])  # qhull form: a·x + c <= 0
    try:
        with np.errstate(divide="ignore", invalid="ignore"):
            intersection = HalfspaceIntersection(halfspaces, interior)
    except ScipyQhullError as e:
        if np.linalg.matrix_rank(A_used) < A.shape[1]:  # normals span less than R^m
            raise UnboundedPolytopeError("the row normals do not span the space") from e
        raise QhullError(f"qhull halfspace intersection failed for {A.shape[0]} rows") from e
    points = intersection.intersections
    if not np.all(np.isfinite(points)) or np.any(intersection.dual_equations[:, -1] >= 0.0):
        raise UnboundedPolytopeError("the halfspaces do not bound a polytope")
    return points


def convex_hull(points: np.ndarray) -> ConvexHull:
    """scipy ConvexHull with qhull failures turned into :class:`QhullError`."""
    from scipy.spatial import ConvexHull
    from scipy.spatial import QhullError as ScipyQhullError

    try:
        return ConvexHull(points)
    except ScipyQhullError as e:
        raise QhullError(f"qhull convex hull failed for {len(points)} points") from e
