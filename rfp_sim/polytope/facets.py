"""Batched facet meshes of the exact admissible set in 3-D without qhull (many frames at once).

The exact set is n slabs, :math:`\\{ f : \\tau - \\tau_{max} \\le J^T f \\le \\tau - \\tau_{min}
\\}`. Every vertex lies on the bounding planes of three joints i < j < k, one side c each
(Cramer's rule with cross products of the columns):

.. math:: v = \\frac{c_i (J_j \\times J_k) + c_j (J_k \\times J_i) + c_k (J_i \\times J_j)}
                {\\det[J_i, J_j, J_k]}

kept when it satisfies every slab (within ``VERTEX_RTOL`` × the set's extent). The corners of
a facet (row r of :func:`~rfp_sim.polytope.force.exact_halfspaces`: r = i for
:math:`J_i \\cdot f \\le \\tau_i - \\tau_{min,i}`, r = n + i for the other side) are the kept
vertices on it, ordered by angle about its outward normal; a fan from the first corner gives
outward triangles, consecutive corners the edges. Each facet has its own copies of its
corners, so the vertex normals are the facet normals (flat shading). The mesh has the vertices
of :meth:`~rfp_sim.polytope.hpolytope.HPolytope.vertices` and bounds the same volume (tested).

C(n, 3) · 8 candidates per polytope, evaluated for the whole batch in numpy. The set must be
bounded (J of rank 3); a polytope without vertices (empty, or unbounded) gets no facets.
"""

from __future__ import annotations

from functools import cache
from typing import NamedTuple

import numpy as np

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope._checks import check_inputs
from rfp_sim.polytope.force import exact_halfspaces
from rfp_sim.polytope.halfspaces import row_norms

#: A candidate vertex is kept when no row is violated by more than VERTEX_RTOL × (1 + extent).
VERTEX_RTOL = 1e-9
#: Triples with |det| <= SINGULAR_RTOL · ‖a_i‖‖a_j‖‖a_k‖ (near-parallel rows) give no vertex.
SINGULAR_RTOL = 1e-10


class FacetMesh(NamedTuple):
    """B meshes stacked: per-polytope counts say which rows belong to which polytope.

    ``positions`` (V, 3) and ``normals`` (V, 3, unit outward) of the facet corners,
    ``triangles`` (T, 3) indices into the corners of their own polytope, ``edges`` (E, 2, 3)
    boundary segments (each edge once per adjacent facet); ``vertex_counts``,
    ``triangle_counts``, ``edge_counts`` (B,). A polytope with no vertex (empty) has zero
    counts.
    """

    positions: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray
    edges: np.ndarray
    vertex_counts: np.ndarray
    triangle_counts: np.ndarray
    edge_counts: np.ndarray


