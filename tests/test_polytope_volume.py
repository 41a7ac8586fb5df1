"""Volumes: boxes, cone ∩ polytope against Monte Carlo, and the volume gradient."""

from __future__ import annotations

import numpy as np
import pytest

from rfp_sim.polytope import (
    Cone,
    HPolytope,
    cone_intersection,
    cone_volume,
    residual_force_polytope,
    volume_gradient,
)


def box(lower: np.ndarray, upper: np.ndarray) -> HPolytope:
    m = len(lower)
    return HPolytope(np.vstack([np.eye(m), -np.eye(m)]), np.concatenate([upper, -lower]))


def test_box_volume_is_product_of_sides():
    assert box(np.array([-1.0, -2.0, 0.5]), np.array([3.0, 1.0, 2.0])).volume() == pytest.approx(
        4.0 * 3.0 * 1.5)
    assert box(np.array([-1.0, 2.0]), np.array([4.0, 2.5])).volume() == pytest.approx(2.5)
    # a rotated, non-unit-row box: same volume
    rotation = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    scaled = HPolytope(np.vstack([rotation.T, -rotation.T]) * 7.0, 7.0 * np.ones(6))
    assert scaled.volume() == pytest.approx(8.0)
    # residual polytope of J = I is the shifted torque box
    lo, hi = np.array([-3.0, -2.0, -1.0]), np.array([1.0, 2.0, 5.0])
    for method in ("exact", "pinv"):
        polytope = residual_force_polytope(np.eye(3), np.array([0.5, 0, 0]), lo, hi, method)
        assert polytope.volume() == pytest.approx(4.0 * 4.0 * 6.0)


def lwr_case(lwr, seed: int):
    """A random J (3, 7) with the LWR's torque limits and τ within half of them."""
    rng = np.random.default_rng(seed)
    lo, hi = lwr.limits.tau_min, lwr.limits.tau_max
    return rng.uniform(-0.8, 0.8, (3, 7)), 0.5 * hi * rng.uniform(-1, 1, 7), lo, hi


@pytest.mark.parametrize("method", ["exact", "pinv"])
def test_cone_volume_grows_with_half_angle(lwr, method):
    J, tau, lo, hi = lwr_case(lwr, 3)
    volumes = [cone_volume(J, tau, lo, hi, Cone.from_angle(90.0, angle), method)
               for angle in (5, 15, 30, 45, 60, 80)]
    assert np.all(np.diff(volumes) > 0.0) and volumes[0] > 0.0
    whole = residual_force_polytope(J, tau, lo, hi, method).volume()
    assert volumes[-1] < whole


@pytest.mark.parametrize(("method", "m"), [("exact", 3), ("pinv", 3), ("exact", 2)])
def test_cone_volume_matches_monte_carlo(lwr, method, m):
    J, tau, lo, hi = lwr_case(lwr, 5)
    J = J[:m]
    axis = np.array([0.3, -0.5, 0.8])[:m]
    half_angle_deg = 35.0
    # k = 256 inscribed planes: within 1e-4 of the circular cone, which Monte Carlo samples
    cone = Cone.from_vector(axis, half_angle_deg, k=256)
    polytope = residual_force_polytope(J, tau, lo, hi, method)
    exact_value = cone_volume(J, tau, lo, hi, cone, method)
    assert exact_value == pytest.approx(cone_intersection(polytope, cone).volume(), rel=1e-9)
    vertices = polytope.vertices()
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    samples = np.random.default_rng(42).uniform(low, high, size=(400_000, m))
    unit_axis = axis / np.linalg.norm(axis)
    cosine = samples @ unit_axis / np.linalg.norm(samples, axis=1)
    hits = polytope.contains(samples, tol=0.0) & (cosine >= np.cos(np.deg2rad(half_angle_deg)))
    fraction = hits.mean()
    box_volume = np.prod(high - low)
    sigma = box_volume * np.sqrt(fraction * (1 - fraction) / len(samples))
    assert abs(exact_value - box_volume * fraction) < 3.0 * sigma + 2e-4 * exact_value


