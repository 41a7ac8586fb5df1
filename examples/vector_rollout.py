"""A rollout of several ``rfp_sim/Disturbance-v0`` environments at once, as a learner collects
experience: ``gymnasium.make_vec`` (sync mode), flat observations, and the episode bookkeeping
gymnasium's default autoreset asks for.

Each sub-environment tracks the plan under random scripted pushes while the policy adds an EE
force (``force`` actions). The policy here is random but reads the flat observation the way a
learned one would: :func:`rfp_sim.env.observation_slices` names each key's slice
(``gymnasium.spaces.Dict`` sorts the keys, so the flat layout is alphabetical), and the
policy pushes harder when the exact margin is small.

Autoreset (``NEXT_STEP``, gymnasium's default): when a sub-environment's episode ends at one
``step``, the *next* ``step`` resets it — that call ignores its action, returns reward 0 and the
new episode's first observation. The loop below therefore skips those entries.

    python examples/vector_rollout.py                  # 4 environments, 400 steps each
    python examples/vector_rollout.py --traj plan.npz --envs 2 --steps 200
    python examples/vector_rollout.py --short          # a few seconds (CI)

``--short`` (or ``RFP_SIM_EXAMPLE_SHORT=1``) runs 2 environments for 2 short episodes each.
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
from typing import Any

import gymnasium
import numpy as np

import rfp_sim  # noqa: F401  (registers rfp_sim/Disturbance-v0)
from rfp_sim.env import observation_slices

MARGIN_SCALE_N = 200.0  # the policy's push grows as the exact margin falls below this


def policy(obs: np.ndarray, parts: dict[str, slice], rng: np.random.Generator) -> np.ndarray:
    """Actions (B, 3) for flat observations (B, D): a random direction, scaled up where the
    exact margin (its slice of the flat vector) is small."""
    margin = obs[:, parts["margin_exact_n"]]  # (B, 1) [N]
    strength = np.clip(1.0 - margin / MARGIN_SCALE_N, 0.1, 1.0)  # (B, 1)
    direction = rng.normal(size=(obs.shape[0], 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return (strength * direction).astype(np.float32)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--traj", help="plan file (.npz); default: the environment's g_E plan")
    parser.add_argument("--short", action="store_true",
                        default=os.environ.get("RFP_SIM_EXAMPLE_SHORT") == "1",
                        help="a few seconds: 2 environments, 2 short episodes each")
    parser.add_argument("--envs", type=int, default=4)
    parser.add_argument("--steps", type=int, default=400, help="vector steps")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    settings: dict[str, Any] = {"disturbance": "random", "f_max_n": 200.0}
    if args.traj is not None:
        settings["trajectory"] = args.traj
    num_envs, steps = args.envs, args.steps
    if args.short:
        num_envs = 2
        settings["action_period_s"] = 0.05  # 20 steps per 1 s plan
        steps = 2 * 20 + 1  # two episodes each, and the step that resets them

    envs = gymnasium.wrappers.vector.FlattenObservation(gymnasium.make_vec(
        "rfp_sim/Disturbance-v0", num_envs=num_envs, vectorization_mode="sync", **settings))
    parts = observation_slices(envs)
    size = gymnasium.spaces.flatdim(envs.single_observation_space)
    print(f"{num_envs} environments, flat observations of {size} values: "
          + ", ".join(f"{k} [{s.start}:{s.stop}]" for k, s in parts.items()))
    rng = np.random.default_rng(args.seed)
    obs, _ = envs.reset(seed=args.seed)
    returns = np.zeros(num_envs)
    lowest_margin = np.full(num_envs, np.inf)  # [N] per running episode
    resetting = np.zeros(num_envs, dtype=bool)  # this step resets these (NEXT_STEP)
    finished: list[tuple[float, float, str]] = []  # (return, lowest margin, how it ended)
    for _ in range(steps):
        obs, reward, terminated, truncated, info = envs.step(policy(obs, parts, rng))
        live = ~resetting
        returns[live] += reward[live]
        margin = obs[:, parts["margin_exact_n"]][:, 0]
        lowest_margin[live] = np.minimum(lowest_margin[live], margin[live])
        done = live & (terminated | truncated)
        for i in np.flatnonzero(done):
            end = "plan's end" if truncated[i] else str(info["failure_reason"][i])
            finished.append((float(returns[i]), float(lowest_margin[i]), end))
        returns[done], lowest_margin[done] = 0.0, np.inf
        resetting = done
    envs.close()

    if not finished:
        print("no episode finished; run more --steps")
        return 0
    ends = collections.Counter(end.split(":")[0] for *_, end in finished)
    rets = np.array([r for r, *_ in finished])
    print(f"{len(finished)} episodes: " + ", ".join(f"{n} {end}" for end, n in ends.items()))
    print(f"return: mean {rets.mean():.2f}, min {rets.min():.2f}, max {rets.max():.2f}")
    print(f"lowest exact margin seen in an episode: median "
          f"{np.median([m for _, m, _ in finished]):.1f} N")
    return 0


if __name__ == "__main__":
    sys.exit(main())
