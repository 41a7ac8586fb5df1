"""residual_margins (both balls, admissibility and both directional margins of a batch, each
method's rows built once) against independent HiGHS LPs: the largest-ball LPs of
``largest_ball_lp`` (pinv: qhull of the mapped box vertices) and the ray LPs of
test_polytope_directional, state by state; admissibility from τ − Jᵀf directly."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.polytope_cases import SEEDS, random_case
from hypothesis import given, settings
from test_polytope_directional import lp_exit

from rfp_sim.polytope import METHODS, largest_ball_lp
from rfp_sim.polytope.residual_margins import residual_margins


def _batch(seed: int, states: int = 6):
    """States of one arm's limits: random J and τ, one with J Jᵀ near-singular (two parallel
    task rows: the spectral path), forces of random size and direction, two of them zero."""
    _, _, lo, hi = random_case(3, 7, seed)
    rng = np.random.default_rng(seed)
    cases = [random_case(3, 7, seed + 1 + i) for i in range(states)]
    J = np.stack([c[0] for c in cases])  # (S, 3, 7)
    J[1, 2] = 2.0 * J[1, 1]  # rank 2
    mid, half = 0.5 * (hi + lo), 0.5 * (hi - lo)
    tau = mid + 0.9 * half * rng.uniform(-1.0, 1.0, (states, 7))  # (S, 7) inside the box
    force = rng.normal(size=(states, 3)) * rng.uniform(1.0, 300.0, (states, 1))  # [N]
    force[[2, 4]] = 0.0
    return J, tau, lo, hi, force


@settings(max_examples=25, deadline=None)
@given(seed=SEEDS)
def test_residual_margins_equal_lps_state_by_state(seed):
    J, tau, lo, hi, force = _batch(seed)
    found = residual_margins(J, tau, lo, hi, force)
    radii = {"exact": found.balls.exact.radius_n, "pinv": found.balls.pinv.radius_n}
    along = {"exact": found.along_exact_n, "pinv": found.along_pinv_n}
    for k in range(len(J)):
        for method in METHODS:
            if method == "pinv" and k == 1:
                continue  # a flat zonotope: the hull LP reference has no full-rank hull
            # closed form against an LP: agreement to the LP's tolerance, 1e-7 relative
            assert radii[method][k] == pytest.approx(
                largest_ball_lp(J[k], tau[k], lo, hi, method).radius_n, rel=1e-7, abs=1e-7)
        need = tau[k] - J[k].T @ force[k]  # the joint torques left to balance f [N·m]
        assert bool(found.balls.admissible[k]) == bool(np.all(need >= lo - 1e-9)
                                                       and np.all(need <= hi + 1e-9))
        if not force[k].any():
            assert np.isnan(along["exact"][k]) and np.isnan(along["pinv"][k])
            continue
        u = force[k] / np.linalg.norm(force[k])
        for method in METHODS:
            assert along[method][k] == pytest.approx(lp_exit(J[k], tau[k], lo, hi, u, method),
                                                     rel=1e-8, abs=1e-8)


def test_without_directional_margins_they_are_nan():
    J, tau, lo, hi, force = _batch(7)
    found = residual_margins(J, tau, lo, hi, force, directional=False)
    assert np.isnan(found.along_exact_n).all() and np.isnan(found.along_pinv_n).all()