def test_circumscribed_cone_contains_inscribed(lwr):
    inner = Cone.from_angle(45.0, 20.0, k=6)
    outer = Cone.from_angle(45.0, 20.0, k=6, circumscribed=True)
    J, tau, lo, hi = lwr_case(lwr, 7)
    assert cone_volume(J, tau, lo, hi, inner) < cone_volume(J, tau, lo, hi, outer)
    np.testing.assert_allclose(Cone.from_angle(0.0, 10.0).axis, [-1.0, 0.0, 0.0])  # from the front
    A, b = inner.halfspaces()
    assert A.shape == (6, 3) and np.all(b == 0.0) and np.all(A @ inner.axis < 0.0)
    # edges are on the circular cone: angle to the axis = half-angle
    np.testing.assert_allclose(inner.edges() @ inner.axis, np.cos(np.deg2rad(20.0)))
    wedge = Cone.from_angle(90.0, 30.0, dim=2)
    assert wedge.halfspaces()[0].shape == (2, 2)


@pytest.mark.parametrize("m", [2, 3])
def test_volume_gradient_by_finite_differences(m):
    rng = np.random.default_rng(11)
    J = rng.uniform(-0.8, 0.8, (m, 5))
    polytope = residual_force_polytope(J, rng.uniform(-5, 5, 5), -20 * np.ones(5), 20 * np.ones(5))
    A = polytope.A * rng.uniform(0.5, 2.0, (len(polytope.b), 1))  # rows not unit
    b = polytope.b * np.linalg.norm(A, axis=1) / np.linalg.norm(polytope.A, axis=1)
    volume, dV_db, dV_dA = volume_gradient(A, b)
    assert volume == pytest.approx(polytope.volume(), rel=1e-9)
    step = 1e-5
    for i in range(len(b)):
        db = np.zeros_like(b)
        db[i] = step
        numeric = (HPolytope(A, b + db).volume() - HPolytope(A, b - db).volume()) / (2 * step)
        assert dV_db[i] == pytest.approx(numeric, rel=1e-5, abs=1e-6 * volume)
        for j in range(m):
            dA = np.zeros_like(A)
            dA[i, j] = step
            numeric = (HPolytope(A + dA, b).volume() - HPolytope(A - dA, b).volume()) / (2 * step)
            assert dV_dA[i, j] == pytest.approx(numeric, rel=1e-4, abs=1e-6 * volume)


def test_volume_gradient_redundant_row_is_zero():
    A = np.vstack([np.eye(3), -np.eye(3), [[1.0, 1.0, 1.0]]])
    b = np.array([1.0, 2.0, 3.0, 1.0, 1.0, 1.0, 100.0])  # last row never touches the box
    volume, dV_db, dV_dA = volume_gradient(A, b)
    assert volume == pytest.approx(24.0)
    np.testing.assert_allclose(dV_db, [12.0, 8.0, 6.0, 12.0, 8.0, 6.0, 0.0])
    np.testing.assert_allclose(dV_dA[0], [-12.0, -6.0, -12.0])  # -area * centroid (1, 0.5, 1)
    np.testing.assert_allclose(dV_dA[-1], 0.0)


@pytest.mark.parametrize("method", ["exact", "pinv"])
def test_cone_volume_row_pruning_keeps_the_set(lwr, method):
    """cone_volume drops rows that cannot cut C ∩ P before qhull; the volume equals the
    plain H-rep intersection's (HPolytope.intersect + volume, every row kept)."""
    from rfp_sim.polytope import Cone, cone_intersection, cone_volume, residual_force_polytope

    rng = np.random.default_rng(11)
    lim = lwr.limits.tau_max  # (7,) [N m]
    np.testing.assert_array_equal(lwr.limits.tau_min, -lim)  # the LWR's limits are symmetric
    for _ in range(30):
        J = rng.uniform(-0.8, 0.8, size=(3, 7))
        tau = rng.uniform(-0.6, 0.6, size=7) * lim
        cone = Cone.from_angle(rng.uniform(0, 360), rng.uniform(5, 60), k=int(rng.integers(3, 12)))
        plain = cone_intersection(residual_force_polytope(J, tau, -lim, lim, method), cone)
        assert cone_volume(J, tau, -lim, lim, cone, method) == pytest.approx(plain.volume(),
                                                                            rel=1e-9)
