"""The smoothing tie-break keeps every objective's improvement over g_A (planners.solve.tie_break):
with ``smoothing`` ε the smoothed plan keeps at least 1 − ε of the unsmoothed plan's gain
over the g_A plan, in the objective evaluated numerically here, and is smoother."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.objective_values import objective_value

from rfp_sim.planners import plan
from rfp_sim.planners.problem import PlanningProblem, ProblemError
from rfp_sim.plan.tracked import PLAN_SMOOTHING

#: (objective, N): g_F at a coarser grid (its volumes are the slow part of the suite).
CASES = [("gA", 6), ("gB", 6), ("gB_sym", 6), ("gC", 6), ("gD", 6), ("gE", 6), ("gF", 4)]


def _roughness(traj) -> float:
    """Σ h ‖a_k‖² [rad²/s³] of the plan's node velocities."""
    h = np.diff(traj.t)[:, None]
    return float(np.sum(h * (np.diff(traj.v, axis=0) / h) ** 2))


@pytest.mark.filterwarnings("error::rfp_sim.errors.RfpSimWarning")  # the third solve converged
@pytest.mark.parametrize(("objective", "intervals"), CASES)
def test_smoothed_plan_keeps_the_improvement_over_ga(lwr, plans, objective, intervals):
    assert 0.0 < PLAN_SMOOTHING <= 0.1
    ga = plans(lwr, "gA", intervals=intervals)
    sharp = plans(lwr, objective, intervals=intervals)
    smooth = plan(lwr, objective, intervals=intervals, smoothing=PLAN_SMOOTHING)
    # the plan's own g_F counts only the node side unless one_sided=True
    values = [objective_value(objective, t, lwr, one_sided=objective != "gF")
              for t in (ga, sharp, smooth)]
    assert smooth.meta.objective_value == pytest.approx(values[2], rel=1e-6)
    sign = -1.0 if objective == "gA" else 1.0  # g_A is minimised, the others maximised
    gain_sharp, gain_smooth = sign * (values[1] - values[0]), sign * (values[2] - values[0])
    assert gain_smooth >= 0.9 * gain_sharp, (gain_smooth / gain_sharp if gain_sharp else 0)
    if objective == "gA":  # nothing to trade: the plan is g_A's
        np.testing.assert_allclose(smooth.q, sharp.q, atol=1e-9)
    else:
        assert _roughness(smooth) < _roughness(sharp)


@pytest.mark.parametrize(("name", "value"), [("smoothing", 1.0), ("smoothing", -0.1),
                                             ("torque_headroom", 1.0),
                                             ("torque_headroom", float("nan"))])
def test_shares_outside_the_unit_interval_are_refused(name, value):
    with pytest.raises(ProblemError, match=rf"{name} must be a fraction in \[0, 1\)"):
        PlanningProblem(**{name: value})
