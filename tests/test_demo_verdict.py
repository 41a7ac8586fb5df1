"""The demo's headline is true of the runs it prints, and its separating range holds in the
simulator: the bisection's ends are confirmed by extra simulations just inside and outside.

The checks are plain scans of the logs (any saturated step, the largest EE error), not the
verdict code.
"""

from __future__ import annotations

import numpy as np
import pytest

from rfp_sim.controllers import default_controller
from rfp_sim.cli.demo_verdict import headline, separating_range, simulated_onset
from rfp_sim.disturbance.profiles import Impulse, resolve_direction
from rfp_sim.plan.tracked import PLAN_INTEGRATOR, PLAN_SMOOTHING
from rfp_sim.prediction import ONSET_RTOL, OnsetPrediction
from rfp_sim.prediction.validity import unassessed
from rfp_sim.reproduce.claims import DEMO_PUSH_VECTOR
from rfp_sim.sim import SimConfig, simulate
from rfp_sim.sim.verdict import judge

U = resolve_direction(DEMO_PUSH_VECTOR)
IMPULSE = Impulse()


@pytest.fixture(scope="module")
def demo(lwr, plans):
    """The demo's plans and their simulated onsets along its default push."""
    trajs = {obj: plans(lwr, obj, integrator=PLAN_INTEGRATOR, smoothing=PLAN_SMOOTHING)
             for obj in ("gA", "gE")}
    onsets = {name: simulated_onset(lwr, traj, U, IMPULSE.center_s, IMPULSE.width_s2)
              for name, traj in trajs.items()}
    return trajs, onsets


def _run(lwr, traj, peak_n):
    return simulate(lwr, traj, default_controller(lwr), Impulse(DEMO_PUSH_VECTOR, peak_n),
                    SimConfig())


def test_the_range_holds_just_inside_and_fails_just_outside(lwr, demo):
    trajs, onsets = demo
    for onset in onsets.values():
        assert onset.found and onset.high_n - onset.low_n <= ONSET_RTOL * onset.low_n
    span = separating_range(onsets)
    assert span is not None
    lo, hi = span
    # just inside: at both ends gA saturates and gE does not
    for peak in (lo, hi):
        assert _run(lwr, trajs["gA"], peak).saturated.any(), peak
        assert not _run(lwr, trajs["gE"], peak).saturated.any(), peak
    # just outside: below the range gA holds, above it gE saturates (1 % beyond the bracket)
    assert not _run(lwr, trajs["gA"], 0.99 * onsets["gA"].low_n).saturated.any()
    assert _run(lwr, trajs["gE"], 1.01 * onsets["gE"].high_n).saturated.any()


@pytest.mark.parametrize("peak", [315.0, 350.0, 560.0])
def test_the_headline_says_what_the_runs_did(lwr, demo, peak):
    trajs, onsets = demo
    logs = {name: _run(lwr, traj, peak) for name, traj in trajs.items()}
    verdicts = {name: judge(log, lwr.limits.q_min, lwr.limits.q_max)
                for name, log in logs.items()}
    predictions = {name: OnsetPrediction("static", U, value, 0.5, 4, unassessed("test"))
                   for name, value in (("gA", 300.0), ("gE", 600.0))}
    text = headline(peak, U, verdicts, predictions, onsets)
    for name, log in logs.items():
        line = next(x for x in text.splitlines() if x.strip().startswith(f"{name}:"))
        saturated = bool(log.saturated.any())
        over = bool(np.max(log.err_ee_m) > 0.05)
        if not saturated and not over and log.steps_completed == log.steps_planned:
            assert "resisted" in line
        else:
            assert "resisted" not in line
        assert ("thrown off its path" in line) == (over or log.thrown_off)
        assert "diverged" not in line
    lo, hi = separating_range(onsets)
    assert ("is inside that range" in text) == (lo <= peak <= hi)
