"""The single-state balls of :class:`rfp_sim.polytope.state_balls.StateBalls` against LPs and
the batched closed forms, on generic states and on each case that leaves the fast path."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.polytope_cases import DIMS, JOINTS, SEEDS, random_case
from hypothesis import given, settings
from hypothesis import strategies as st

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope import admissible, largest_ball_lp, residual_balls
from rfp_sim.polytope.state_balls import StateBalls


def _variant(J: np.ndarray, kind: str, rng: np.random.Generator) -> np.ndarray:
    """J with a zero column, a negligible one (a joint axis through the EE point), or two
    parallel columns."""
    J = J.copy()
    if kind == "zero column":
        J[:, -1] = 0.0
    elif kind == "negligible column":
        J[:, -1] = 1e-17 * rng.normal(size=J.shape[0])
    elif kind == "parallel columns":
        J[:, 1] = 2.0 * J[:, 0]
    return J


@settings(max_examples=300, deadline=None)
@given(m=DIMS, n=JOINTS, seed=SEEDS, inside=st.sampled_from([0.9, 1.3]),
       kind=st.sampled_from(["generic", "zero column", "negligible column",
                             "parallel columns"]))
def test_state_balls_equal_the_batched_closed_forms(m, n, seed, inside, kind):
    J, tau, lo, hi = random_case(m, n, seed, inside)
    rng = np.random.default_rng(seed)
    J = _variant(J, kind, rng)
    force = rng.normal(size=m) * rng.uniform(1.0, 100.0)
    got = StateBalls(lo, hi, m)(J, tau, force)
    batched = residual_balls(J, tau, lo, hi, force)
    for value, reference in ((got.radius_exact_n, batched.exact.radius_n),
                             (got.radius_pinv_n, batched.pinv.radius_n)):
        if np.isfinite(reference):
            assert value == pytest.approx(reference, rel=1e-12, abs=1e-12)
        else:
            assert value == reference
    assert got.admissible == admissible(J, tau, lo, hi, force)


@settings(max_examples=60, deadline=None)
@given(m=DIMS, n=JOINTS, seed=SEEDS, inside=st.sampled_from([0.9, 1.3]))
def test_state_balls_equal_the_lps(m, n, seed, inside):
    """The exact radius against an LP over the 2n limit rows; the pinv one against the
    paper's pipeline (np.linalg.pinv, the qhull hull of the mapped box, an LP)."""
    J, tau, lo, hi = random_case(m, n, seed, inside)
    got = StateBalls(lo, hi, m)(J, tau, np.zeros(m))
    for value, method in ((got.radius_exact_n, "exact"), (got.radius_pinv_n, "pinv")):
        reference = largest_ball_lp(J, tau, lo, hi, method).radius_n
        assert value == pytest.approx(reference, rel=1e-9, abs=1e-9)


def test_state_balls_keep_the_batched_errors_and_limits_checks():
    J, tau, lo, hi = random_case(3, 7, 0)
    balls = StateBalls(lo, hi, 3)
    with pytest.raises(PolytopeError, match="NaN or inf"):
        balls(J, np.where(np.arange(7) == 2, np.nan, tau), np.zeros(3))
    with pytest.raises(PolytopeError, match="force must have shape"):
        balls(J, tau, np.zeros(2))
    with pytest.raises(PolytopeError, match="tau_min > tau_max"):
        StateBalls(hi, lo, 3)
    with pytest.raises(PolytopeError, match="m = 2 or 3"):
        StateBalls(lo, hi, 4)


@pytest.mark.parametrize("kind", ["generic", "zero column", "negligible column"])
def test_usual_states_take_the_fast_path(kind, monkeypatch):
    """The comparisons above test the single-state closed forms, not only the fallback:
    states like the arm's (a joint axis through the EE point) never reach it."""
    def batched(*_):
        raise AssertionError("fell back to residual_balls")

    monkeypatch.setattr(StateBalls, "_batched", batched)
    for seed in range(20):
        J, tau, lo, hi = random_case(3, 7, seed)
        J = _variant(J, kind, np.random.default_rng(seed))
        StateBalls(lo, hi, 3)(J, tau, np.ones(3))
