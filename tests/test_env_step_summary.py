"""The compiled step and group summaries (rfp_sim/env/_step_summary.c) against their NumPy
references, and the summary's values against the run's SimLog.

Both summarise the same rows of a real episode's loop: blocks of every length (past the 128
rows where NumPy's pairwise summation splits) at every phase of the run, with saturated
joints, a row whose EE error is NaN and values beyond the observation's bounds written into
the rows. The compiled code repeats NumPy's elementwise operations in its order, so errors,
flags, counts, maxima and observations compare exactly; the sum of the errors follows NumPy
2.x's pairwise order, which another NumPy may change, so sums and what is made of them (the
rewards) compare to RTOL_SUM; the two norms come from BLAS's dot product in NumPy, which may
sum in another order or fuse multiply-adds: RTOL_NORM. Independently of both, the reward terms
and infos are checked against the SimLog the loop assembles (np.linalg.norm of the EE error,
its own saturation flags).
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers.trajectories import min_jerk

from rfp_sim.env import DisturbanceEnv
from rfp_sim.env.step_summary import (
    CompiledStepRows,
    NumpyStepRows,
    StepSummary,
    _function,
    step_rows,
)

pytestmark = pytest.mark.skipif(_function() is None,
                                reason="the compiled step summary is not built (no C compiler)")
RTOL_NORM = 1e-14  # sqrt of a sum of <= 7 squares in another order: a few ulps (docstring)
RTOL_SUM = 1e-13  # a sum of <= 400 positive terms in another order: <= 400 ulps (docstring)
NORMS = ("err_ee_norm_m", "err_joint_rad")
SUMS = ("err_sum_m",)


def _same(compiled: StepSummary, numpy: StepSummary) -> None:
    for name in StepSummary._fields:
        a, b = getattr(compiled, name), getattr(numpy, name)
        if name in NORMS or name in SUMS:
            rtol = RTOL_NORM if name in NORMS else RTOL_SUM
            assert a == pytest.approx(b, rel=rtol, abs=1e-300, nan_ok=True), name
        elif isinstance(b, np.ndarray):
            assert a.dtype == b.dtype and a.shape == b.shape, name
            np.testing.assert_array_equal(a, b, err_msg=name)  # NaN equals NaN here
        else:
            assert a == b or (np.isnan(a) and np.isnan(b)), (name, a, b)


def _ran_episode(env: DisturbanceEnv, seed: int) -> None:
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    while True:
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1.0, 1.0, env.action_space.shape))
        if terminated or truncated:
            return


def _both(env: DisturbanceEnv) -> tuple[CompiledStepRows, NumpyStepRows]:
    parts, run = env.parts, env.parts.loop.current()
    args = (run, parts.ee_planned, env.observer, parts.criteria.max_err_ee_m)
    return CompiledStepRows(*args), NumpyStepRows(*args)


def _compare_blocks(env: DisturbanceEnv, rng: np.random.Generator, blocks: int) -> None:
    compiled, numpy = _both(env)
    run = env.parts.loop.current()
    for _ in range(blocks):
        k0 = int(rng.integers(0, run.k))
        k1 = int(rng.integers(k0, min(run.k, k0 + 400) + 1))  # past 128 rows too
        row = int(rng.integers(0, run.k + 1))
        margins = (float(rng.uniform(-50.0, 300.0)), float(rng.uniform(-50.0, 300.0)))
        phase = float(rng.uniform(0.0, 1.0))
        _same(compiled(k0, k1, row, phase, *margins), numpy(k0, k1, row, phase, *margins))


def test_compiled_summary_equals_numpy_on_an_episode_with_saturation(lwr):
    """Hard pushes: saturated joints in many blocks, so the flags and counts are exercised."""
    env = DisturbanceEnv(trajectory=min_jerk(lwr, duration_s=1.0),
                         action_period_s=0.01, disturbance="random", f_max_n=300.0,
                         max_err_ee_m=10.0)
    _ran_episode(env, 3)
    run = env.parts.loop.current()
    sat = (run.tau_cmd[:run.k] < run.tau_lo) | (run.tau_cmd[:run.k] > run.tau_hi)
    assert sat.any() and not sat.all()  # both kinds of rows are compared
    _compare_blocks(env, np.random.default_rng(0), 300)


def test_compiled_summary_equals_numpy_on_nan_and_out_of_bound_rows(lwr):
    """A NaN EE position (its error is NaN: the maximum, the sum and the first row over the
    bound say so), a NaN and a huge joint position (the observation holds 0 and the bound)."""
    env = DisturbanceEnv(trajectory=min_jerk(lwr, duration_s=0.5),
                         action_period_s=0.01, max_err_ee_m=10.0)
    _ran_episode(env, 1)
    run = env.parts.loop.current()
    run.ee[17, 1] = np.nan
    run.q[30, 2], run.q[31, 4], run.v[31, 0] = np.nan, 1e9, -np.inf
    compiled, numpy = _both(env)
    for k0, k1, row in [(10, 20, 30), (17, 18, 31), (0, 17, 17), (18, 40, 31), (5, 5, 0)]:
        _same(compiled(k0, k1, row, 0.5, 1.0, 2.0), numpy(k0, k1, row, 0.5, 1.0, 2.0))
    found = compiled(10, 20, 31, 0.5, 1.0, 2.0)
    assert np.isnan(found.err_max_m) and np.isnan(found.err_sum_m) and found.first_over == 7
    values = env.observer.split(found.values)
    assert values["q"][4] == env.observation_space["q"].high[4]
    assert values["v"][0] == env.observation_space["v"].low[0]


def test_compiled_summary_equals_numpy_for_a_planar_arm(planar):
    q0, q1 = np.array([0.3, -0.6, 0.4]), np.array([0.6, -0.3, 0.1])
    env = DisturbanceEnv(trajectory=min_jerk(planar, q0, q1, duration_s=0.5),
                         action_period_s=0.02, disturbance="random", f_max_n=5.0)
    _ran_episode(env, 2)
    assert isinstance(env._rows, CompiledStepRows)
    _compare_blocks(env, np.random.default_rng(1), 100)


#: settings whose episodes end each way: a saturation streak, an EE error, the plan's end
ENDINGS = [{"f_max_n": 250.0, "max_saturated_s": 0.004},
           {"f_max_n": 250.0, "max_err_ee_m": 0.005, "max_saturated_s": 10.0},
           {"f_max_n": 5.0}]


def test_environment_steps_alike_with_the_compiled_and_the_numpy_summary(monkeypatch, lwr):
    """Whole episodes: each step's observation, reward and flags equal; the infos too, but
    for the norms (RTOL_NORM). The compiled margins stay on in both runs."""
    import rfp_sim.env.disturbance_env as module

    def episodes(summariser) -> list[tuple]:
        monkeypatch.setattr(module, "step_rows", summariser)
        out = []
        for settings in ENDINGS:
            env = DisturbanceEnv(trajectory=min_jerk(lwr, duration_s=0.6), action_period_s=0.01,
                                 disturbance="random", **settings)
            rng = np.random.default_rng(5)
            for seed in range(2):
                out.append(env.reset(seed=seed))
                while not (len(out[-1]) == 5 and (out[-1][2] or out[-1][3])):
                    out.append(env.step(rng.uniform(-1.0, 1.0, 3)))
        return out

    compiled, numpy = episodes(step_rows), episodes(lambda *a: NumpyStepRows(*a))
    assert len(compiled) == len(numpy)
    ends = {(step[2], step[3], step[4]["failure_reason"][:10]) for step in numpy
            if len(step) == 5 and (step[2] or step[3])}
    assert ends == {(True, False, "torque sat"), (True, False, "EE trackin"),
                    (False, True, "")}  # the three endings are compared
    for a, b in zip(compiled, numpy, strict=True):
        for key in b[0]:
            np.testing.assert_array_equal(a[0][key], b[0][key])
        if len(b) == 5:  # reward (from the sum of the errors), terminated, truncated
            assert a[1] == pytest.approx(b[1], rel=RTOL_SUM) and a[2:4] == b[2:4]
        info_a, info_b = a[-1], b[-1]
        assert info_a.keys() == info_b.keys()
        for key, value in info_b.items():
            if key in ("err_ee_m", "err_joint_rad"):
                assert info_a[key] == pytest.approx(value, rel=RTOL_NORM, abs=1e-300)
            elif key == "reward_terms":
                assert info_a[key] == pytest.approx(value, rel=RTOL_SUM)
            elif isinstance(value, np.ndarray):
                np.testing.assert_array_equal(info_a[key], value)
            else:
                assert info_a[key] == value, key


def test_numpy_summary_when_the_compiled_code_is_off(monkeypatch, lwr):
    env = DisturbanceEnv(trajectory=min_jerk(lwr, duration_s=0.5))
    env.reset(seed=0)
    parts = env.parts
    args = (parts.loop.current(), parts.ee_planned, env.observer, 1.0)
    assert isinstance(step_rows(*args), CompiledStepRows)
    monkeypatch.setenv("RFP_SIM_KERNEL", "0")
    assert isinstance(step_rows(*args), NumpyStepRows)


def _vector_after_steps(lwr, steps: int):
    import gymnasium

    vector = gymnasium.make_vec("rfp_sim/Disturbance-v0", num_envs=5,
                                vectorization_mode="vector_entry_point",
                                trajectory=min_jerk(lwr, duration_s=0.6), action_period_s=0.01,
                                disturbance="random", f_max_n=200.0, max_err_ee_m=10.0,
                                max_saturated_s=10.0).unwrapped
    vector.reset(seed=4)
    rng = np.random.default_rng(2)
    for _ in range(steps):
        vector.step(rng.uniform(-1.0, 1.0, (5, 3)))
    first = vector.envs[0]
    return vector, (first.parts.ee_planned, first.observer, first.parts.criteria.max_err_ee_m)


def test_compiled_group_summary_equals_numpy(lwr):
    """Groups of a vector environment's sub-environments at different rows (saturated and
    clean ones, blocks past 128 rows, a NaN EE position, a joint beyond its bound), against
    the NumPy group summary of the same batch's arrays."""
    from rfp_sim.env.group_summary import CompiledGroupRows, GroupSummary, NumpyGroupRows

    vector, args = _vector_after_steps(lwr, 30)
    batch = vector.batch
    long_runs = np.flatnonzero([run.k >= 300 for run in batch.runs])  # not just reset
    assert long_runs.size >= 3  # these pushes throw few arms off their paths
    run = batch.runs[int(long_runs[0])]
    run.ee[40, 0], run.q[200, 3] = np.nan, 1e9
    compiled, numpy = CompiledGroupRows(batch.runs, *args), NumpyGroupRows(batch.runs, *args)
    done = min(batch.runs[i].k for i in long_runs)
    rng = np.random.default_rng(2)
    saturated = nan = 0
    for _ in range(60):
        arms = rng.permutation(long_runs)[:int(rng.integers(1, long_runs.size + 1))]
        steps = int(rng.integers(1, 12)) if rng.uniform() < 0.8 else int(rng.integers(129, 250))
        k0 = rng.integers(0, done - steps, size=len(arms))
        inputs = [rng.uniform(-1.0, 300.0, len(arms)) for _ in range(3)]
        a, b = compiled(arms, k0, steps, *inputs), numpy(arms, k0, steps, *inputs)
        saturated += int(np.count_nonzero(b.saturated_cells))
        nan += int(np.isnan(b.err_max_m).sum())
        for name in GroupSummary._fields:
            x, y = getattr(a, name), getattr(b, name)
            if name in NORMS or name in SUMS:
                np.testing.assert_allclose(x, y, rtol=RTOL_NORM if name in NORMS else RTOL_SUM,
                                           err_msg=name)
            else:
                assert x.shape == y.shape, name
                np.testing.assert_array_equal(x, y, err_msg=name)
    assert saturated and nan  # groups with saturated rows and with the NaN row were compared