@cache
def _triples(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Joint triples i < j < k (T, 3) and the 8 side choices (8, 3), True = upper side."""
    i, j, k = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    keep = (i < j) & (j < k)
    sides = ((np.arange(8)[:, None] >> np.arange(3)) & 1).astype(bool)
    return np.stack([i[keep], j[keep], k[keep]], axis=1), sides


def _vertices(J: np.ndarray, lower: np.ndarray,
              upper: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices of the slabs ``lower <= Jᵀ f <= upper``; J (B, 3, n), bounds (B, n).

    Returns the polytope of each vertex (N,), the vertices (N, 3) and their three rows (N, 3).
    """
    n = J.shape[-1]
    triples, sides = _triples(n)  # (T, 3), (8, 3)
    cols = np.swapaxes(J, -1, -2)  # (B, n, 3)
    norms, used = row_norms(cols)  # (B, n)
    ci, cj, ck = (cols[:, triples[:, r]] for r in range(3))  # (B, T, 3)
    cross = np.stack([np.cross(cj, ck), np.cross(ck, ci), np.cross(ci, cj)], axis=2)
    det = np.sum(ci * cross[:, :, 0], axis=-1)  # (B, T)
    regular = (np.abs(det) > SINGULAR_RTOL * np.prod(norms[:, triples], axis=-1)) \
        & np.all(used[:, triples], axis=-1)
    level = np.where(sides, upper[:, triples][:, :, None], lower[:, triples][:, :, None])
    v = (level @ cross) / np.where(regular, det, 1.0)[:, :, None, None]  # (B, T, 8, 3)
    value = (v.reshape(len(J), -1, 3) @ J).reshape(*v.shape[:-1], n)  # (B, T, 8, n): Jᵀ v
    extent = np.max(np.where(regular[..., None], np.linalg.norm(v, axis=-1), 0.0), axis=(1, 2))
    tol = VERTEX_RTOL * (1.0 + extent)[:, None, None, None] * norms[:, None, None, :]
    inside = (value >= lower[:, None, None] - tol) & (value <= upper[:, None, None] + tol)
    inside |= ~used[:, None, None, :] & ((lower <= 0.0) & (upper >= 0.0))[:, None, None, :]
    ok = regular[..., None] & np.all(inside, axis=-1)  # (B, T, 8)
    poly, t, side = np.nonzero(ok)
    rows = triples[t] + n * ~sides[side]  # upper side -> row i, lower side -> row n + i
    return poly, v[poly, t, side], rows


def exact_facet_mesh(J: np.ndarray, tau: np.ndarray, tau_min: np.ndarray,
                     tau_max: np.ndarray) -> FacetMesh:
    """Facet meshes of B exact admissible sets; J (B, 3, n), tau (B, n), limits (n,)."""
    jacobian, torque, lo, hi = check_inputs(J, tau, tau_min, tau_max)
    if jacobian.ndim != 3 or jacobian.shape[1] != 3:
        raise PolytopeError(f"exact_facet_mesh takes J (B, 3, n), got {jacobian.shape}")
    n_poly, n = jacobian.shape[0], jacobian.shape[2]
    poly, v, rows = _vertices(jacobian, torque - hi, torque - lo)
    A = exact_halfspaces(jacobian, torque, lo, hi).A  # (B, 2n, 3)
    return _mesh(A, poly, v, rows, n_poly, 2 * n)


def _group_starts(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and length of each run of equal values in a sorted ``key``."""
    start = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    return start, np.diff(np.r_[start, key.size])


def _mesh(A: np.ndarray, poly: np.ndarray, v: np.ndarray, rows: np.ndarray, n_poly: int,
          n_rows: int) -> FacetMesh:
    """Facets from vertices: polytope (N,), position (N, 3) and defining rows (N, 3) of each."""
    # every vertex is a corner of the three facets (rows) that define it
    corner_poly = np.repeat(poly, 3)
    corner_row = rows.reshape(-1)
    corner_pos = np.repeat(v, 3, axis=0)  # (3N, 3)
    norms, used = row_norms(A)
    normal = (A / np.where(used, norms, 1.0)[..., None])[corner_poly, corner_row]  # (N, 3)
    key = corner_poly * n_rows + corner_row  # facet id, polytope-major
    sums = np.stack([np.bincount(key, corner_pos[:, i], n_poly * n_rows) for i in range(3)], -1)
    centre = sums / np.maximum(np.bincount(key, minlength=n_poly * n_rows), 1)[:, None]
    helper = np.where(np.abs(normal[:, :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    e1 = np.cross(normal, helper)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    e2 = np.cross(normal, e1)  # (e1, e2, normal) right-handed: CCW seen from outside
    rel = corner_pos - centre[key]
    order = np.lexsort((np.arctan2(np.sum(rel * e2, -1), np.sum(rel * e1, -1)), key))
    start, count = _group_starts(key[order])
    facet = count >= 3  # not an edge or a vertex that only touches the plane
    start, count = start[facet], count[facet]
    keep = order[np.repeat(start, count) + _ranks(count)]  # corners of drawn facets, in order
    positions, corner_poly = corner_pos[keep], corner_poly[keep]
    vertex_counts = np.bincount(corner_poly, minlength=n_poly)
    offset = np.r_[0, np.cumsum(vertex_counts)[:-1]]  # first corner of each polytope
    first = np.r_[0, np.cumsum(count)[:-1]]  # first corner of each facet in ``positions``
    fan = np.repeat(first, count - 2) + _ranks(count - 2)  # corner j of each triangle, j >= 1
    base = np.repeat(first, count - 2)
    local = offset[corner_poly]  # (N',) subtract to index within the polytope
    tris = np.stack([base, fan + 1, fan + 2], axis=-1)
    nxt = np.arange(positions.shape[0]) + 1
    last = first + count - 1
    nxt[last] = first
    return FacetMesh(
        positions=positions, normals=normal[keep],
        triangles=(tris - local[base][:, None]).astype(np.uint32),
        edges=np.stack([positions, positions[nxt]], axis=1), vertex_counts=vertex_counts,
        triangle_counts=np.bincount(corner_poly[base], minlength=n_poly)
        if base.size else np.zeros(n_poly, dtype=int),
        edge_counts=vertex_counts)


def _ranks(count: np.ndarray) -> np.ndarray:
    """0, 1, .., c - 1 for each c of ``count``, concatenated."""
    total = int(np.sum(count))
    return np.arange(total) - np.repeat(np.r_[0, np.cumsum(count)[:-1]], count)
