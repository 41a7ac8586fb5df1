"""The compiled margins (rfp_sim/polytope/_margins.c) against independent HiGHS LPs and
against the NumPy routines they repeat.

States of one arm's limits: random J and τ (some τ beyond a limit: negative margins), a
column of J exactly zero and one negligible (a joint axis through the EE point), one J Jᵀ
near-singular (left to NumPy), and zero forces. Against the LPs (largest_ball_lp and the ray
LPs of test_polytope_directional) the values agree to the LP's tolerance, 1e-7 relative;
(except at the negligible column, which the routines count as a zero row, an LP not); against
the NumPy routines to 1e-10 of the value's scale: the same formulas with sums in
another order, whose rounding a directional exit divides by u_p · û (small near a grazing
facet), so agreement is not to the last bit.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers.polytope_cases import SEEDS, state_batch
from hypothesis import given, settings
from test_polytope_directional import lp_exit

from rfp_sim.polytope import compiled_margins as cm
from rfp_sim.polytope import largest_ball_lp
from rfp_sim.polytope.residual_margins import residual_margins

pytestmark = pytest.mark.skipif(not cm.compiled(), reason="the compiled margins are not built")


def _states(seed: int):
    """Eight states with the degenerate cases of the module docstring, forces zero at 4, 5."""
    return state_batch(seed, 8, zero_forces=(4, 5), degenerate=True)


@settings(max_examples=30, deadline=None)
@given(seed=SEEDS)
def test_compiled_margins_equal_lps_and_numpy(seed):
    J, tau, lo, hi, force = _states(seed)
    found = cm.state_margin_arrays(J, tau, lo, hi, force)
    reference = residual_margins(J, tau, lo, hi, force)
    numpy_values = [reference.balls.exact.radius_n, reference.balls.pinv.radius_n,
                    reference.along_exact_n, reference.along_pinv_n]
    ours = [found.margin_exact_n, found.margin_pinv_n, found.directional_margin_exact_n,
            found.directional_margin_pinv_n]
    for x, y in zip(ours, numpy_values, strict=True):
        finite = np.isfinite(y)
        np.testing.assert_array_equal(np.isnan(x), np.isnan(y))
        np.testing.assert_array_equal(x[~finite & ~np.isnan(y)], y[~finite & ~np.isnan(y)])
        np.testing.assert_allclose(x[finite], y[finite], rtol=1e-10,
                                   atol=1e-10 * float(np.max(np.abs(y[finite]), initial=1.0)))
    np.testing.assert_array_equal(found.inside_exact, reference.balls.admissible)
    for k in range(len(J)):
        if k == 3:
            continue  # a negligible column counts as a zero row (the routines' rule), which
            # an LP over the tiny coefficients does not know: the NumPy comparison covers it
        for method, radius in (("exact", found.margin_exact_n), ("pinv", found.margin_pinv_n)):
            if method == "pinv" and k == 1:
                continue  # a flat zonotope: the hull LP reference has no full-rank hull
            assert radius[k] == pytest.approx(
                largest_ball_lp(J[k], tau[k], lo, hi, method).radius_n, rel=1e-7, abs=1e-7)
        if force[k].any():
            u = force[k] / np.linalg.norm(force[k])
            for method, along, radius in (
                    ("exact", found.directional_margin_exact_n, found.margin_exact_n),
                    ("pinv", found.directional_margin_pinv_n, found.margin_pinv_n)):
                if radius[k] < 0.0:  # the origin is outside: no segment along u is
                    assert along[k] <= 0.0  # admissible (the LP's max s means another thing)
                    continue
                assert along[k] == pytest.approx(lp_exit(J[k], tau[k], lo, hi, u, method),
                                                 rel=1e-7, abs=1e-7)


def test_switched_off_it_is_the_numpy_routines(monkeypatch):
    J, tau, lo, hi, force = _states(11)
    monkeypatch.setenv("RFP_SIM_KERNEL", "0")
    assert not cm.compiled()
    found = cm.state_margin_arrays(J, tau, lo, hi, force, directional=False)
    reference = residual_margins(J, tau, lo, hi, force, directional=False)
    np.testing.assert_array_equal(found.margin_pinv_n, reference.balls.pinv.radius_n)
    assert np.isnan(found.directional_margin_exact_n).all()


def test_one_state_at_a_time_equals_the_single_state_closed_forms():
    """OneStateMargins (an observation's margins) against StateBalls, state by state, to 1e-10
    of the value (sums in another order); a state off the generic path gives None."""
    from rfp_sim.polytope.state_balls import StateBalls

    J, tau, lo, hi, force = _states(5)
    one, balls = cm.OneStateMargins(lo, hi), StateBalls(lo, hi, 3)
    for k in range(len(J)):
        found = one(J[k], tau[k], force[k])
        if k == 1:  # J Jᵀ singular
            assert found is None
            continue
        assert found is not None
        expected = balls(J[k], tau[k], force[k])
        assert found[:2] == pytest.approx(expected[:2], rel=1e-10, abs=1e-10)
        assert found[2] == expected.admissible
