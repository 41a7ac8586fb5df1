"""Independent oracles: pycapacity's vertex enumeration and the hull of the mapped torque box."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from helpers.polytope_cases import random_case
from pycapacity.robot import force_polytope as pycapacity_force_polytope
from scipy.spatial import ConvexHull

from rfp_sim.polytope import Zonotope, residual_force_polytope, residual_zonotope

CASES = list(itertools.product([2, 3], [3, 6, 7], range(4)))


def case(m: int, n: int, seed: int):
    """Any J (no conditioning filter), τ within 0.8× the half-width of the box."""
    return random_case(m, n, 1000 + seed, inside=0.8, max_cond=None)


def same_point_sets(a: np.ndarray, b: np.ndarray, atol: float) -> None:
    assert a.shape == b.shape
    distances = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)  # (V, V)
    assert np.all(distances.min(axis=1) < atol) and np.all(distances.min(axis=0) < atol)


@pytest.mark.parametrize(("m", "n", "seed"), CASES)
def test_exact_vertices_equal_pycapacity(m, n, seed):
    J, tau, lo, hi = case(m, n, seed)
    # pycapacity: {f : J^T f = t - t_bias, t_min <= t <= t_max}; ours: t_min <= tau - J^T f
    # <= t_max, i.e. pycapacity's set with t_bias = tau, mirrored f -> -f.
    reference = -pycapacity_force_polytope(J, hi, lo, t_bias=tau).vertices.T  # (V, m)
    ours = residual_force_polytope(J, tau, lo, hi, "exact").vertices()
    hull_vertices = reference[ConvexHull(reference).vertices]  # drop interior duplicates
    scale = np.max(np.abs(ours))
    same_point_sets(np.unique(np.round(ours / scale, 9), axis=0) * scale,
                    np.unique(np.round(hull_vertices / scale, 9), axis=0) * scale, 1e-6 * scale)


@pytest.mark.parametrize(("m", "n", "seed"), CASES)
def test_pinv_facets_equal_hull_of_mapped_box(m, n, seed):
    J, tau, lo, hi = case(m, n, seed)
    pick = np.array(list(itertools.product([0, 1], repeat=n)), dtype=bool)  # (2ⁿ, n)
    mapped = (tau - np.where(pick, hi, lo)) @ np.linalg.pinv(J)  # rows: J^{+T}(τ − t)
    hull = ConvexHull(mapped)
    scale = np.max(np.abs(mapped))
    hull_rows = np.unique(np.round(np.column_stack(
        [hull.equations[:, :-1], -hull.equations[:, -1] / scale]), 8), axis=0)
    polytope = residual_force_polytope(J, tau, lo, hi, "pinv")
    norms = np.linalg.norm(polytope.A, axis=1, keepdims=True)
    our_rows = np.unique(np.round(np.column_stack(
        [polytope.A / norms, polytope.b[:, None] / norms / scale]), 8), axis=0)
    np.testing.assert_allclose(our_rows, hull_rows, atol=2e-8)
    assert polytope.volume() == pytest.approx(hull.volume, rel=1e-9)


def test_zonotope_matches_definition():
    J, tau, lo, hi = case(3, 7, 0)
    zonotope = residual_zonotope(J, tau, lo, hi)
    pinv_t = np.linalg.pinv(J).T  # (m, n)
    np.testing.assert_allclose(zonotope.centre, pinv_t @ (tau - 0.5 * (hi + lo)), atol=1e-12)
    np.testing.assert_allclose(zonotope.generators, (pinv_t * 0.5 * (hi - lo)).T, atol=1e-12)
    box = Zonotope(np.zeros(2), np.array([[1.0, 0.0], [0.0, 2.0]]))
    assert box.to_hpolytope().volume() == pytest.approx(8.0)
    same_point_sets(box.to_hpolytope().vertices(), box.box_vertices(), 1e-12)
