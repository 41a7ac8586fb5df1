"""One state through ``residual_balls`` (the environment's per-step margins) equals the batch.

The single-state call validates once and shares nothing with a batch but the closed forms, so
it must give, state by state, the radii of ``largest_ball`` on a batch of states and the flags
of ``admissible`` — also for near-singular J (the pinv code's spectral fallback) and for τ
beyond its limits (negative margins).
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers.polytope_cases import DIMS, JOINTS, SEEDS, random_case
from hypothesis import given, settings
from hypothesis import strategies as st

from rfp_sim.polytope import admissible, largest_ball, residual_balls
from rfp_sim.polytope.pinv_ball import minors_ball


def _states(m: int, n: int, seed: int, near_singular: bool, inside: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Four states sharing the limits: J (4, m, n), τ (4, n), limits (n,), forces (4, m)."""
    cases = [random_case(m, n, seed + k, inside) for k in range(4)]
    J = np.stack([c[0] for c in cases])
    tau = np.stack([c[1] for c in cases])
    lo, hi = cases[0][2], cases[0][3]
    tau = np.clip(tau, 1.3 * lo, 1.3 * hi)  # same limits for all: keep τ near them
    if near_singular:  # last task row almost a copy of the first: det(J Jᵀ) ≈ 0
        rng = np.random.default_rng(seed)
        J[0, -1] = J[0, 0] + 1e-7 * rng.standard_normal(n)
    forces = np.random.default_rng(seed + 7).uniform(-40.0, 40.0, (4, m))
    return J, tau, lo, hi, forces


@settings(max_examples=60, deadline=None)
@given(m=DIMS, n=JOINTS, seed=st.integers(0, 2**31), near_singular=st.booleans(),
       inside=st.sampled_from([0.9, 1.3]))
def test_single_state_equals_batch(m, n, seed, near_singular, inside):
    J, tau, lo, hi, forces = _states(m, n, seed, near_singular, inside)
    if near_singular:  # the case does reach the spectral fallback
        assert not minors_ball(J[:1], tau[:1], lo, hi).ok[0]
    batch = {method: largest_ball(J, tau, lo, hi, method).radius_n for method in ("exact", "pinv")}
    inside_batch = admissible(J, tau, lo, hi, forces)
    for k in range(len(J)):
        single = residual_balls(J[k], tau[k], lo, hi, forces[k])
        assert single.exact.radius_n == pytest.approx(batch["exact"][k], rel=1e-12, abs=1e-12)
        assert single.pinv.radius_n == pytest.approx(batch["pinv"][k], rel=1e-9, abs=1e-9)
        assert single.admissible == inside_batch[k]
        # and each equals its own public single-point call
        for method, ball in (("exact", single.exact), ("pinv", single.pinv)):
            alone = largest_ball(J[k], tau[k], lo, hi, method)
            assert ball.radius_n == alone.radius_n
            np.testing.assert_array_equal(ball.direction, alone.direction)
    beyond = np.any((tau < lo) | (tau > hi), axis=1)
    assert np.all(batch["exact"][beyond] < 0.0)  # τ outside its box: negative exact margin


@settings(max_examples=30, deadline=None)
@given(m=DIMS, n=JOINTS, seed=SEEDS)
def test_batch_of_residual_balls_matches_separate_calls(m, n, seed):
    J, tau, lo, hi, forces = _states(m, n, seed % 2**31, False, 1.3)
    balls = residual_balls(J, tau, lo, hi, forces)
    for method, ball in (("exact", balls.exact), ("pinv", balls.pinv)):
        alone = largest_ball(J, tau, lo, hi, method)
        np.testing.assert_array_equal(ball.radius_n, alone.radius_n)
        np.testing.assert_array_equal(ball.direction, alone.direction)
    np.testing.assert_array_equal(balls.admissible, admissible(J, tau, lo, hi, forces))
