"""residual_margins (both balls, admissibility and both directional margins of a batch, each
method's rows built once) against independent HiGHS LPs: the largest-ball LPs of
``largest_ball_lp`` (pinv: qhull of the mapped box vertices) and the ray LPs of
test_polytope_directional, state by state; admissibility from τ − Jᵀf directly."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.polytope_cases import SEEDS, state_batch
from hypothesis import given, settings
from test_polytope_directional import lp_exit

from rfp_sim.polytope import METHODS, largest_ball_lp
from rfp_sim.polytope.residual_margins import residual_margins


def _batch(seed: int):
    """Six states of one arm's limits, state 1's J Jᵀ near-singular, forces zero at 2 and 4."""
    return state_batch(seed, 6, zero_forces=(2, 4))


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
