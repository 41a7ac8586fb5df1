"""A Jacobian column that is zero only up to round-off behaves exactly like a zero column.

The KUKA LWR4's joint 7 turns about an axis through the EE point, so its column of the linear
Jacobian is ~1e-17, not 0. Such rows are negligible (ZERO_ROW_RTOL × the largest row norm) and
must neither make the set look flat nor dominate any tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
from pycapacity.robot import force_polytope as pycapacity_force_polytope
from scipy.spatial import ConvexHull

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope import (
    Cone,
    cone_intersection,
    cone_volume,
    largest_ball,
    largest_ball_lp,
    residual_force_polytope,
    volume_gradient,
)
from rfp_sim.polytope.halfspaces import ray_interior_points

Q = np.array([0.0, 0.4, 0.0, -1.6, 0.0, 0.8, 0.0])  # [rad]
CONE = Cone.from_angle(0.0, 30.0)  # push from the front: axis (-1, 0, 0)


@pytest.fixture(scope="module")
def lwr_case(lwr):
    """Real LWR4 Jacobian (3, 7) [m], gravity torque (7,) [N·m] and limits at Q."""
    robot = lwr
    J = robot.ee_jacobian(Q)
    norms = np.linalg.norm(J, axis=0)
    assert 0.0 < norms[6] < 1e-15 * norms.max()  # the case under test: tiny, not exactly zero
    return J, robot.gravity_torques(Q), robot.limits.tau_min, robot.limits.tau_max


def variants(J: np.ndarray) -> dict[str, np.ndarray]:
    """The real Jacobian, joint 7's column set exactly to 0 and to (0, 1e-17, 0)."""
    zero, tiny = J.copy(), J.copy()
    zero[:, 6] = 0.0
    tiny[:, 6] = [0.0, 1e-17, 0.0]
    return {"real": J, "zero": zero, "tiny": tiny}


def sorted_rows(points: np.ndarray) -> np.ndarray:
    return points[np.lexsort(np.round(points, 6).T[::-1])]


def test_vertices_match_six_columns_and_pycapacity(lwr_case):
    J, tau, lo, hi = lwr_case
    six = residual_force_polytope(J[:, :6], tau[:6], lo[:6], hi[:6]).vertices()
    assert len(six) >= 4
    for name, jac in variants(J).items():
        polytope = residual_force_polytope(jac, tau, lo, hi)
        assert not polytope.is_flat(), name
        for ours in (polytope.vertices(), polytope.vertices(np.zeros(3))):
            assert ours.shape == six.shape, name
            np.testing.assert_allclose(sorted_rows(ours), sorted_rows(six), atol=1e-9)
    # pycapacity: {f : J^T f = t - t_bias, t_min <= t <= t_max}, ours mirrored f -> -f
    reference = -pycapacity_force_polytope(J[:, :6], hi[:6], lo[:6], t_bias=tau[:6]).vertices.T
    reference = reference[ConvexHull(reference).vertices]
    assert reference.shape == six.shape
    np.testing.assert_allclose(sorted_rows(reference), sorted_rows(six), atol=1e-9)


def test_cone_volume_equals_six_columns(lwr_case):
    J, tau, lo, hi = lwr_case
    six = cone_volume(J[:, :6], tau[:6], lo[:6], hi[:6], CONE)
    assert six > 1e6  # [N³]; about 2.5e7 here
    for name, jac in variants(J).items():
        assert cone_volume(jac, tau, lo, hi, CONE) == pytest.approx(six, rel=1e-9), name
        polytope = cone_intersection(residual_force_polytope(jac, tau, lo, hi), CONE)
        assert polytope.volume() == pytest.approx(six, rel=1e-9), name  # Chebyshev-LP path
    batch = np.stack(list(variants(J).values()))  # (3, 3, 7) batched ray path
    np.testing.assert_allclose(cone_volume(batch, np.tile(tau, (3, 1)), lo, hi, CONE), six,
                               rtol=1e-9)


def test_ball_ignores_the_negligible_column(lwr_case):
    J, tau, lo, hi = lwr_case
    expected = np.min(np.minimum(tau - lo, hi - tau)[:6] / np.linalg.norm(J[:, :6], axis=0))
    for name, jac in variants(J).items():
        assert largest_ball(jac, tau, lo, hi).radius_n == pytest.approx(expected, rel=1e-12), name
        assert largest_ball_lp(jac, tau, lo, hi).radius_n == pytest.approx(expected, rel=1e-9)


def test_violated_negligible_column_is_empty(lwr_case):
    J, tau, lo, hi = lwr_case
    beyond = tau.copy()
    beyond[6] = hi[6] + 1.0  # joint 7 over its limit: no force can help it
    for name, jac in variants(J).items():
        assert largest_ball(jac, beyond, lo, hi).radius_n == -np.inf, name
        assert largest_ball_lp(jac, beyond, lo, hi).radius_n == -np.inf, name
        polytope = residual_force_polytope(jac, beyond, lo, hi)
        assert polytope.is_empty() and len(polytope.vertices()) == 0, name
        assert not polytope.contains(np.zeros(3)), name
        assert cone_volume(jac, beyond, lo, hi, CONE) == 0.0, name
        stacked = cone_intersection(polytope, CONE)
        grad = volume_gradient(stacked.A, stacked.b)
        assert grad.volume == 0.0 and not np.any(grad.dV_db) and not np.any(grad.dV_dA)


