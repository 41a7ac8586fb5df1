"""The reward ranks failure first (:mod:`rfp_sim.env.reward`), measured by a seeded random
search in the simulator: the disturber's best push makes the arm fail, and a corrector that
lets it fail early ranks below every one that keeps it on its path."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import gymnasium
import numpy as np

import rfp_sim  # noqa: F401  (registers rfp_sim/Disturbance-v0)
from rfp_sim.env.reward import STEP_PAY_BOUND
from rfp_sim.registration import ENV_ID

PLAN = Path(__file__).parent / "data" / "sim_reference_ge.npz"  # a g_E plan, 1 s
SAMPLES = 12


class Outcome(NamedTuple):
    ret: float  # the episode's return
    failed: bool
    steps: int


def _episode(env: gymnasium.Env, policy: Callable[[float], np.ndarray]) -> Outcome:
    """One episode of an open-loop policy a(t) (t [s] from the start)."""
    env.reset(seed=0)
    period = env.unwrapped.settings.action_period_s
    ret, n = 0.0, 0
    while True:
        *_, reward, terminated, truncated, info = env.step(
            policy(n * period).astype(np.float32))
        ret, n = ret + float(reward), n + 1
        if terminated or truncated:
            assert info["reward_terms"]["steps_forfeited"] == \
                (env.unwrapped.horizon_steps - n if terminated else 0)
            return Outcome(ret, bool(terminated), n)


def _square(amplitude: np.ndarray, period_s: float, start_s: float, width_s: float
            ) -> Callable[[float], np.ndarray]:
    """±amplitude, switching every half period, between start and start + width (0 else);
    an alternating push keeps the error up against the controller's integral action."""
    def policy(t: float) -> np.ndarray:
        if not start_s <= t < start_s + width_s:
            return np.zeros_like(amplitude)
        return amplitude if int((t - start_s) / (0.5 * period_s)) % 2 == 0 else -amplitude
    return policy


def test_the_disturbers_best_random_push_makes_the_arm_fail():
    """Force mode, pushes up to 1000 N: a sustained alternating push can keep the arm just
    short of failing for the whole plan; failing must still pay more."""
    env = gymnasium.make(ENV_ID, trajectory=str(PLAN), f_max_n=1000.0)
    rng = np.random.default_rng(0)
    outcomes = []
    for _ in range(SAMPLES):
        d = rng.normal(size=3)
        push = _square(rng.uniform(0.0, 1.0) * d / np.linalg.norm(d),
                       float(rng.choice([0.04, 0.08, 0.16])), float(rng.uniform(0.0, 0.5)),
                       float(rng.uniform(0.05, 1.0)))
        outcomes.append(_episode(env, push))
    env.close()
    survived = [o for o in outcomes if not o.failed]
    early = [o for o in outcomes if o.failed and o.steps <= env.unwrapped.horizon_steps // 2]
    assert survived and early  # the sample has both, else the test says nothing
    assert max(outcomes, key=lambda o: o.ret).failed
    assert max(o.ret for o in survived) < min(o.ret for o in early)
    # a survivor earns at most STEP_PAY_BOUND per step (EE error and saturation within bounds)
    assert max(o.ret for o in survived) <= STEP_PAY_BOUND * env.unwrapped.horizon_steps


def test_a_corrector_that_lets_the_arm_fail_early_ranks_below_every_survivor():
    """Torque mode with a strong residual (α = 3000 rad/s², where random alternating
    corrections can spin the wrist past the speed bound): failing early is not a way out of
    paying for the tracking error."""
    env = gymnasium.make(ENV_ID, trajectory=str(PLAN), action_mode="torque",
                         torque_accel_rad_s2=3000.0)
    rng = np.random.default_rng(0)
    outcomes = [_episode(env, _square(rng.uniform(-1.0, 1.0, 7), float(rng.uniform(0.02, 0.3)),
                                      0.0, 1.0)) for _ in range(SAMPLES)]
    env.close()
    survived = [o for o in outcomes if not o.failed]
    early = [o for o in outcomes if o.failed and o.steps <= env.unwrapped.horizon_steps // 2]
    assert survived and early
    assert max(o.ret for o in early) < min(o.ret for o in survived)
