"""The gymnasium environment: gymnasium's checker, seeding, vectorisation, and the physics of
both action modes against :func:`rfp_sim.sim.simulate` on the same plan."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rfp_sim  # noqa: F401  (registers rfp_sim/Disturbance-v0)
from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.profiles import Constant
from rfp_sim.env import DisturbanceEnv
from rfp_sim.errors import RfpSimError
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.polytope import largest_ball_lp
from rfp_sim.sim import simulate

ENV_ID = "rfp_sim/Disturbance-v0"
PLAN = Path(__file__).parent / "data" / "sim_reference_ge.npz"  # a g_E plan, 1 s


def _make(**kw) -> gymnasium.Env:
    return gymnasium.make(ENV_ID, trajectory=str(PLAN), **kw)


def _episode(env: gymnasium.Env, seed: int, actions_seed: int) -> list:
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(actions_seed)
    out = [obs]
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        out.append((obs, reward, terminated, truncated, info["failure_reason"]))
        if terminated or truncated:
            return out


@pytest.mark.parametrize("mode", ["force", "torque"])
def test_gymnasium_env_checker_passes(mode):
    env = _make(action_mode=mode, disturbance="random", action_period_s=0.05)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.unwrapped.metadata["render_fps"] == pytest.approx(20.0)
    env.close()


def test_same_seed_same_episode_and_new_pushes_on_the_next_reset():
    env = _make(disturbance="random", action_period_s=0.02)
    a, b = _episode(env, 7, 3), _episode(env, 7, 3)
    for x, y in zip(a[1:], b[1:], strict=True):
        for key in x[0]:
            np.testing.assert_array_equal(x[0][key], y[0][key])
        assert x[1:] == y[1:]
    env.reset(seed=7)
    first = env.unwrapped.parts.loop.current().f_ext.copy()
    env.reset()
    assert not np.array_equal(first, env.unwrapped.parts.loop.current().f_ext)
    env.close()


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_steps_two_envs(mode):
    envs = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode,
                              trajectory=str(PLAN), disturbance="random",
                              action_period_s=0.1)
    single = _make(disturbance="random", action_period_s=0.1)
    obs, _ = envs.reset(seed=[11, 12])
    one, _ = single.reset(seed=12)
    np.testing.assert_array_equal(obs["q"][1], one["q"])
    actions = np.zeros((2, 3), dtype=np.float32)
    for _ in range(10):  # the 10th step truncates; gymnasium resets on the next call
        obs, reward, terminated, truncated, _ = envs.step(actions)
        one, r1, *_ = single.step(actions[1])
        np.testing.assert_array_equal(obs["v"][1], one["v"])
        assert reward[1] == r1
    assert truncated.all() and not terminated.any()
    envs.close()
    single.close()


def _run_to_end(env: DisturbanceEnv, action) -> None:
    env.reset(seed=0)
    while True:
        *_, terminated, truncated, _ = env.step(action(env))
        if terminated or truncated:
            return


@pytest.mark.parametrize("mode", ["force", "torque"])
def test_zero_action_without_disturbance_is_simulate(mode):
    env = DisturbanceEnv(trajectory=str(PLAN), action_mode=mode, max_err_ee_m=1.0)
    dim = env.action_space.shape[0]
    _run_to_end(env, lambda e: np.zeros(dim))
    parts = env.parts
    log = simulate(parts.robot, parts.trajectory, default_controller(parts.robot))
    assert env.parts.loop.log().equal(log)


def test_constant_force_action_is_the_constant_disturbance():
    a = np.array([0.5, -0.25, 0.1])
    env = DisturbanceEnv(trajectory=str(PLAN), f_max_n=200.0, max_err_ee_m=1.0)
    _run_to_end(env, lambda e: a)
    force = 200.0 * a  # [N]
    parts = env.parts
    log = simulate(parts.robot, parts.trajectory, default_controller(parts.robot),
                   Constant(force, float(np.linalg.norm(force))))
    got = env.parts.loop.log()
    np.testing.assert_allclose(got.f_ext, log.f_ext, rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(got.q, log.q, atol=1e-9)
    np.testing.assert_allclose(got.tau_cmd, log.tau_cmd, atol=1e-6)


def test_torque_residual_cancelling_the_push_restores_the_undisturbed_run():
    """f is applied as J(q)ᵀ f at the EE point; a residual −J(q_k)ᵀ f at each 1 ms control step
    leaves the same net joint torque, so the run follows the undisturbed one."""
    force = np.array([30.0, -20.0, 15.0])  # [N]
    env = DisturbanceEnv(trajectory=str(PLAN), action_mode="torque", torque_accel_rad_s2=math.inf,
                         action_period_s=1e-3, disturbance=Constant(force, 1.0 * np.linalg.norm(
                             force)), max_err_ee_m=1.0)
    scale = env._actions.scale

    def cancel(e: DisturbanceEnv) -> np.ndarray:
        jac = e.parts.robot.ee_jacobian(e.parts.loop.data.qpos.copy(), full=True)  # (3, n)
        return -(jac.T @ force) / scale

    _run_to_end(env, cancel)
    parts = env.parts
    undisturbed = simulate(parts.robot, parts.trajectory, default_controller(parts.robot))
    pushed = simulate(parts.robot, parts.trajectory, default_controller(parts.robot),
                      Constant(force, float(np.linalg.norm(force))))
    got = env.parts.loop.log()
    assert np.abs(pushed.q - undisturbed.q).max() > 1e-4  # the push alone moves the arm
    np.testing.assert_allclose(got.q, undisturbed.q, atol=1e-8)
    np.testing.assert_allclose(got.f_ext, pushed.f_ext)


def test_observed_margins_are_the_logged_states_margins():
    """Each step's margins (info and observation) are those of the state it ends on: the log's
    batched ``state_margins`` of that row, and the LP radii at sampled rows."""
    env = DisturbanceEnv(trajectory=str(PLAN), disturbance="random", action_period_s=0.05,
                         max_err_ee_m=1.0)
    env.reset(seed=4)
    rows, seen = [], []
    rng = np.random.default_rng(1)
    while True:
        obs, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 3))
        rows.append(env.parts.loop.k)
        seen.append((info["margin_exact_n"], info["margin_pinv_n"]))
        assert obs["margin_exact_n"][0] == np.float32(info["margin_exact_n"])
        if terminated or truncated:
            break
    log, robot = env.parts.loop.log(), env.parts.robot
    rows, seen = np.array(rows[:-1]), np.array(seen[:-1])  # the last row is past the log
    np.testing.assert_allclose(seen[:, 0], log.margin_exact_n[rows], rtol=1e-12)
    np.testing.assert_allclose(seen[:, 1], log.margin_pinv_n[rows], rtol=1e-12)
    lim = robot.limits
    for i in (0, len(rows) // 2):
        J = robot.ee_jacobian(log.q[rows[i]])
        for j, method in enumerate(("exact", "pinv")):
            lp = largest_ball_lp(J, log.tau_required[rows[i]], lim.tau_min, lim.tau_max, method)
            assert seen[i, j] == pytest.approx(lp.radius_n, rel=1e-7)


def test_bad_actions_and_settings_are_one_line_errors():
    env = DisturbanceEnv(trajectory=str(PLAN))
    env.reset(seed=0)
    with pytest.raises(RfpSimError, match=r"shape \(3,\)"):
        env.step(np.zeros(7))
    with pytest.raises(RfpSimError, match="finite"):
        env.step(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(RfpSimError, match="unknown disturbance 'gust'; valid names: none, "):
        DisturbanceEnv(trajectory=str(PLAN), disturbance="gust")
    with pytest.raises(RfpSimError, match="unknown setting 'payload'; valid settings: "):
        DisturbanceEnv(trajectory=str(PLAN), payload=2.0)
    with pytest.raises(RfpSimError, match="does not exist"):
        DisturbanceEnv(trajectory="missing.npz")


def test_registration_is_lazy_and_rgb_frames_render_offscreen(tmp_path):
    """In a fresh process: ``import rfp_sim`` leaves gymnasium unimported, and ``make`` then
    finds the env; with MUJOCO_GL=egl a frame renders and the force arrow changes it; the
    episode's Rerun recording is written."""
    code = f"""
import sys
import numpy as np
import rfp_sim
assert "gymnasium" not in sys.modules
import gymnasium
env = gymnasium.make("{ENV_ID}", render_mode="rgb_array", trajectory={str(PLAN)!r},
                     action_period_s=0.5, record_dir={str(tmp_path)!r})
env.reset(seed=0)
quiet = env.render()
env.step(np.array([1.0, 0.0, 0.0]))
pushed = env.render()
*_, truncated, _ = env.step(np.zeros(3))
print(quiet.shape, quiet.dtype, int(quiet.std() > 1), int(np.any(quiet != pushed)), truncated)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "MUJOCO_GL": "egl"}, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["(360,", "480,", "3)", "uint8", "1", "1", "True"]
    assert (tmp_path / "episode_00001.rrd").stat().st_size > 0
    assert Trajectory.load(PLAN).duration == pytest.approx(1.0)


def test_a_plan_file_brings_its_own_robot(tmp_path, robot_of):
    """Without ``robot=`` an episode runs on the model the plan names (a bundled variant
    here): the zero-action episode is ``simulate`` on that model; a study takes it too."""
    from helpers.trajectories import min_jerk

    from rfp_sim.study.run_study import make_spec

    variant = robot_of("kuka_lwr4_isir")
    path = min_jerk(variant).save(tmp_path / "isir.npz")
    env = DisturbanceEnv(trajectory=str(path), max_err_ee_m=1.0)
    assert env.parts.robot.sha256 == variant.sha256
    _run_to_end(env, lambda e: np.zeros(3))
    log = simulate(variant, Trajectory.load(path), default_controller(variant))
    assert env.parts.loop.log().equal(log)
    with pytest.raises(RfpSimError, match="robot='kuka_lwr4_isir' in Python"):
        DisturbanceEnv(trajectory=str(path), robot="kuka_lwr4")
    spec = make_spec(trajectories=[path], disturbance="none")
    assert spec.trajectories[0].trajectory.meta.model_sha256 == variant.sha256
