r"""The weakest push that saturates a plan, found by a cross-entropy search, beside the margin.

An adversary pushes the end effector of ``rfp_sim/Disturbance-v0`` (``force`` actions) with a
raised-cosine bump of width ``PUSH_WIDTH_S``, peak F [N] along a unit direction û, peaking at
t_c [s]:

.. math:: f(t) = F\,\hat u\,p(t - t_c), \qquad
          p(s) = \tfrac12\bigl(1 + \cos(2\pi s / W)\bigr) \text{ for } |s| < W/2

For one (û, t_c) the smallest F that saturates the plan — some joint's command outside its
torque limits at some physics step, or the episode ending — is found by bisection in the
simulator. The cross-entropy method (numpy only) searches (û, t_c) for the smallest such F:
sample a population from a Gaussian, keep the elites with the weakest onsets, refit the
Gaussian to them, repeat.

The margin's prediction (:func:`predicted_onset_n`): at each instant the exact admissible set
{f : τ_min ≤ τ_req − Jᵀ f ≤ τ_max} of the planned state admits a force along û up to its
directional margin s*(û, t), so the push is predicted to saturate once F p(t − t_c) > s*(û, t)
somewhere in its window; the weakest predicted push is the smallest largest-ball radius of the
plan, along that instant's worst direction (:func:`predicted_weakest`). The prediction is
quasi-static; the example prints how far the measured onsets are from it.

    python examples/adversarial_push_search.py                  # the default g_E plan
    python examples/adversarial_push_search.py --traj plan.npz --generations 6
    python examples/adversarial_push_search.py --short          # a few seconds (CI)

``--short`` (or ``RFP_SIM_EXAMPLE_SHORT=1``) uses a small population, two generations and a
coarse bisection: the numbers it prints are rough.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from typing import NamedTuple

import gymnasium
import numpy as np

import rfp_sim  # noqa: F401  (registers rfp_sim/Disturbance-v0)
from rfp_sim.env import DisturbanceEnv
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Reference

PUSH_WIDTH_S = 0.2  # W: the push rises for 0.1 s to its peak and falls for 0.1 s
TAIL_S = 0.05  # simulated after the push, for a saturation the controller's lag delays
FIRST_GENERATION = 3  # the first generation is this many populations
SMOOTHING = 0.7  # share of the elites' mean and spread in the next Gaussian


# ---- the margin's prediction: the one place this example asks the polytope code ------------
def _exact_margin_n(robot: Robot, ref: Reference, direction: np.ndarray) -> float:
    """The exact directional margin s*(û, t) [N] of the reference state ``ref`` along the unit
    force ``direction`` (3,) [world]: M(q)a + h(q, v) against the torque limits."""
    from rfp_sim.polytope import directional_margin

    tau = robot.inverse_dynamics(ref.q, ref.v, ref.a)  # (n,) [N m]
    lim = robot.limits
    u = direction[list(robot.task_axes)]
    return float(directional_margin(robot.ee_jacobian(ref.q)[None], tau[None], lim.tau_min,
                                    lim.tau_max, u[None], "exact")[0])


def predicted_onset_n(env: DisturbanceEnv, direction: np.ndarray, times_s: np.ndarray,
                      profile: np.ndarray) -> float:
    """Predicted onset [N] of a push along ``direction`` (3,) with shape ``profile`` (K,) at
    plan times ``times_s`` (K,): min over the window of s*(û, t) / p(t)."""
    from rfp_sim.prediction import reference_at

    robot, traj = env.parts.robot, env.parts.trajectory
    best = math.inf
    for t, p in zip(times_s, profile, strict=True):
        if p > 1e-3:
            ref = reference_at(traj, float(traj.t[0] + t))
            best = min(best, _exact_margin_n(robot, ref, direction) / p)
    return best


def predicted_weakest(env: DisturbanceEnv, times_s: np.ndarray, windows: list[np.ndarray],
                      profiles: list[np.ndarray]) -> tuple[float, int, np.ndarray]:
    """The margin's weakest push among pushes ``windows[j]`` (step indices into ``times_s``)
    with shapes ``profiles[j]``: its predicted onset [N], its index j and direction (3,).

    min over û of min over the window of s*(û, t) / p(t) is min over the window of
    r(t) / p(t), r(t) = min over û of s*(û, t) the exact largest-ball radius (the admissible
    set contains 0), reached along that instant's worst direction.
    """
    from rfp_sim.prediction import reference_at, worst_direction

    robot, traj = env.parts.robot, env.parts.trajectory
    radius = np.empty(len(times_s))  # (K,) [N]
    worst = np.empty((len(times_s), 3))  # (K, 3)
    for k, t in enumerate(times_s):
        ref = reference_at(traj, float(traj.t[0] + t))
        worst[k] = worst_direction(robot, ref)
        radius[k] = _exact_margin_n(robot, ref, worst[k])
    found = (math.inf, -1, np.zeros(3))
    for j, (steps, profile) in enumerate(zip(windows, profiles, strict=True)):
        ratio = np.where(profile > 1e-3, radius[steps] / np.maximum(profile, 1e-3), np.inf)
        i = int(np.argmin(ratio))
        if ratio[i] < found[0]:
            found = (float(ratio[i]), j, worst[steps[i]])
    return found
# ---------------------------------------------------------------------------------------------


class Push(NamedTuple):
    direction: np.ndarray  # (3,) unit, world axes
    peak_time_s: float  # t_c, from the plan's start


def push_window(peak_time_s: float, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Environment steps (K,) a push peaking at ``peak_time_s`` [s] acts on, and its profile
    p (K,) at their mid-points (the force is held for a step)."""
    first = max(int((peak_time_s - 0.5 * PUSH_WIDTH_S) / period_s), 0)
    last = math.ceil((peak_time_s + 0.5 * PUSH_WIDTH_S) / period_s)
    steps = np.arange(first, last + 1)
    s = (steps + 0.5) * period_s - peak_time_s
    profile = np.where(np.abs(s) < 0.5 * PUSH_WIDTH_S,
                       0.5 * (1.0 + np.cos(2.0 * np.pi * s / PUSH_WIDTH_S)), 0.0)
    return steps, profile


