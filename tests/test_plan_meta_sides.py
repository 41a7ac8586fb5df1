"""A plan's ``meta.one_sided`` says whether its transcription bounds the motion's torque on both
sides of every node, for every objective (g_A included), and ``objective_both_sides`` whether
g_E / g_F count both sides — read off the transcription's rows, not from the same rule."""

from __future__ import annotations

import pytest

from rfp_sim.planners.api import planning_problem
from rfp_sim.planners.objectives.build import build_objective
from rfp_sim.planners.transcription import transcribe


def _row_names(lwr, objective: str, **options) -> tuple[dict, set[str]]:
    robot, problem = planning_problem(lwr, objective, intervals=3, **options)
    nlp, var = transcribe(problem, robot)
    if objective == "gE":
        build_objective(nlp, var)  # adds the ball rows
    return problem.to_meta(), {name for name, *_ in nlp.rows}


@pytest.mark.parametrize(("objective", "options"), [
    ("gA", {}), ("gA", {"integrator": "euler"}), ("gA", {"one_sided": False}),
    ("gB", {}), ("gE", {}), ("gE", {"one_sided": False}), ("gE", {"integrator": "euler"}),
])
def test_one_sided_is_what_the_transcription_bounds(lwr, objective, options):
    meta, names = _row_names(lwr, objective, **options)
    bounded = any(name.startswith("tau_before_") for name in names)
    assert meta["one_sided"] is bounded
    if objective == "gE":
        assert meta["objective_both_sides"] is any(n.endswith("_1") and n.startswith("ball_")
                                                   for n in names)
    else:
        assert meta["objective_both_sides"] is None


def test_gf_counts_both_sides_only_when_asked(lwr):
    for option, counted in ((None, False), (True, True), (False, False)):
        _, problem = planning_problem(lwr, "gF", intervals=3, one_sided=option)
        meta = problem.to_meta()
        assert meta["objective_both_sides"] is counted
        assert meta["one_sided"] is (option is not False)  # trapezoidal: bounded unless off
