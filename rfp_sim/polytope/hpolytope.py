"""H-polytopes: a value holding ``A f <= b`` with vertices, faces and volume on demand (qhull).

.. math::

    P = \\{ f \\in \\mathbb{R}^m : A f \\le b \\}, \\quad A \\in \\mathbb{R}^{K \\times m}

Negligible rows — :math:`\\lVert a_i \\rVert \\le` ``ZERO_ROW_RTOL`` :math:`\\max_j \\lVert a_j
\\rVert` of the same polytope, e.g. the exact rows of a Jacobian column that is zero only up to
round-off (a joint axis through the EE point) — are kept in the value but treated as zero rows,
i.e. as what :math:`0 \\cdot f \\le b_i` says: trivially true when :math:`b_i \\ge 0` (ignored),
an empty set when :math:`b_i < 0`. Every routine (vertices, flatness, volume, balls, interior
points, volume gradient) uses this one rule (:func:`row_norms`), so a column of 1e-17 gives the
same results as an exact zero.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope._checks import finite_array
from rfp_sim.polytope.errors import DegeneratePolytopeError, UnboundedPolytopeError
from rfp_sim.polytope.halfspaces import (
    FLAT_RTOL,
    ChebyshevBall,
    chebyshev_ball,
    convex_hull,
    halfspace_vertices,
    row_norms,
    rows_in_use,
    violated_zero_rows,
)


@dataclass(frozen=True, eq=False)
class HPolytope:
    """Convex set ``{f : A f <= b}``; ``A`` (K, m), ``b`` (K,) stored read-only."""

    A: np.ndarray
    b: np.ndarray

    def __post_init__(self) -> None:
        A = finite_array(self.A, "A", (2,)).copy()
        b = finite_array(self.b, "b", (1,)).copy()
        if A.shape[0] != b.shape[0]:
            raise PolytopeError(f"A has {A.shape[0]} rows but b has {b.shape[0]} entries")
        if A.shape[1] < 2:
            raise PolytopeError(f"A must have at least 2 columns (dimension m >= 2), got {A.shape}")
        A.setflags(write=False)
        b.setflags(write=False)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "b", b)

    @property
    def dim(self) -> int:
        """Dimension m of the space."""
        return self.A.shape[1]

    @functools.cached_property
    def _chebyshev(self) -> ChebyshevBall | None:
        return chebyshev_ball(self.A, self.b)

    def _flat_tol(self, ball: ChebyshevBall) -> float:
        """Flat tolerance [units of f] from the Chebyshev ``ball`` (x_c, r) of a nonempty set.

        .. math:: \\text{FLAT\\_RTOL} \\, (1 + \\lVert x_c \\rVert + s_{(m+1)}), \\quad
                  s_i = (b_i - a_i \\cdot x_c) / \\lVert a_i \\rVert

        with :math:`s_{(m+1)}` the (m+1)-th smallest slack of the used rows: a bounded set has
        at least m + 1 facets, each within its diameter of x_c, so far (redundant) rows — e.g.
        b_i / ||a_i|| huge for a tiny a_i — never inflate the tolerance.
        """
        A_used, b_used, _ = rows_in_use(self.A, self.b)
        centre = ball.centre
        if len(b_used) == 0:
            return FLAT_RTOL
        slack = (b_used - A_used @ centre) / np.linalg.norm(A_used, axis=1)  # (K',)
        nearest = np.partition(slack, min(self.dim, len(slack) - 1))[: self.dim + 1]
        return FLAT_RTOL * (1.0 + float(np.linalg.norm(centre)) + float(np.max(nearest)))

    def is_empty(self) -> bool:
        """True when no f satisfies all rows (Chebyshev LP infeasible)."""
        return self._chebyshev is None

    def is_flat(self) -> bool:
        """True when the set is nonempty but has no interior (radius below the flat tolerance)."""
        ball = self._chebyshev
        return ball is not None and ball.radius <= self._flat_tol(ball)

    def contains(self, points: np.ndarray, tol: float = 1e-9) -> bool | np.ndarray:
        """Whether ``points`` (m,) or (N, m) satisfy every row within distance ``tol``.

        .. math:: (a_i \\cdot f - b_i) / \\lVert a_i \\rVert \\le \\text{tol} \\quad \\forall i
        """
        p = finite_array(points, "points", (1, 2))
        if p.shape[-1] != self.dim:
            raise PolytopeError(f"points must have last dimension {self.dim}, got {p.shape}")
        norms, used = row_norms(self.A)  # (K,)
        excess = p @ self.A.T - self.b  # (N, K) or (K,)
        safe = np.where(used, norms, 1.0)
        distance = np.where(used, excess / safe, np.where(self.b < 0.0, np.inf, -np.inf))
        inside = np.all(distance <= tol, axis=-1)
        return bool(inside) if p.ndim == 1 else inside

    def vertices(self, interior_point: np.ndarray | None = None) -> np.ndarray:
        """Vertices (V, m) by qhull ``HalfspaceIntersection``; (0, m) if empty.

        ``interior_point`` (m,) skips the Chebyshev LP when the caller knows a strictly interior
        point (strict for every used row; negligible rows only need ``b_i >= 0``). Raises
        :class:`DegeneratePolytopeError` for a flat set and :class:`UnboundedPolytopeError` for
        an unbounded one.
        """
        if interior_point is not None:
            self.check_interior(interior_point)
            return halfspace_vertices(self.A, self.b, np.asarray(interior_point, dtype=float))
        return self._vertices

    def check_interior(self, point: np.ndarray) -> None:
        """Raise :class:`PolytopeError` unless ``point`` (m,) is strictly inside."""
        x0 = finite_array(point, "interior_point", (1,))
        if x0.shape != (self.dim,):
            raise PolytopeError(f"interior_point must have shape ({self.dim},), got {x0.shape}")
        _, used = row_norms(self.A)
        if not (np.all(self.A[used] @ x0 < self.b[used])
                and not np.any(violated_zero_rows(self.b, used))):
            raise PolytopeError("interior_point is not strictly inside the polytope")

    @functools.cached_property
    def _vertices(self) -> np.ndarray:
        ball = self._chebyshev
        if ball is None:
            return np.zeros((0, self.dim))
        if np.isinf(ball.radius):
            raise UnboundedPolytopeError("the polytope is unbounded (it holds any ball)")
        if ball.radius <= self._flat_tol(ball):
            raise DegeneratePolytopeError(
                f"the polytope is flat (interior radius {ball.radius:.3g}); no qhull vertices")
        return halfspace_vertices(self.A, self.b, ball.centre)

    def faces(self) -> np.ndarray:
        """Boundary cells as indices into :meth:`vertices`.

        m = 3: outward-oriented triangles (F, 3). m = 2: polygon edges (E, 2) in
        counter-clockwise order. Empty set: (0, m).
        """
        points = self.vertices()
        if len(points) == 0:
            return np.zeros((0, self.dim), dtype=int)
        hull = convex_hull(points)
        if self.dim == 2:
            ring = hull.vertices  # counter-clockwise for 2-D input
            return np.column_stack([ring, np.roll(ring, -1)])
        simplices = hull.simplices.copy()  # (F, m)
        if self.dim == 3:
            p0, p1, p2 = (points[simplices[:, k]] for k in range(3))
            normal = np.cross(p1 - p0, p2 - p0)  # (F, 3)
            flip = np.einsum("fi,fi->f", normal, hull.equations[:, :3]) < 0.0
            simplices[flip] = simplices[flip][:, ::-1]
        return simplices

    def volume(self) -> float:
        """Volume [N³] (m = 3), area [N²] (m = 2); 0 for empty or flat, inf if unbounded."""
        ball = self._chebyshev
        if ball is None or ball.radius <= self._flat_tol(ball):
            return 0.0
        if np.isinf(ball.radius):
            return float("inf")
        try:
            points = self._vertices
        except UnboundedPolytopeError:
            return float("inf")
        return float(convex_hull(points).volume)

    def intersect(self, other: HPolytope) -> HPolytope:
        """Intersection by stacking the H-representations."""
        if other.dim != self.dim:
            raise PolytopeError(f"cannot intersect dimensions {self.dim} and {other.dim}")
        return HPolytope(np.vstack([self.A, other.A]), np.concatenate([self.b, other.b]))