class PushTester:
    """Runs one push through the environment and says whether it saturates the plan."""

    def __init__(self, env: gymnasium.Env, f_cap_n: float) -> None:
        self.env = env
        self.f_cap_n = f_cap_n  # the env's f_max_n: action = force / f_cap
        unwrapped = env.unwrapped
        assert isinstance(unwrapped, DisturbanceEnv)
        self.period_s = unwrapped.settings.action_period_s
        self.episodes = 0

    def window(self, push: Push) -> tuple[np.ndarray, np.ndarray]:
        """:func:`push_window` of ``push``."""
        return push_window(push.peak_time_s, self.period_s)

    def saturates(self, push: Push, peak_n: float) -> bool:
        """Whether ``peak_n`` [N] along the push saturates a joint (or ends the episode)."""
        self.episodes += 1
        steps, profile = self.window(push)
        shape = dict(zip(steps.tolist(), profile.tolist(), strict=True))
        end = int(steps[-1]) + math.ceil(TAIL_S / self.period_s)
        self.env.reset(seed=0)
        for k in range(end + 1):
            force = peak_n * shape.get(k, 0.0) * push.direction  # (3,) [N]
            *_, terminated, truncated, info = self.env.step(
                (force / self.f_cap_n).astype(np.float32))
            if terminated or info["saturated"].any():
                return True
            if truncated:
                return False
        return False

    def onset_n(self, push: Push, guess_n: float, rtol: float) -> float:
        """Smallest peak [N] that saturates, to ``rtol``, bisected from a bracket around
        ``guess_n``; inf when even the cap does not."""
        hi = min(1.25 * guess_n, self.f_cap_n) if math.isfinite(guess_n) else self.f_cap_n
        if self.saturates(push, hi):  # walk down until a peak holds (0 N always does)
            lo = 0.8 * hi
            while lo > 1e-3 * hi and self.saturates(push, lo):
                hi, lo = lo, 0.8 * lo
            lo = lo if lo > 1e-3 * hi else 0.0
        else:  # walk up to the cap
            lo = hi
            while not self.saturates(push, hi):
                if hi >= self.f_cap_n:
                    return math.inf
                lo, hi = hi, min(2.0 * hi, self.f_cap_n)
        while hi - lo > rtol * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if self.saturates(push, mid) else (mid, hi)
        return 0.5 * (lo + hi)


def cross_entropy_search(tester: PushTester, env: DisturbanceEnv, times: tuple[float, float],
                         *, population: int, elites: int, generations: int, rtol: float,
                         rng: np.random.Generator) -> tuple[Push, float]:
    """The weakest saturating push the search finds, and its onset [N]."""
    mean = np.array([0.0, 0.0, 0.0, 0.5 * (times[0] + times[1])])  # (û raw, t_c)
    std = np.array([1.0, 1.0, 1.0, 0.5 * (times[1] - times[0])])
    floor = np.array([0.1, 0.1, 0.1, 0.05])  # keeps the search from collapsing early
    best: tuple[Push, float] = (Push(np.array([1.0, 0.0, 0.0]), times[0]), math.inf)
    for generation in range(generations):
        # the first generation explores: FIRST_GENERATION × the population, peaks uniform in
        # time (the margin along a plan has several near-equal minima)
        count = population * (FIRST_GENERATION if generation == 0 else 1)
        samples = mean + std * rng.standard_normal((count, 4))  # (P, 4)
        if generation == 0:
            samples[:, 3] = rng.uniform(*times, size=count)
        scored = []
        for z in samples:
            direction = z[:3] / max(float(np.linalg.norm(z[:3])), 1e-12)
            push = Push(direction, float(np.clip(z[3], *times)))
            steps, profile = tester.window(push)
            guess = predicted_onset_n(env, direction, (steps + 0.5) * tester.period_s, profile)
            scored.append((tester.onset_n(push, guess, rtol), push))
        scored.sort(key=lambda item: item[0])
        top = scored[:elites]
        if top[0][0] < best[1]:
            best = (top[0][1], top[0][0])
        kept = np.array([[*push.direction, push.peak_time_s] for _, push in top])  # (E, 4)
        mean = SMOOTHING * kept.mean(axis=0) + (1.0 - SMOOTHING) * mean
        std = np.maximum(SMOOTHING * kept.std(axis=0) + (1.0 - SMOOTHING) * std, floor)
        print(f"generation {generation + 1}: weakest onset {top[0][0]:7.1f} N "
              f"(elites {top[0][0]:.1f} to {top[-1][0]:.1f} N), best so far {best[1]:.1f} N")
    return best


