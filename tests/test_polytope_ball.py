"""Property tests of the residual force polytope and its largest ball (both methods)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.polytope_cases import DIMS, JOINTS, SEEDS, random_case
from hypothesis import given, settings
from hypothesis import strategies as st

from rfp_sim.polytope import (
    METHODS,
    admissible,
    force_polytope,
    largest_ball,
    largest_ball_lp,
    residual_force_polytope,
)


@settings(max_examples=400, deadline=None)
@given(m=DIMS, n=JOINTS, seed=SEEDS, method=st.sampled_from(METHODS),
       inside=st.sampled_from([0.9, 1.3]))
def test_closed_form_radius_equals_lp(m, n, seed, method, inside):
    J, tau, lo, hi = random_case(m, n, seed, inside)
    closed = largest_ball(J, tau, lo, hi, method)
    reference = largest_ball_lp(J, tau, lo, hi, method)
    assert closed.radius_n == pytest.approx(reference.radius_n, rel=1e-9, abs=1e-9)
    if inside < 1.0:
        assert closed.radius_n > 0.0


@settings(max_examples=200, deadline=None)
@given(m=DIMS, n=JOINTS, seed=SEEDS, method=st.sampled_from(METHODS))
def test_worst_direction_lies_on_boundary(m, n, seed, method):
    J, tau, lo, hi = random_case(m, n, seed)
    ball = largest_ball(J, tau, lo, hi, method)
    polytope = residual_force_polytope(J, tau, lo, hi, method)
    assert np.linalg.norm(ball.direction) == pytest.approx(1.0)
    scale = 1e-9 * ball.radius_n
    assert polytope.contains(ball.radius_n * ball.direction, tol=scale)
    assert not polytope.contains((ball.radius_n + 1e-6 * ball.radius_n) * ball.direction, tol=0.0)
    if method == "exact":  # the exact boundary is where a joint saturates
        assert admissible(J, tau, lo, hi, ball.radius_n * ball.direction, tol=1e-7)
        assert not admissible(J, tau, lo, hi, 1.001 * ball.radius_n * ball.direction, tol=0.0)


@settings(max_examples=200, deadline=None)
@given(m=DIMS, n=JOINTS, seed=SEEDS)
def test_exact_inside_pinv(m, n, seed):
    J, tau, lo, hi = random_case(m, n, seed)
    exact = residual_force_polytope(J, tau, lo, hi, "exact").vertices()
    pinv = residual_force_polytope(J, tau, lo, hi, "pinv")
    assert len(exact) >= m + 1
    assert np.all(pinv.contains(exact, tol=1e-7))


@settings(max_examples=200, deadline=None)
@given(m=DIMS, n=JOINTS, seed=SEEDS, method=st.sampled_from(METHODS))
def test_residual_ball_inside_force_polytope(m, n, seed, method):
    """Symmetric limits, τ inside: the residual ball lies in the force polytope P(q).

    (The sets themselves are not nested: with docs/design.md §3's box [τ_min − τ, τ_max − τ] the
    residual polytope is the force polytope's box shifted by τ, see the test below.)
    """
    J, _, _, hi = random_case(m, n, seed)
    lo = -hi
    tau = hi * np.random.default_rng(seed + 1).uniform(-1.0, 1.0, n)
    residual = largest_ball(J, tau, lo, hi, method)
    force = force_polytope(J, lo, hi, method)
    assert 0.0 <= residual.radius_n <= largest_ball(J, None, lo, hi, method).radius_n * (1 + 1e-12)
    directions = np.random.default_rng(seed + 2).normal(size=(64, m))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    assert np.all(force.contains(residual.radius_n * directions, tol=1e-9 * residual.radius_n))
    # the symmetric "reduced" polytope |J_iᵀ f| <= τ_lim,i − |τ_i| lies in both exact sets
    reduced = residual_force_polytope(J, np.zeros(n), -(hi - np.abs(tau)), hi - np.abs(tau))
    points = reduced.vertices()
    assert np.all(force_polytope(J, lo, hi).contains(points, tol=1e-7))
    assert np.all(residual_force_polytope(J, tau, lo, hi).contains(points, tol=1e-7))


def test_exact_residual_is_a_shifted_box_not_a_subset():
    J = np.eye(2)
    lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    residual = residual_force_polytope(J, np.array([0.5, 0.0]), lo, hi)
    # f = (1.5, 0) needs τ − Jᵀf = (−1, 0): admissible at τ, outside P(q) = [−1, 1]²
    assert residual.contains(np.array([1.5, 0.0]))
    assert not force_polytope(J, lo, hi).contains(np.array([1.5, 0.0]))


@settings(max_examples=150, deadline=None)
@given(m=DIMS, seed=SEEDS, inside=st.sampled_from([0.9, 1.3]))
def test_methods_coincide_when_square(m, seed, inside):
    J, tau, lo, hi = random_case(m, m, seed, inside)
    exact = largest_ball(J, tau, lo, hi, "exact")
    pinv = largest_ball(J, tau, lo, hi, "pinv")
    assert pinv.radius_n == pytest.approx(exact.radius_n, rel=1e-9, abs=1e-9)
    if inside < 1.0:
        v_exact = residual_force_polytope(J, tau, lo, hi, "exact").vertices()
        pinv_polytope = residual_force_polytope(J, tau, lo, hi, "pinv")
        assert np.all(pinv_polytope.contains(v_exact, tol=1e-7))
        assert pinv_polytope.volume() == pytest.approx(
            residual_force_polytope(J, tau, lo, hi, "exact").volume(), rel=1e-9)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("m", [2, 3])
def test_batched_equals_single(method, m):
    cases = [random_case(m, 7, seed) for seed in range(25)]
    J = np.stack([c[0] for c in cases])  # (M, m, n)
    tau = np.stack([c[1] for c in cases])  # (M, n)
    lo, hi = cases[0][2], cases[0][3]
    batch = largest_ball(J, tau, lo, hi, method)
    assert batch.radius_n.shape == (25,) and batch.direction.shape == (25, m)
    for k in range(25):
        single = largest_ball(J[k], tau[k], lo, hi, method)
        assert batch.radius_n[k] == pytest.approx(single.radius_n, rel=1e-12)
        np.testing.assert_allclose(batch.direction[k], single.direction, atol=1e-12)
    forces = batch.radius_n[:, None] * batch.direction * 0.999
    expected = [admissible(J[k], tau[k], lo, hi, forces[k]) for k in range(25)]
    np.testing.assert_array_equal(admissible(J, tau, lo, hi, forces), expected)


def test_exact_radius_is_the_design_formula():
    J = np.array([[1.0, 0.0, 2.0], [0.0, 3.0, 0.0]])  # columns of norm 1, 3, 2
    lo, hi = np.array([-10.0, -10.0, -10.0]), np.array([10.0, 20.0, 4.0])
    tau = np.array([2.0, 5.0, 0.0])
    # min over i of min(tau - lo, hi - tau) / |J_i| = min(8/1, 15/3, 4/2) = 2 (joint 3, upper)
    ball = largest_ball(J, tau, lo, hi, "exact")
    assert ball.radius_n == pytest.approx(2.0)
    np.testing.assert_allclose(ball.direction, [-1.0, 0.0])  # -J_3/|J_3|


@settings(max_examples=150, deadline=None)
@given(m=DIMS, n=JOINTS, seed=SEEDS, inside=st.sampled_from([0.9, 1.3]))
def test_minors_formula_equals_spectral_zonotope(m, n, seed, inside):
    """The inverse-free pinv ball equals hyperplane shifting on the explicit J^{+T} zonotope."""
    from rfp_sim.polytope import frame_ball, pinv_frame

    J, tau, tau_min, tau_max = random_case(m, n, seed, inside)
    ball = largest_ball(J, tau, tau_min, tau_max, "pinv")
    radius, direction = frame_ball(pinv_frame(J, tau, tau_min, tau_max))
    assert ball.radius_n == pytest.approx(float(radius), rel=1e-9, abs=1e-9)
    # the worst row is unique for generic data, so the directions agree too
    np.testing.assert_allclose(ball.direction, direction, atol=1e-6)


def test_near_singular_points_take_the_spectral_path(lwr):
    """A rank-deficient J in a batch: flat zonotope, radius <= 0, the other points unchanged."""
    rng = np.random.default_rng(3)
    J = rng.uniform(-0.8, 0.8, size=(3, 3, 7))
    J[1, 2] = 0.5 * J[1, 0] - 2.0 * J[1, 1]  # rank 2
    lim = lwr.limits.tau_max  # (7,) [N m]
    np.testing.assert_array_equal(lwr.limits.tau_min, -lim)  # the LWR's limits are symmetric
    tau = 0.3 * lim * rng.uniform(-1, 1, size=(3, 7))
    batch = largest_ball(J, tau, -lim, lim, "pinv").radius_n
    assert batch[1] <= 1e-9
    for k in (0, 2):
        lp = largest_ball_lp(J[k], tau[k], -lim, lim, "pinv").radius_n
        assert batch[k] == pytest.approx(lp, rel=1e-9)
