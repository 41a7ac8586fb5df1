"""Study summaries give intervals only over seeded random variation: identical deterministic
replicates report their value; random replicates get the Wilson interval of their counts
(checked against scipy's binomtest)."""

from __future__ import annotations

import json

import pytest
from helpers.trajectories import min_jerk
from scipy.stats import binomtest

from rfp_sim.disturbance.specs import DisturbanceSpec
from rfp_sim.study import run_study
from rfp_sim.study.summary import seeded_variation


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory, lwr) -> str:
    return str(min_jerk(lwr).save(tmp_path_factory.mktemp("plan") / "minjerk.npz"))


def test_which_disturbances_vary_with_the_seed():
    assert not seeded_variation(DisturbanceSpec("impulse", {}), 1.0)
    assert not seeded_variation(DisturbanceSpec("directional", {}), 1.0)
    assert not seeded_variation(DisturbanceSpec("none", {}), 1.0)
    assert seeded_variation(DisturbanceSpec("random", {}), 1.0)
    assert seeded_variation(DisturbanceSpec("noise", {}), 1.0)


def test_identical_impulse_replicates_report_the_value(plan_file, tmp_path):
    table = run_study(trajectories=[plan_file], out=tmp_path, disturbance="impulse",
                      params={"peak": 2000.0}, episodes=5)
    rows = table.to_pylist()
    assert len({(r["failed"], r["max_err_ee_m"]) for r in rows}) == 1  # identical replicates
    summary = json.loads((tmp_path / "summary.json").read_text())["per_trajectory"]["minjerk"]
    assert summary["failure_rate"] == float(rows[0]["failed"])
    assert summary["failure_rate_ci95"] is None and summary["deterministic"] is True
    assert summary["failure_rate_interval"].startswith("none: the episodes are deterministic")


def test_random_replicates_get_wilson_intervals_and_a_sweep_pools_none(plan_file, tmp_path):
    table = run_study(trajectories=[plan_file], out=tmp_path, disturbance="random",
                      params={"peak_max": 400.0, "noise_std": 0.0},
                      sweep={"peak_min": [20.0, 300.0]}, episodes=4, seed=5)
    summary = json.loads((tmp_path / "summary.json").read_text())["per_trajectory"]["minjerk"]
    assert summary["failure_rate_ci95"] is None and "pools the 2 settings" in \
        summary["failure_rate_interval"]
    rows = table.to_pylist()
    for cell in summary["cells"]:
        failures = sum(r["failed"] for r in rows if r["setting"] == cell["setting"])
        ci = binomtest(failures, 4).proportion_ci(0.95, method="wilson")
        assert cell["failures"] == failures and not cell["deterministic"]
        assert cell["failure_rate_ci95"] == pytest.approx([ci.low, ci.high], abs=1e-12)