def test_summaries_refuse_rows_outside_the_run(lwr):
    from rfp_sim.env.group_summary import CompiledGroupRows, NumpyGroupRows
    from rfp_sim.env.step_summary import SummaryError

    env = DisturbanceEnv(trajectory=min_jerk(lwr, duration_s=0.1))
    env.reset(seed=0)
    rows = env.parts.loop.current().q.shape[0]
    for summary in _both(env):
        for k0, k1, row in [(0, 0, rows), (rows - 2, rows + 3, rows - 1), (5, 2, 0),
                            (-1, 3, 0)]:
            with pytest.raises(SummaryError, match="not rows of a run"):
                summary(k0, k1, row, 0.5, 1.0, 2.0)
    vector, args = _vector_after_steps(lwr, 1)
    batch = vector.batch
    rows = batch.runs[0].q.shape[0]
    for group in (CompiledGroupRows(batch.runs, *args), NumpyGroupRows(batch.runs, *args)):
        for arms, k0, steps in [([5], [0], 3), ([0], [rows - 3], 3), ([0], [-1], 3),
                                ([0], [0], 0)]:
            with pytest.raises(SummaryError, match="is not within runs"):
                group(np.array(arms), np.array(k0), steps, *[np.ones(1)] * 3)


def test_group_summary_in_numpy_when_the_compiled_code_is_off(monkeypatch, lwr):
    from rfp_sim.env.group_summary import CompiledGroupRows, NumpyGroupRows, group_rows

    vector, args = _vector_after_steps(lwr, 1)
    batch = vector.batch
    assert isinstance(group_rows(batch.runs, *args), CompiledGroupRows)
    monkeypatch.setenv("RFP_SIM_KERNEL", "0")
    assert isinstance(group_rows(batch.runs, *args), NumpyGroupRows)


