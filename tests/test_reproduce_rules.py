"""The report's verdict rules on hand-made inputs, at and around every threshold."""

from __future__ import annotations

import numpy as np
import pytest

from rfp_sim.errors import RfpSimError
from rfp_sim.reproduce.demo_check import PEAK_N, DemoPushRun, separates
from rfp_sim.reproduce.improvement import Improvement, matches_paper, positive
from rfp_sim.reproduce.impulse import less_torque
from rfp_sim.reproduce.model_dependence import inertials_outcome
from rfp_sim.reproduce.rules import (
    all_rule,
    count_rule,
    majority_rule,
    pair_rule,
    threshold_rule,
    within_factor,
)
from rfp_sim.reproduce.solve_timing import Sample, Spread, spread
from rfp_sim.reproduce.solver_runs import Run
from rfp_sim.reproduce.solvers import ip_faster_case, orders_outcome, rises
from rfp_sim.reproduce.timings import cost_outcome, share_outcome


@pytest.mark.parametrize("k, n, outcome", [
    (5, 5, "holds"), (4, 5, "holds"), (3, 5, "partly"), (2, 5, "partly"), (1, 5, "fails"),
    (0, 5, "fails"),
    (8, 10, "holds"), (7, 10, "partly"), (3, 10, "partly"), (2, 10, "fails"),
    (2, 2, "holds"), (1, 2, "partly"), (0, 2, "fails"),
    (4, 4, "holds"), (3, 4, "partly"), (1, 4, "partly"), (0, 4, "fails"),
    (1, 1, "holds"), (0, 1, "fails"), (0, 0, "not run"),
])
def test_count_rule(k, n, outcome):
    assert count_rule(k, n) == outcome


@pytest.mark.parametrize("k, n, outcome", [
    (6, 6, "holds"), (5, 6, "partly"), (4, 6, "partly"), (3, 6, "fails"), (0, 6, "fails"),
    (1, 1, "holds"), (0, 1, "fails"), (0, 0, "not run"),
])
def test_all_rule(k, n, outcome):
    assert all_rule(k, n) == outcome


@pytest.mark.parametrize("k, n, outcome", [
    (7, 12, "holds"), (6, 12, "partly"), (4, 12, "partly"), (3, 12, "fails"),
    (3, 6, "partly"), (4, 6, "holds"), (1, 6, "fails"), (2, 6, "partly"), (0, 0, "not run"),
])
def test_majority_rule(k, n, outcome):
    assert majority_rule(k, n) == outcome


@pytest.mark.parametrize("rule", [count_rule, all_rule, majority_rule])
@pytest.mark.parametrize("k, n", [(-1, 3), (4, 3)])
def test_rules_refuse_impossible_counts(rule, k, n):
    with pytest.raises(RfpSimError, match="cases"):
        rule(k, n)


def test_threshold_pair_and_factor():
    assert threshold_rule(1000.0, 1000.0) == "holds"
    assert threshold_rule(999.9, 1000.0) == "fails"
    assert threshold_rule(float("nan"), 1.0) == "fails"
    assert threshold_rule(None, 1.0) == "not run"
    assert pair_rule(True, True) == "holds"
    assert pair_rule(True, False) == pair_rule(False, True) == "partly"
    assert pair_rule(False, False) == "fails"
    assert pair_rule(None, True) == "not run"
    assert within_factor(3.0, 1.0, 3.0) and within_factor(1.0, 3.0, 3.0)
    assert not within_factor(3.01, 1.0, 3.0) and not within_factor(1.0, 3.01, 3.0)
    assert not within_factor(0.0, 1.0, 3.0) and not within_factor(1.0, -1.0, 3.0)


@pytest.mark.parametrize("ratios, outcome", [
    ([1000.0, 1000.0], "holds"), ([1000.0, 999.0], "partly"), ([999.0, 10.0], "fails"),
    ([], "not run"),
])
def test_orders_of_magnitude(ratios, outcome):
    assert orders_outcome(ratios) == outcome


def test_the_paper_own_table1_is_partly_three_orders():
    """Table 1 of the paper: 150.46 / 0.11 = 1368× without payload, 512.91 / 0.82 = 625× with."""
    assert orders_outcome([150.46 / 0.11, 512.91 / 0.82]) == "partly"


def _run(success: bool, cpu: tuple[float, float] | None) -> Run:
    timing = None if cpu is None else Spread(5, sum(cpu) / 2, cpu[0], cpu[1], 0, 0, 0, 0, 0)
    return Run("paper", 0.0, "ipopt", "gA", "x", success, 1, 1, 0.1, 0.1, 1, 1, 1, None, 0.0,
               None, timing)


