"""The verdict of a run, on hand-made logs: each fact against a plain scan of the arrays."""

from __future__ import annotations

import numpy as np
import pytest

from rfp_sim.sim import SimLog
from rfp_sim.sim.verdict import DIVERGED, FAILED, HELD, RESISTED, judge

K, N, DT = 400, 3, 1e-3
Q_MIN, Q_MAX = np.full(N, -1.0), np.full(N, 1.0)


def _log(*, saturated=None, err=None, q=None, inside=None, **flags) -> SimLog:
    zeros = np.zeros((K, N))
    nan = np.full(K, np.nan)
    return SimLog(
        t=0.2 + DT * np.arange(K), q=zeros if q is None else q, v=zeros, q_ref=zeros,
        v_ref=zeros, a_ref=zeros, tau_cmd=zeros, tau_applied=zeros,
        saturated=np.zeros((K, N), bool) if saturated is None else saturated,
        tau_required=zeros, f_ext=np.zeros((K, 3)), ee_planned=np.zeros((K, 3)),
        ee_actual=np.zeros((K, 3)), err_joint_rad=np.zeros(K),
        err_ee_m=np.full(K, 0.01) if err is None else err, margin_exact_n=np.full(K, 100.0),
        margin_pinv_n=np.full(K, 100.0),
        inside_exact=np.ones(K, bool) if inside is None else inside,
        directional_margin_exact_n=nan, directional_margin_pinv_n=nan, dt_s=DT,
        steps_planned=K, steps_completed=K, **flags)


def test_a_quiet_run_resisted():
    verdict = judge(_log(), Q_MIN, Q_MAX)
    assert verdict.outcome == RESISTED and verdict.resisted and not verdict.saturated
    assert verdict.range_limit_s is None and verdict.first_outside_exact_s is None


def test_saturation_facts_count_joints_from_one():
    rng = np.random.default_rng(3)
    sat = np.zeros((K, N), bool)
    sat[120:150, 2] = True  # 30 ms: below the 100 ms failure bound
    sat[130:135, 0] = True
    sat[rng.choice(np.arange(200, K), 10, replace=False), 1] = True
    inside = np.ones(K, bool)
    inside[125:140] = False
    verdict = judge(_log(saturated=sat, inside=inside), Q_MIN, Q_MAX)
    any_sat = sat.any(axis=1)
    first = int(np.flatnonzero(any_sat)[0])
    assert verdict.outcome == HELD
    assert verdict.first_saturation_s == pytest.approx(0.2 + first * DT)
    assert verdict.first_saturated_joints == (3,)  # column 2
    assert verdict.saturated_s == pytest.approx(any_sat.sum() * DT)
    assert verdict.outside_exact_s == pytest.approx(15 * DT)
    assert verdict.first_outside_exact_s == pytest.approx(0.2 + 125 * DT)
    assert "joint 3 first at t = 0.320 s" in verdict.headline()


def test_an_error_above_the_bound_throws_the_arm_off_its_path():
    err = np.full(K, 0.01)
    err[250:300] = np.linspace(0.02, 0.0504, 50)
    verdict = judge(_log(err=err), Q_MIN, Q_MAX)
    first = int(np.flatnonzero(err > 0.05)[0])
    assert verdict.outcome == FAILED and verdict.thrown_off and verdict.recovered
    assert verdict.failure_s == pytest.approx(0.2 + first * DT)
    assert verdict.peak_err_ee_m == pytest.approx(err.max())
    text = verdict.headline()
    assert "thrown off its path" in text and "50.4 mm above 50 mm" in text


def test_saturated_too_long_fails_without_leaving_the_path():
    sat = np.zeros((K, N), bool)
    sat[100:250, 1] = True  # 150 ms in a row
    verdict = judge(_log(saturated=sat), Q_MIN, Q_MAX)
    assert verdict.outcome == FAILED and not verdict.thrown_off
    assert verdict.failure_s == pytest.approx(0.2 + (100 + 99) * DT)  # the 100th step in a row


def test_range_limit_and_divergence():
    q = np.zeros((K, N))
    q[300:, 1] = 1.0 + 1e-4  # beyond q_max of joint 2
    verdict = judge(_log(q=q), Q_MIN, Q_MAX)
    assert verdict.range_limit_joints == (2,)
    assert verdict.range_limit_s == pytest.approx(0.2 + 300 * DT)
    blown = judge(_log(diverged=True, divergence_reason="MuJoCo reported mjWARN_BADQACC"),
                  Q_MIN, Q_MAX)
    assert blown.outcome == DIVERGED and "numerical" in blown.headline()