def test_reward_terms_and_infos_agree_with_the_log(lwr):
    """Each step's tracking and saturation terms, its largest EE error and its joints'
    saturation flags, from the rows of the SimLog the loop assembles (its own norms and
    flags, not the summary's)."""
    for settings in ENDINGS:
        env = DisturbanceEnv(trajectory=min_jerk(lwr, duration_s=0.6), action_period_s=0.01,
                             disturbance="random", **settings)
        env.reset(seed=1)
        rng, infos, ended = np.random.default_rng(1), [], False
        while not ended:
            _, _, terminated, truncated, info = env.step(rng.uniform(-1.0, 1.0, 3))
            infos.append(info)
            ended = terminated or truncated
        log, per = env.parts.loop.log(), env.steps_per_action
        bound = env.settings.max_err_ee_m
        for i, info in enumerate(infos):
            rows = slice(i * per, min((i + 1) * per, log.steps_completed))
            err, sat = log.err_ee_m[rows], log.saturated[rows]
            terms = info["reward_terms"]
            assert terms["tracking"] == pytest.approx(err.mean() / bound, rel=RTOL_SUM)
            assert terms["saturation"] == sat.mean()  # a count over a count: exact
            assert info["err_ee_max_m"] == pytest.approx(err.max(), rel=RTOL_NORM)
            np.testing.assert_array_equal(info["saturated"], sat.any(axis=0))