def test_ip_faster_case_needs_disjoint_ranges():
    assert ip_faster_case(_run(True, (1.0, 2.0)), _run(True, (2.1, 3.0))) is True
    assert ip_faster_case(_run(True, (1.0, 2.0)), _run(True, (2.0, 3.0))) is False  # touch
    assert ip_faster_case(_run(True, (1.0, 2.5)), _run(True, (2.0, 3.0))) is False
    assert ip_faster_case(_run(True, (1.0, 2.0)), _run(False, None)) is True
    assert ip_faster_case(_run(False, (1.0, 2.0)), _run(True, (3.0, 4.0))) is None
    assert ip_faster_case(_run(True, None), _run(True, (3.0, 4.0))) is None


def test_rises_count_jumps_above_the_factor():
    assert rises([1.0, 2.0, 2.01, 4.03, 1e-3, None, 1.0]) == 2  # 2.01→4.03 and 1e-3→1.0
    assert rises([0.0, 0.0, 1e-15]) == 1  # floored zeros: 1e-16 → 1e-15 is a rise
    assert rises([]) == 0


def test_spread_is_median_and_range():
    samples = [Sample(w, c, load, "t", True) for w, c, load in
               ((3.0, 1.0, 2.0), (1.0, 3.0, 5.0), (2.0, 2.0, 3.0))]
    got = spread(samples)
    assert got == Spread(3, 2.0, 1.0, 3.0, 2.0, 1.0, 3.0, 2.0, 5.0)
    assert spread([]) is None


def test_gf_trade_off_needs_both_halves():
    peak = {("d", "planned", "gF"): 0.8, ("d", "planned", "gE"): 0.9,
            ("d", "opposite", "gF"): 1.1, ("d", "opposite", "gE"): 1.0}
    assert less_torque(peak, "d")
    assert not less_torque({**peak, ("d", "opposite", "gF"): 1.0}, "d")  # equal: not more
    assert not less_torque({**peak, ("d", "planned", "gF"): 0.9}, "d")


def _improvement(mean: float, starts: tuple[float, ...]) -> Improvement:
    empty = np.zeros(3)
    return Improvement(empty, empty, empty, mean, 0.0, 0.0, None, starts, len(starts), ())


def test_improvement_sign_and_size():
    assert positive(_improvement(1.0, (0.5, 2.0)))
    assert not positive(_improvement(1.0, (0.5, 0.0)))
    assert not positive(_improvement(0.0, ()))
    assert matches_paper(_improvement(53.2 + 6.52, ()), 0.0)
    assert not matches_paper(_improvement(53.2 - 6.53, ()), 0.0)
    assert matches_paper(_improvement(40.55 - 21.37, ()), 2.0)
    assert matches_paper(_improvement(1.0, ()), 1.0) is None


@pytest.mark.parametrize("args, outcome", [
    ((0.01, 0.005, 0.06, 0.05), "holds"),  # 10× and disjoint
    ((0.01, 0.005, 0.04, 0.0499), "partly"),  # 9.98×
    ((0.01, 0.005, 0.011, 0.0099), "fails"),  # 1.98×
    ((0.06, 0.005, 0.05, 0.5), "fails"),  # 100× but the ranges overlap
])
def test_cost_outcome(args, outcome):
    assert cost_outcome(*args) == outcome


@pytest.mark.parametrize("shares, outcome", [
    ([0.5, 0.9, 0.5], "holds"), ([0.49, 0.9, 0.9], "partly"), ([0.19, 0.1, 0.0], "fails"),
    ([0.2, 0.1, 0.0], "partly"), ([], "not run"),
])
def test_share_outcome(shares, outcome):
    assert share_outcome(shares) == outcome


@pytest.mark.parametrize("flips, shift, outcome", [
    (0, 0.0999, "holds"), (0, 0.10, "partly"), (1, 0.0, "fails"), (2, 0.5, "fails"),
])
def test_inertials_outcome(flips, shift, outcome):
    assert inertials_outcome(flips, shift) == outcome


def _demo(margin: float, saturated: float) -> DemoPushRun:
    return DemoPushRun(margin, 0.5, 0.5, saturated, "ran to its end")


def test_demo_separates_on_each_finding():
    assert separates(_demo(PEAK_N - 1, 3.0), _demo(PEAK_N, 0.0)) == (True, True)
    assert separates(_demo(PEAK_N, 3.0), _demo(PEAK_N + 1, 0.0)) == (False, True)
    assert separates(_demo(300.0, 0.0), _demo(400.0, 0.0)) == (True, False)
    assert separates(_demo(300.0, 26.8), _demo(400.0, 26.7)) == (True, False)
