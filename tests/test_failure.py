"""Failure criteria: the first failed step by a plain per-step scan, whole or in blocks."""

from __future__ import annotations

import numpy as np
import pytest

from rfp_sim.errors import RfpSimError
from rfp_sim.sim.failure import FailureCriteria, FailureMonitor


def _scan(err: np.ndarray, sat: np.ndarray, criteria: FailureCriteria, dt: float):
    """Step by step: error above the bound, or `sat` True for max_saturated_s / dt steps
    (step, reason's start, kind)."""
    need = int(np.ceil(criteria.max_saturated_s / dt - 1e-9))
    streak = 0
    for k in range(len(err)):
        streak = streak + 1 if sat[k] else 0
        if not err[k] <= criteria.max_err_ee_m:
            return k, "EE tracking error", "tracking"
        if streak >= need:
            return k, "torque saturated", "saturated"
    return None


@pytest.mark.parametrize("seed", range(20))
def test_blocks_and_whole_run_find_the_scanned_failure(seed):
    rng = np.random.default_rng(seed)
    steps, dt = 400, 1e-3
    criteria = FailureCriteria(max_err_ee_m=0.05, max_saturated_s=float(rng.uniform(0.005, 0.03)))
    err = np.abs(rng.normal(0.0, 0.02, steps))
    sat = rng.uniform(size=steps) < rng.uniform(0.5, 0.97)
    expected = _scan(err, sat, criteria, dt)
    whole = FailureMonitor(criteria, dt).update(err, sat)
    blocks = FailureMonitor(criteria, dt)
    cuts = np.sort(rng.choice(np.arange(1, steps), size=12, replace=False))
    found = None
    for part_err, part_sat in zip(np.split(err, cuts), np.split(sat, cuts), strict=True):
        found = found or blocks.update(part_err, part_sat)
    for got in (whole, found):
        if expected is None:
            assert got is None
        else:
            assert got is not None and got.step == expected[0]
            assert got.reason.startswith(expected[1]) and got.kind == expected[2]


def test_bad_bounds_are_errors():
    with pytest.raises(RfpSimError, match="max_err_ee_m must be positive"):
        FailureCriteria(max_err_ee_m=0.0)
    assert FailureMonitor(FailureCriteria(max_saturated_s=np.inf), 1e-3).update(
        np.zeros(5), np.ones(5, dtype=bool)) is None
