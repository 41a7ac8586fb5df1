"""exact_facet_mesh against qhull: same vertices, same volume and area, outward normals."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.polytope_cases import random_case
from scipy.spatial import ConvexHull

from rfp_sim.polytope import residual_force_polytope
from rfp_sim.polytope.facets import exact_facet_mesh


def _split(mesh):
    cut = np.cumsum(mesh.vertex_counts)[:-1]
    return (np.split(mesh.positions, cut), np.split(mesh.normals, cut),
            np.split(mesh.triangles, np.cumsum(mesh.triangle_counts)[:-1]),
            np.split(mesh.edges, np.cumsum(mesh.edge_counts)[:-1]))


@pytest.mark.parametrize("n", [3, 6, 7])
def test_batched_mesh_equals_the_qhull_polytope(n):
    cases = [random_case(3, n, seed) for seed in range(8)]
    J, tau = np.stack([c[0] for c in cases]), np.stack([c[1] for c in cases])
    lo, hi = cases[0][2], cases[0][3]
    tau = 0.5 * (hi + lo) + 0.8 * (tau - 0.5 * (hi + lo)) / np.max(
        np.abs(tau - 0.5 * (hi + lo)) / (0.5 * (hi - lo)), axis=1, keepdims=True)  # inside
    mesh = exact_facet_mesh(J, tau, lo, hi)
    for k, (p, normals, tris, edges) in enumerate(zip(*_split(mesh), strict=True)):
        reference = residual_force_polytope(J[k], tau[k], lo, hi).vertices()
        hull = ConvexHull(reference)
        unique = np.unique(np.round(p / hull.max_bound.max(), 9), axis=0)
        assert len(unique) == len(reference)
        gap = np.linalg.norm(p[:, None] - reference[None], axis=2).min(axis=1)
        assert gap.max() < 1e-7 * np.abs(reference).max()
        a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
        cross = np.cross(b - a, c - a)
        assert np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6 == pytest.approx(
            hull.volume, rel=1e-9)
        assert 0.5 * np.linalg.norm(cross, axis=1).sum() == pytest.approx(hull.area, rel=1e-9)
        along = np.einsum("ij,ij->i", cross, normals[tris[:, 0]])  # normal = facet's, outward
        np.testing.assert_allclose(along, np.linalg.norm(cross, axis=1), rtol=1e-7, atol=1e-9)
        assert len(edges) == len(p)  # one segment per facet corner, each edge twice


def test_empty_set_has_no_facets():
    J, tau, lo, hi = random_case(3, 7, 1)
    tau_out = hi + 10.0 * (hi - lo)  # far beyond the limits: no f brings every joint back
    assert residual_force_polytope(J, tau_out, lo, hi).is_empty()  # the Chebyshev LP agrees
    mesh = exact_facet_mesh(np.stack([J, J]), np.stack([tau, tau_out]), lo, hi)
    assert mesh.vertex_counts[0] > 0 and mesh.vertex_counts[1] == 0
    assert mesh.triangle_counts[1] == 0
