r"""Volume of a 3-D H-polytope with its gradient and Hessian from one qhull call.

One ``HalfspaceIntersection`` gives the vertices and, for each, the m = 3 rows whose planes
meet there (its ``dual_facets``). Fixing that incidence — the **cells**: each vertex's three
rows, and each facet as a fan of triangles over its vertices ordered about the outward normal —
everything else is smooth linear algebra in (A, b):

.. math::

    v = N_v^{-1} d_v, \qquad
    S_i = \sum_{t \in F_i} \tfrac12 \big((p_1 - p_0) \times (p_2 - p_0)\big) \cdot \hat a_i,
    \qquad V = \tfrac13 \sum_i S_i \frac{b_i}{\lVert a_i \rVert}

(N_v the three rows of vertex v, d_v their offsets; the last identity is the divergence theorem
with the origin as reference point). The gradient is that of
:func:`~rfp_sim.polytope.volume.volume_gradient` (:math:`\partial V/\partial b_i =
S_i/\lVert a_i \rVert`, :math:`\partial V/\partial a_i = -S_i \bar f_i / \lVert a_i \rVert`),
and the Hessian is the central difference of that gradient **with the cells held fixed**: each
perturbed gradient is a batched 3×3 solve and a sum over triangles, no further qhull call. The
incidence is locally constant wherever V is twice differentiable (simple vertices), so this is
the exact Hessian up to the O(h²) difference error. Where rows coincide (a degenerate set, like
the pinv zonotope of three coplanar Jacobian columns) perturbing one row breaks the degeneracy
and this Hessian in (A, b) is not the one along a family that keeps it: the planner's g_F
differentiates in its own variables instead (:mod:`rfp_sim.planners.objectives.node_volume`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.spatial import HalfspaceIntersection
from scipy.spatial import QhullError as ScipyQhullError

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope.halfspaces import row_norms

#: Relative step of the central differences of the gradient that give the Hessian.
HESSIAN_STEP = 1e-6


class VolumeCells(NamedTuple):
    """Fixed incidence: vertex rows (V, 3), triangles (T, 3) of vertex indices, and the row
    (facet) of each triangle (T,), sorted by facet."""

    vertex_rows: np.ndarray
    triangles: np.ndarray
    facet: np.ndarray


class VolumeDerivatives(NamedTuple):
    """V [N³], dV/dA (K, m), dV/db (K,), and the Hessian (P, P) of V with respect to
    x = (vec(A) column-major, b) of the first ``rows`` rows, P = rows·(m + 1)."""

    volume: float
    dV_dA: np.ndarray  # noqa: N815 (the maths name)
    dV_db: np.ndarray  # noqa: N815
    hessian: np.ndarray


def _cross(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """x × y over the last axis (3,), batched; cheaper than ``np.cross`` on small batches."""
    return np.stack([x[..., 1] * y[..., 2] - x[..., 2] * y[..., 1],
                     x[..., 2] * y[..., 0] - x[..., 0] * y[..., 2],
                     x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0]], axis=-1)


def _solve3(N: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Batched 3×3 solves N v = d by Cramer's rule: N (..., 3, 3), d (..., 3) → v (..., 3)."""
    r0, r1, r2 = N[..., 0, :], N[..., 1, :], N[..., 2, :]
    c12, c20, c01 = _cross(r1, r2), _cross(r2, r0), _cross(r0, r1)
    det = np.einsum("...i,...i->...", r0, c12)
    return (d[..., 0, None] * c12 + d[..., 1, None] * c20 + d[..., 2, None] * c01) / det[..., None]


def volume_cells(A: np.ndarray, b: np.ndarray, interior: np.ndarray) -> VolumeCells:
    """Cells of the bounded ``A f <= b`` (K, 3) around the strictly interior point (3,)."""
    if A.shape[-1] != 3:
        raise PolytopeError(f"volume cells are implemented for m = 3, got m = {A.shape[-1]}")
    norms, used = row_norms(A)
    rows = np.flatnonzero(used)
    halfspaces = np.hstack([A[rows], -b[rows, None]])
    try:
        with np.errstate(divide="ignore", invalid="ignore"):
            hsi = HalfspaceIntersection(halfspaces, interior, qhull_options="Qt")
    except (ScipyQhullError, ValueError) as e:
        raise PolytopeError(f"qhull halfspace intersection failed: {e}") from e
    if not np.all(np.isfinite(hsi.intersections)) or np.any(hsi.dual_equations[:, -1] >= 0.0):
        raise PolytopeError("the halfspaces do not bound a polytope")
    vertex_rows = rows[np.asarray(hsi.dual_facets, dtype=int)]  # (V, 3) into A's rows
    points = hsi.intersections  # (V, 3)
    facet = vertex_rows.ravel()  # (3V,) one (facet, vertex) pair per entry
    vertex = np.repeat(np.arange(len(points)), 3)
    counts = np.bincount(facet, minlength=len(b))  # vertices per facet
    centre = np.stack([np.bincount(facet, weights=points[vertex, i], minlength=len(b))
                       for i in range(3)], axis=-1) / np.maximum(counts, 1)[:, None]
    normal = A / np.where(norms > 0.0, norms, 1.0)[:, None]  # (K, 3)
    u = _cross(normal, np.eye(3)[np.argmin(np.abs(normal), axis=1)])
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    w = _cross(normal, u)  # (u, w, n̂) right-handed: ascending angle is CCW about n̂
    rel = points[vertex] - centre[facet]
    angle = np.arctan2(np.einsum("pi,pi->p", rel, w[facet]), np.einsum("pi,pi->p", rel, u[facet]))
    order = np.lexsort((angle, facet))  # grouped by facet, CCW within each
    facet, vertex = facet[order], vertex[order]
    start = np.searchsorted(facet, facet)  # first entry of each pair's facet
    fan = (np.arange(len(facet)) - start >= 1) & (np.arange(len(facet)) - start
                                                   <= counts[facet] - 2)
    fan &= counts[facet] >= 3
    k = np.flatnonzero(fan)
    triangles = np.stack([vertex[start[k]], vertex[k], vertex[k + 1]], axis=1)
    return VolumeCells(vertex_rows, triangles.reshape(-1, 3), facet[k])