def _vector(u: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:+.3f}" for x in u) + ")"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--traj", help="plan file (.npz); default: the environment's g_E plan")
    parser.add_argument("--short", action="store_true",
                        default=os.environ.get("RFP_SIM_EXAMPLE_SHORT") == "1",
                        help="a few seconds: small population, coarse bisection")
    parser.add_argument("--generations", type=int, default=5)
    parser.add_argument("--population", type=int, default=12)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    population, elites, generations, rtol = (args.population, max(2, args.population // 4),
                                             args.generations, 0.02)
    if args.short:
        population, elites, generations, rtol = 4, 2, 2, 0.1

    settings = {} if args.traj is None else {"trajectory": args.traj}
    probe = gymnasium.make("rfp_sim/Disturbance-v0", **settings)
    plant = probe.unwrapped
    assert isinstance(plant, DisturbanceEnv)
    period = plant.settings.action_period_s
    duration = plant.parts.trajectory.duration
    # t_c range [s]: the whole push and its tail within the plan
    times = (0.5 * PUSH_WIDTH_S, duration - 0.5 * PUSH_WIDTH_S - TAIL_S - 2 * period)
    peaks = np.arange(times[0], times[1] + 1e-9, 0.5 * period)  # (J,) t_c of the scan
    shapes = [push_window(float(t), period) for t in peaks]
    mids = (np.arange(plant.horizon_steps) + 0.5) * period  # (K,) step mid-points [s]
    weakest_n, j, weakest_u = predicted_weakest(plant, mids, [w for w, _ in shapes],
                                                [p for _, p in shapes])
    weakest_t = float(peaks[j])
    probe.close()

    f_cap = 4.0 * weakest_n  # the action scale: pushes up to 4 × the weakest prediction
    env = gymnasium.make("rfp_sim/Disturbance-v0", f_max_n=f_cap, **settings)
    unwrapped = env.unwrapped
    assert isinstance(unwrapped, DisturbanceEnv)
    tester = PushTester(env, f_cap)
    if tester.saturates(Push(np.array([1.0, 0.0, 0.0]), times[0]), 0.0):
        print("the plan saturates without any push: nothing to search", file=sys.stderr)
        return 1
    print(f"plan: {unwrapped.parts.trajectory.meta.objective or 'file'} on "
          f"{unwrapped.parts.robot.name}, {duration:.2f} s; pushes {PUSH_WIDTH_S * 1e3:.0f} ms "
          f"wide, peaks in [{times[0]:.2f}, {times[1]:.2f}] s, up to {f_cap:.0f} N")
    push, onset = cross_entropy_search(
        tester, unwrapped, times, population=population, elites=elites,
        generations=generations, rtol=rtol, rng=np.random.default_rng(args.seed))
    at_weakest = Push(weakest_u, weakest_t)
    measured_weakest = tester.onset_n(at_weakest, weakest_n, rtol)
    env.close()
    if not math.isfinite(onset):
        print(f"the search found no push up to {f_cap:.0f} N that saturates the plan")
        return 0
    steps, profile = tester.window(push)
    predicted = predicted_onset_n(unwrapped, push.direction, (steps + 0.5) * period, profile)
    print(f"search: weakest saturating push {onset:.1f} N along {_vector(push.direction)}, "
          f"peak at {push.peak_time_s:.3f} s (measured: bisection to {rtol:.0%}; "
          f"{tester.episodes} episodes in all)")
    print(f"  the margin predicts {predicted:.1f} N for that push "
          f"({predicted / onset - 1:+.1%} against the measured onset)")
    print(f"margin's weakest push: predicted {weakest_n:.1f} N along {_vector(weakest_u)}, "
          f"peak at {weakest_t:.3f} s; measured onset {measured_weakest:.1f} N "
          f"({weakest_n / measured_weakest - 1:+.1%})")
    gap = onset / measured_weakest - 1.0
    if abs(gap) <= rtol:
        print(f"the search's weakest push and the margin's agree within the bisection's "
              f"{rtol:.0%} ({gap:+.1%})")
    elif gap < 0:
        print(f"the search found a push {-gap:.1%} weaker than the margin's weakest push")
    else:
        print(f"the margin's weakest push is {gap:.1%} weaker than the search's best: more "
              f"generations or a larger population would find it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
