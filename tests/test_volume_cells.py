"""Volume, gradient and Hessian from one qhull call (the cells) against independent paths."""

from __future__ import annotations

import numpy as np
import pytest

from rfp_sim.polytope import Cone, HPolytope
from rfp_sim.polytope.halfspaces import ray_interior_points
from rfp_sim.polytope.volume import volume_gradient
from rfp_sim.polytope.volume_cells import volume_derivatives


def _case(seed: int, direction: np.ndarray):
    """Random 6-joint admissible set ∩ a 30° cone: A (12 + 8, 3), b, interior point."""
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(3, 6))
    lo, hi = -rng.uniform(20.0, 80.0, 6), rng.uniform(20.0, 80.0, 6)
    tau = rng.uniform(0.5 * lo, 0.5 * hi)
    cone = Cone.from_vector(direction, 30.0)
    cone_A, cone_b = cone.halfspaces()
    A = np.vstack([J.T, -J.T, cone_A])
    b = np.concatenate([tau - lo, hi - tau, cone_b])
    point, ok = ray_interior_points(A, b, cone.axis)
    assert ok
    return A, b, point


@pytest.mark.parametrize(("seed", "direction"), [(0, [1.0, 0.0, 0.0]), (1, [0.0, 0.0, -1.0]),
                                                 (2, [0.3, -0.5, 0.8])])
def test_cells_give_the_hull_volume_its_gradient_and_hessian(seed, direction):
    A, b, point = _case(seed, np.asarray(direction))
    K = 12
    d = volume_derivatives(A, b, point, rows=K)
    # volume by qhull's ConvexHull of the vertices; gradient by facet areas matched to rows
    assert d.volume == pytest.approx(HPolytope(A, b).volume(), rel=1e-10)
    reference = volume_gradient(A, b, interior_point=point)
    np.testing.assert_allclose(d.dV_db, reference.dV_db, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(d.dV_dA, reference.dV_dA, rtol=1e-9, atol=1e-6)

    def grad(x: np.ndarray) -> np.ndarray:  # the qhull gradient of the first K rows
        A_x = A.copy()
        A_x[:K] = x[:3 * K].reshape(3, K).T
        g = volume_gradient(A_x, np.concatenate([x[3 * K:], b[K:]]), interior_point=point)
        return np.concatenate([g.dV_dA[:K].ravel(order="F"), g.dV_db[:K]])

    x = np.concatenate([A[:K].ravel(order="F"), b[:K]])
    H = np.zeros((len(x), len(x)))
    for j in range(len(x)):  # central differences, a fresh qhull call at each point
        e = np.zeros(len(x))
        e[j] = 1e-5 * (1.0 + abs(x[j]))
        H[:, j] = (grad(x + e) - grad(x - e)) / (2.0 * e[j])
    assert np.max(np.abs(d.hessian - H)) <= 1e-6 * np.max(np.abs(H))
