"""directional_margin against an independent HiGHS LP: max s s.t. s·u lies in the set."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.polytope_cases import DIMS, JOINTS, SEEDS, random_case
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope import METHODS, directional_margin, largest_ball


def lp_exit(J, tau, lo, hi, u, method) -> float:
    """max s along unit u by HiGHS; exact: lo <= tau − Jᵀ(s u) <= hi; pinv: s u = c + G λ,
    |λ| <= 1 with c, G from np.linalg.pinv (no facet rows). -inf when infeasible."""
    if method == "exact":
        a = J.T @ u  # (n,)
        result = linprog([-1.0], A_ub=np.concatenate([a, -a])[:, None],
                         b_ub=np.concatenate([tau - lo, hi - tau]), bounds=[(None, None)],
                         method="highs")
    else:
        pinv_t = np.linalg.pinv(J).T  # (m, n)
        centre = pinv_t @ (tau - 0.5 * (hi + lo))
        gens = pinv_t * (0.5 * (hi - lo))  # (m, n), one generator per column
        n = J.shape[1]
        result = linprog(np.r_[-1.0, np.zeros(n)], A_eq=np.hstack([u[:, None], -gens]),
                         b_eq=centre, bounds=[(None, None)] + [(-1.0, 1.0)] * n,
                         method="highs")
    if result.status == 2:
        return -np.inf
    assert result.status == 0, result.message
    return float(result.x[0])


@settings(max_examples=150, deadline=None)
@given(m=DIMS, n=JOINTS, seed=SEEDS, method=st.sampled_from(METHODS))
def test_exit_distance_equals_lp(m, n, seed, method):
    J, tau, lo, hi = random_case(m, n, seed)
    u = np.random.default_rng(seed + 1).normal(size=m)
    u /= np.linalg.norm(u)
    value = directional_margin(J, tau, lo, hi, 3.0 * u, method)  # any length: same direction
    assert value == pytest.approx(lp_exit(J, tau, lo, hi, u, method), rel=1e-8, abs=1e-8)
    ball = largest_ball(J, tau, lo, hi, method)  # the ball is the worst direction
    assert value >= ball.radius_n * (1.0 - 1e-9)
    assert directional_margin(J, tau, lo, hi, ball.direction, method) == pytest.approx(
        ball.radius_n, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(m=DIMS, n=JOINTS, seed=SEEDS, method=st.sampled_from(METHODS))
def test_origin_outside_gives_non_positive(m, n, seed, method):
    J, tau, lo, hi = random_case(m, n, seed, inside=1.3)
    u = np.random.default_rng(seed + 1).normal(size=(m,))
    value = directional_margin(J, tau, lo, hi, u, method)
    # the origin is inside iff the segment [0, ε]·u is admissible for the LP along +u and −u
    inside = lp_exit(J, tau, lo, hi, u / np.linalg.norm(u), method) >= 0.0 and \
        lp_exit(J, tau, lo, hi, -u / np.linalg.norm(u), method) >= 0.0
    assert (value > 0.0) == inside


def test_batched_equals_single_and_zero_direction_is_refused():
    cases = [random_case(3, 7, seed) for seed in range(5)]
    J = np.stack([c[0] for c in cases])  # (5, 3, 7)
    tau = np.stack([c[1] for c in cases])
    lo, hi = -100.0 * np.ones(7), 100.0 * np.ones(7)
    u = np.random.default_rng(0).normal(size=(5, 3))
    for method in METHODS:
        batched = directional_margin(J, tau, lo, hi, u, method)
        single = [directional_margin(J[k], tau[k], lo, hi, u[k], method) for k in range(5)]
        np.testing.assert_allclose(batched, single, rtol=1e-12)
    with pytest.raises(PolytopeError, match="direction must be nonzero"):
        directional_margin(J, tau, lo, hi, np.zeros((5, 3)))
    assert directional_margin(np.zeros((3, 2)), None, -np.ones(2), np.ones(2),
                              np.ones(3)) == np.inf  # nothing constrains: unbounded


def test_flat_pinv_zonotope_takes_the_spectral_rows():
    rng = np.random.default_rng(3)
    J = rng.uniform(-0.8, 0.8, size=(3, 7))
    J[2] = 0.5 * J[0] - J[1]  # rank 2: the pinv zonotope is a flat polygon
    tau, lo, hi = rng.uniform(-10.0, 10.0, 7), -50.0 * np.ones(7), 50.0 * np.ones(7)
    in_plane = J @ rng.normal(size=7)  # a direction inside the zonotope's span
    for u in (rng.normal(size=3), in_plane):
        u = u / np.linalg.norm(u)
        assert directional_margin(J, tau, lo, hi, u, "pinv") == pytest.approx(
            lp_exit(J, tau, lo, hi, u, "pinv"), rel=1e-6, abs=1e-6)


def test_a_force_whose_squares_underflow_keeps_its_direction():
    """The far tail of a Gaussian impulse (350 N · exp(−378) ≈ 1e-162 N, whose squares
    underflow to 0) is a nonzero force: its margin is the LP's along its direction."""
    J, tau, lo, hi = random_case(3, 7, 3)
    u = np.array([0.6, -0.8, 0.0])
    for method in METHODS:
        tiny = directional_margin(J, tau, lo, hi, 1e-162 * u, method)
        assert tiny == pytest.approx(lp_exit(J, tau, lo, hi, u, method), rel=1e-8, abs=1e-8)
