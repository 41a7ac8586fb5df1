"""The native vector environment against gymnasium's SyncVectorEnv over K single environments.

The reference is ``gymnasium.make_vec(..., vectorization_mode="sync")``: K independent
``gymnasium.make`` environments (each its own one-arm loop, with gymnasium's ``TimeLimit``)
stepped by gymnasium's own NEXT_STEP autoreset. The native environment steps the K arms of one
batched loop. Both get the same settings, seeds and actions; random pushes large enough to end
episodes at different steps (and the time limit) exercise autoresets on different steps.
Observations, rewards and infos compare to 1e-12 of their scale: the batched loop's
arithmetic is elementwise over the arms, so each arm's numbers equal its single loop's up to
rounding; flags, step counts and reasons compare exactly.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, VectorEnv

import rfp_sim  # noqa: F401  (registers rfp_sim/Disturbance-v0)
from rfp_sim.errors import RfpSimError

ENV_ID = "rfp_sim/Disturbance-v0"
PLAN = Path(__file__).parent / "data" / "sim_reference_ge.npz"  # a g_E plan, 1 s
RTOL = 1e-12  # see the module docstring
SETTINGS = {"trajectory": str(PLAN), "action_period_s": 0.02, "disturbance": "random",
            "disturbance_params": {"peak_min": 50.0, "peak_max": 1500.0}}


def _close(x, y, what: str) -> None:
    x, y = np.asarray(x), np.asarray(y)
    assert x.shape == y.shape and x.dtype == y.dtype, what
    if x.dtype.kind != "f":
        np.testing.assert_array_equal(x, y, err_msg=what)
        return
    scale = float(np.max(np.abs(y[np.isfinite(y)]), initial=0.0))
    np.testing.assert_allclose(x, y, rtol=RTOL, atol=RTOL * scale, err_msg=what)


def _same(native, sync, what: str) -> None:
    if isinstance(sync, dict):
        assert set(native) == set(sync), what
        for key in sync:
            _same(native[key], sync[key], f"{what}[{key}]")
    elif isinstance(sync, tuple):
        assert len(native) == len(sync), what
        for j, (x, y) in enumerate(zip(native, sync, strict=True)):
            _same(x, y, f"{what}[{j}]")
    else:
        _close(native, sync, what)


def _pair(num_envs: int, **kw):
    native = gymnasium.make_vec(ENV_ID, num_envs=num_envs,
                                vectorization_mode="vector_entry_point", **SETTINGS, **kw)
    sync = gymnasium.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="sync",
                              **SETTINGS, **kw)
    return native, sync


@pytest.mark.parametrize("mode", ["force", "torque"])
def test_native_vector_env_steps_as_sync_vector_env(mode):
    native, sync = _pair(3, action_mode=mode, max_episode_steps=40)
    assert isinstance(native.unwrapped, VectorEnv)
    assert native.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert native.single_observation_space == sync.single_observation_space
    assert native.single_action_space == sync.single_action_space
    assert native.observation_space == sync.observation_space
    assert native.action_space == sync.action_space
    _same(native.reset(seed=11), sync.reset(seed=11), "reset")
    rng = np.random.default_rng(5)
    low, high = native.single_action_space.low, native.single_action_space.high
    ends = np.zeros(3, dtype=int)
    for step in range(130):  # episodes end by failure or the 40-step limit: resets
        actions = rng.uniform(low, high, (3, *low.shape)).astype(low.dtype)
        a, b = native.step(actions), sync.step(actions)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated", "info"), a, b,
                              strict=True):
            _same(x, y, f"step {step} {name}")
        assert native.observation_space.contains(a[0])
        ends += a[2] | a[3]
    assert np.all(ends >= 3), ends  # every sub-environment was reset on the way
    assert len(set(native.unwrapped._elapsed.tolist())) > 1  # and not all in phase
    native.close()
    sync.close()


def test_seeds_per_sub_environment_and_reset_mask():
    native, sync = _pair(2, max_episode_steps=100)
    _same(native.reset(seed=[4, 9]), sync.reset(seed=[4, 9]), "reset with a list")
    single = gymnasium.make(ENV_ID, **SETTINGS)
    obs, _ = single.reset(seed=9)  # sub-environment 1 of seeds [4, 9] is this episode
    _same({k: v[1] for k, v in native.reset(seed=[4, 9])[0].items()}, obs, "sub-env 1")
    actions = np.zeros((2, *native.single_action_space.shape), dtype=np.float32)
    for _ in range(5):
        _same(native.step(actions), sync.step(actions), "step")
    mask = np.array([False, True])
    _same(native.reset(seed=3, options={"reset_mask": mask}),
          sync.reset(seed=3, options={"reset_mask": mask}), "masked reset")
    _same(native.step(actions), sync.step(actions), "step after a masked reset")
    with pytest.raises(RfpSimError, match="rebuild the episodes"):
        native.reset(options={"reset_mask": mask, "payload_kg": 1.0})
    native.close()
    sync.close()
    single.close()


def test_step_before_reset_and_wrong_batch_are_refused():
    native = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                                **SETTINGS)
    actions = np.zeros((2, *native.single_action_space.shape), dtype=np.float32)
    with pytest.raises(RfpSimError, match="reset"):
        native.step(actions)
    native.reset(seed=0)
    with pytest.raises(RfpSimError, match="2 actions"):
        native.step(actions[:1])
    native.close()


@pytest.mark.parametrize("period_s", [0.02, 0.03])
def test_planar_arm_to_the_plan_end_steps_as_sync_vector_env(planar, period_s):
    """A planar arm (force actions on its two task axes) under mild pushes runs its episodes to
    the plan's end: with 0.02 s periods the last one ends on the plan's last step (the
    truncation among the sub-environments stepped together), with 0.03 s the plan ends inside
    a period (a sub-environment whose loop ran part of it)."""
    from helpers.trajectories import min_jerk

    q0, q1 = np.array([0.3, -0.6, 0.4]), np.array([0.6, -0.3, 0.1])
    settings = {"trajectory": min_jerk(planar, q0, q1, duration_s=0.5),
                "action_period_s": period_s, "disturbance": "random", "f_max_n": 5.0,
                "disturbance_params": {"peak_min": 1.0, "peak_max": 5.0}}
    native = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                                **settings)
    sync = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="sync", **settings)
    assert native.single_action_space.shape == (2,)
    _same(native.reset(seed=2), sync.reset(seed=2), "reset")
    horizon = native.unwrapped.envs[0].horizon_steps
    rng = np.random.default_rng(1)
    truncations = 0
    for step in range(2 * horizon + 1):
        actions = rng.uniform(-1.0, 1.0, (3, 2)).astype(np.float32)
        a, b = native.step(actions), sync.step(actions)
        _same(a, b, f"step {step}")
        truncations += int(a[3].sum())
    assert truncations == 6  # every sub-environment reached the plan's end twice
    native.close()
    sync.close()