def stacked_rows(jac: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    polytope = cone_intersection(residual_force_polytope(jac, tau, lo, hi), CONE)
    return np.array(polytope.A), np.array(polytope.b)


def test_volume_gradient_by_finite_differences(lwr_case):
    J, tau, lo, hi = lwr_case
    A, b = stacked_rows(J, tau, lo, hi)  # 14 residual rows (6 and 13 negligible) + 8 cone rows
    point, ok = ray_interior_points(A, b, CONE.axis)
    assert ok
    grad = volume_gradient(A, b)
    assert grad.volume == pytest.approx(cone_volume(J, tau, lo, hi, CONE), rel=1e-9)
    with_point = volume_gradient(A, b, interior_point=point)  # no LP, same answer
    assert with_point.volume == pytest.approx(grad.volume, rel=1e-12)
    np.testing.assert_allclose(with_point.dV_db, grad.dV_db, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(with_point.dV_dA, grad.dV_dA, rtol=1e-9, atol=1e-6)
    negligible = [6, 13]
    assert not np.any(grad.dV_db[negligible]) and not np.any(grad.dV_dA[negligible])
    assert np.count_nonzero(grad.dV_db) >= 4  # some real facets

    def volume(A_: np.ndarray, b_: np.ndarray) -> float:
        return volume_gradient(A_, b_, interior_point=point).volume

    step = 1e-4 * np.abs(b).max()  # [N·m]
    for i in range(len(b)):
        db = np.zeros_like(b)
        db[i] = step
        numeric = (volume(A, b + db) - volume(A, b - db)) / (2 * step)
        assert grad.dV_db[i] == pytest.approx(numeric, rel=1e-5, abs=1e-7 * grad.volume)
    step_a = 1e-6  # [m]
    for i in np.flatnonzero(grad.dV_db)[:6]:
        for j in range(3):
            dA = np.zeros_like(A)
            dA[i, j] = step_a
            numeric = (volume(A + dA, b) - volume(A - dA, b)) / (2 * step_a)
            assert grad.dV_dA[i, j] == pytest.approx(numeric, rel=1e-4, abs=1e-7 * grad.volume)


def test_zero_and_tiny_column_agree(lwr_case):
    J, tau, lo, hi = lwr_case
    results = {}
    for name, jac in variants(J).items():
        A, b = stacked_rows(jac, tau, lo, hi)
        results[name] = (largest_ball(jac, tau, lo, hi), volume_gradient(A, b),
                         residual_force_polytope(jac, tau, lo, hi).volume())
    ball0, grad0, volume0 = results["zero"]
    for name in ("real", "tiny"):
        ball, grad, volume = results[name]
        assert ball.radius_n == pytest.approx(ball0.radius_n, rel=1e-12)
        np.testing.assert_allclose(ball.direction, ball0.direction, atol=1e-12)
        assert volume == pytest.approx(volume0, rel=1e-9)
        assert grad.volume == pytest.approx(grad0.volume, rel=1e-9)
        np.testing.assert_allclose(grad.dV_db, grad0.dV_db, rtol=1e-7, atol=1e-6)
        np.testing.assert_allclose(grad.dV_dA, grad0.dV_dA, rtol=1e-7, atol=1e-4)


def test_interior_point_must_be_strictly_inside(lwr_case):
    J, tau, lo, hi = lwr_case
    A, b = stacked_rows(J, tau, lo, hi)
    with pytest.raises(PolytopeError, match="not strictly inside"):
        volume_gradient(A, b, interior_point=np.zeros(3))  # the cone's apex: on its planes
    with pytest.raises(PolytopeError, match="shape"):
        volume_gradient(A, b, interior_point=np.zeros(2))


@pytest.mark.parametrize("relative", [1e-13, 1e-11, 1e-10, 1e-8])
def test_small_but_used_column_does_not_inflate_the_flat_tolerance(lwr_case, relative):
    """Above ZERO_ROW_RTOL the row is kept; its far plane (b/||a|| ~ 1e12 N) cuts nothing."""
    J, tau, lo, hi = lwr_case
    jac = J.copy()
    jac[:, 6] = [0.0, relative * np.linalg.norm(J, axis=0).max(), 0.0]
    polytope = residual_force_polytope(jac, tau, lo, hi)
    assert not polytope.is_flat()
    six = residual_force_polytope(J[:, :6], tau[:6], lo[:6], hi[:6])
    assert polytope.volume() == pytest.approx(six.volume(), rel=1e-9)
    assert cone_volume(jac, tau, lo, hi, CONE) == pytest.approx(
        cone_volume(J[:, :6], tau[:6], lo[:6], hi[:6], CONE), rel=1e-9)