def _facet_sums(values: np.ndarray, facet: np.ndarray, rows: int) -> np.ndarray:
    """Σ over the triangles of each facet, (..., T) → (..., K): a segment sum over the last
    axis (the triangles come sorted by facet), not a product with a (T, K) incidence matrix,
    which would hand a large product to a multi-threaded BLAS for a few thousand additions."""
    out = np.zeros((*values.shape[:-1], rows))
    if len(facet) == 0:
        return out
    if np.any(facet[1:] < facet[:-1]):  # not sorted (cells built elsewhere): sort them
        order = np.argsort(facet, kind="stable")
        values, facet = values[..., order], facet[order]
    start = np.flatnonzero(np.r_[True, facet[1:] != facet[:-1]])  # (F,) first triangle of each
    out[..., facet[start]] = np.add.reduceat(values, start, axis=-1)
    return out


def cell_gradient(A: np.ndarray, b: np.ndarray, cells: VolumeCells
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """V (...,), dV/dA (..., K, 3), dV/db (..., K) of batched (A, b) with the cells fixed."""
    v = _solve3(A[..., cells.vertex_rows, :], b[..., cells.vertex_rows])  # (..., V, 3)
    p0, p1, p2 = (v[..., cells.triangles[:, j], :] for j in range(3))  # (..., T, 3)
    norms = np.sqrt(np.einsum("...ki,...ki->...k", A, A))  # (..., K)
    safe = np.where(norms > 0.0, norms, 1.0)
    unit = A[..., cells.facet, :] / safe[..., cells.facet, None]  # (..., T, 3)
    area = 0.5 * np.einsum("...ti,...ti->...t", _cross(p1 - p0, p2 - p0), unit)  # (..., T)
    S = _facet_sums(area, cells.facet, A.shape[-2])  # (..., K)
    moment = np.swapaxes(_facet_sums(np.swapaxes(area[..., None] * (p0 + p1 + p2) / 3.0,
                                                 -1, -2), cells.facet, A.shape[-2]),
                         -1, -2)  # (..., K, 3)
    dV_db = S / safe
    volume = np.sum(dV_db * b, axis=-1) / 3.0
    return volume, -moment / safe[..., None], dV_db


def cell_hessian(A: np.ndarray, b: np.ndarray, cells: VolumeCells, rows: int) -> np.ndarray:
    """Hessian (P, P) of V with respect to x = (vec(A) column-major, b) of the first ``rows``
    rows, P = rows·4, by central differences of :func:`cell_gradient` (cells fixed). Rows that
    meet no vertex (redundant) have zero rows and columns and are not perturbed."""
    K = int(rows)
    active = np.unique(cells.vertex_rows[cells.vertex_rows < K])  # rows on the boundary
    index = np.concatenate([active + c * K for c in range(4)])  # their entries of x (P',)
    x = np.concatenate([A[:K].ravel(order="F"), b[:K]])  # (P,)
    step = HESSIAN_STEP * (1.0 + np.abs(x[index]))  # (P',)
    n = len(index)
    xs = np.broadcast_to(x, (2 * n, len(x))).copy()
    xs[np.arange(n), index] += step
    xs[n + np.arange(n), index] -= step
    A_batch = np.broadcast_to(A, (2 * n, *A.shape)).copy()
    b_batch = np.broadcast_to(b, (2 * n, len(b))).copy()
    A_batch[:, :K, :] = xs[:, :3 * K].reshape(2 * n, 3, K).transpose(0, 2, 1)
    b_batch[:, :K] = xs[:, 3 * K:]
    _, gA, gb = cell_gradient(A_batch, b_batch, cells)
    grads = np.concatenate([gA[:, :K, :].transpose(0, 2, 1).reshape(2 * n, -1),
                            gb[:, :K]], axis=1)[:, index]  # (2n, n)
    block = ((grads[:n] - grads[n:]) / (2.0 * step[:, None])).T
    hessian = np.zeros((len(x), len(x)))
    hessian[np.ix_(index, index)] = 0.5 * (block + block.T)
    return hessian


def volume_derivatives(A: np.ndarray, b: np.ndarray, interior: np.ndarray,
                       rows: int | None = None) -> VolumeDerivatives:
    """V, gradient and Hessian of ``A f <= b`` (K, 3); the Hessian is taken with respect to
    the first ``rows`` rows (all by default; e.g. a cone's constant rows left out)."""
    A, b = np.asarray(A, dtype=float), np.asarray(b, dtype=float)
    cells = volume_cells(A, b, interior)
    volume, dV_dA, dV_db = cell_gradient(A, b, cells)
    hessian = cell_hessian(A, b, cells, len(b) if rows is None else rows)
    return VolumeDerivatives(float(volume), dV_dA, dV_db, hessian)
