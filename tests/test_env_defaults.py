"""The environment at its defaults: random agents in both action modes run whole episodes, a
torque action means the same joint acceleration on every joint, and an arm thrown off its path
is an outcome while a numerical blow-up is a divergence."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rfp_sim  # noqa: F401  (registers rfp_sim/Disturbance-v0)
from rfp_sim.disturbance.profiles import Constant
from rfp_sim.env import DisturbanceEnv
from rfp_sim.registration import ENV_ID, MAX_EPISODE_STEPS

PLAN = Path(__file__).parent / "data" / "sim_reference_ge.npz"  # a g_E plan, 1 s
EPISODES = 4


def _random_episodes(env: gymnasium.Env, episodes: int, seed: int) -> list[str]:
    """The end of each random-action episode: "horizon" or the failure reason."""
    env.action_space.seed(seed)
    ends = []
    for i in range(episodes):
        env.reset(seed=seed + i)
        while True:
            *_, terminated, truncated, info = env.step(env.action_space.sample())
            if terminated or truncated:
                ends.append("horizon" if truncated else info["failure_reason"])
                break
    return ends


@pytest.mark.parametrize("mode", ["force", "torque"])
def test_random_actions_run_whole_episodes_at_the_defaults(mode):
    """Uniform random actions, a new one every 10 ms: every episode reaches the plan's end,
    and the registration's time limit is the default episode's length."""
    env = gymnasium.make(ENV_ID, trajectory=str(PLAN), action_mode=mode)
    ends = _random_episodes(env, EPISODES, seed=0)
    assert ends.count("horizon") == EPISODES, ends
    unwrapped = env.unwrapped
    assert isinstance(unwrapped, DisturbanceEnv)
    steps = unwrapped.parts.loop.steps_planned / (unwrapped.settings.action_period_s /
                                                  unwrapped.settings.dt_s)
    assert env.spec is not None and env.spec.max_episode_steps == MAX_EPISODE_STEPS
    assert unwrapped.horizon_steps == math.ceil(steps - 1e-9) == MAX_EPISODE_STEPS
    env.close()


@pytest.mark.parametrize("mode", ["force", "torque"])
def test_gymnasium_env_checker_is_silent_at_the_defaults(mode, recwarn):
    env = gymnasium.make(ENV_ID, trajectory=str(PLAN), action_mode=mode)
    check_env(env.unwrapped, skip_render_check=True)
    assert [str(w.message) for w in recwarn] == []
    env.close()


def test_a_full_scale_torque_action_accelerates_each_joint_alike():
    """MuJoCo's forward dynamics at the start pose, at rest: τ = s_i e_i alone changes q̈_i by
    α (the rule), unless s_i is the joint's torque limit (then by less)."""
    accel = 100.0  # [rad/s²]
    env = DisturbanceEnv(trajectory=str(PLAN), action_mode="torque", torque_accel_rad_s2=accel)
    scale, robot = env._actions.scale, env.parts.robot
    model = robot.mj_model
    data = mujoco.MjData(model)
    data.qpos[:] = env.parts.trajectory.q[0]
    mujoco.mj_forward(model, data)
    base = data.qacc.copy()
    lim = robot.limits
    tau_lim = np.minimum(np.abs(lim.tau_min), np.abs(lim.tau_max))
    for i in range(robot.nq):
        data.qfrc_applied[:] = 0.0
        data.qfrc_applied[i] = scale[i]
        mujoco.mj_forward(model, data)
        gain = data.qacc[i] - base[i]  # [rad/s²]
        if scale[i] < tau_lim[i]:
            assert gain == pytest.approx(accel, rel=1e-6)  # Pinocchio's M vs MuJoCo's
        else:
            assert gain < accel
    assert scale.max() / scale.min() > 100  # the shoulder's and the wrist's inertias differ


def test_torque_limit_scale_throws_the_arm_off_its_path_as_an_outcome():
    """Full torque limits as the scale: the wrist spins past the loop's speed bound within the
    first step; that is a failure outcome at the row past the bound, not a divergence."""
    env = DisturbanceEnv(trajectory=str(PLAN), action_mode="torque",
                         torque_accel_rad_s2=math.inf)
    env.reset(seed=0)
    *_, terminated, truncated, info = env.step(np.ones(7, dtype=np.float32))
    assert terminated and not truncated and not info["diverged"]
    assert info["failure_reason"].startswith("thrown off its path: runaway joint speed")
    v = env.parts.loop.current().v[info["failure_step"]]  # (n,) [rad/s]
    bound = env.parts.loop.speed_bound_rad_s
    assert np.all(np.isfinite(v)) and np.any(np.abs(v) > bound)


def test_a_force_mujoco_rejects_is_a_divergence():
    # a scripted Disturbance object is not bound by the parameter table's 1e6 N cap (the
    # action scale is), so it can drive MuJoCo past what it accepts
    env = DisturbanceEnv(trajectory=str(PLAN), disturbance=Constant((-1.0, 0.0, 0.0), 1e15),
                         max_err_ee_m=1e9, max_saturated_s=math.inf)
    env.reset(seed=0)
    *_, terminated, _, info = env.step(np.array([0.0, 0.0, 0.0], dtype=np.float32))
    assert terminated and info["diverged"]
    assert info["failure_reason"].startswith("diverged: MuJoCo reported mjWARN_BADQACC")
