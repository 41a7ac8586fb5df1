"""Throughput of studies and the cost of the environment, measured side by side in one run.

(1) episodes per second and CPU seconds per episode of one study (a g_E plan under random
pushes, recording off; 64 episodes by default, in batches of ``--batch``) with 1 and 2 local
worker processes (the fastest of ``--repeat`` runs each, alternating) and on a 2-worker Dask
``LocalCluster`` (wall time including the pool or cluster start, and for Dask also from its
first to its last row), and the speed-up 1 → 2 workers; (2) episodes per CPU second of the
same study in this process for batch sizes 1 (each episode alone on its one-arm loop: the
study before batches), 8, 16 and 32, in interleaved
rounds (best and median of ``--repeat``), and of batch size 1 on the Python loop
(``RFP_SIM_KERNEL=0``: the study before batches and compiled steps), and the batched
throughput over both unbatched ones (the target is over the Python loop's);
(3) the environment's ``step`` against the bare :meth:`rfp_sim.sim.ClosedLoop.step` over the
same action period and force, per step. The machine's load average and the peak memory (max
RSS of this process and of its finished children) are recorded beside the numbers: other
processes on a shared machine skew the worker speed-up most.

    python benchmarks/study.py --json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))


from rfp_sim.env import DisturbanceEnv
from rfp_sim.study import episode, episode_batch, make_spec
from rfp_sim.study.backends import Backend, DaskBackend, LocalBackend
from rfp_sim.study.episode_batch import BATCH_SIZE

PLAN = Path(__file__).parents[1] / "tests" / "data" / "sim_reference_ge.npz"


def _cpu_s() -> float:
    """CPU time [s] of this process and of its children that have ended (pool workers)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _study_rate(backend: Backend, episodes: int, seed: int) -> dict[str, float]:
    """Episodes per second of wall time (the pool's or cluster's start included) and CPU
    seconds per episode (this process and its finished children: the pool's workers)."""
    spec = make_spec(trajectories=[PLAN], disturbance="random", episodes=episodes, seed=seed)
    tasks = spec.tasks()
    stamps: list[float] = []
    cpu, start = _cpu_s(), time.perf_counter()
    for _ in backend.results(tasks):
        stamps.append(time.perf_counter())
    wall = stamps[-1] - start
    cpu = _cpu_s() - cpu
    out = {"episodes": len(tasks), "wall_s": wall, "episodes_per_s": len(tasks) / wall,
           "cpu_s": cpu, "cpu_s_per_episode": cpu / len(tasks)}
    if len(stamps) > 2:
        out["episodes_per_s_after_first"] = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    return out


#: the case of _batch_sizes run on the Python loop (RFP_SIM_KERNEL=0), batch size 1
PYTHON_LOOP = "1_python_loop"


def _batch_sizes(sizes: list[int], episodes: int, repeat: int) -> dict[str, dict[str, float]]:
    """Episodes per CPU second (``process_time``, this process) of the study in batches of
    each size, and in batches of 1 on the Python loop (``RFP_SIM_KERNEL=0``: no compiled
    physics steps, each episode alone: the study before batches and the kernel), the cases
    interleaved in each of ``repeat`` rounds (alternating order) after one round that builds
    every case's loops (each case keeps its own built loops)."""
    spec = make_spec(trajectories=[PLAN], disturbance="random", episodes=episodes, seed=1)
    tasks = spec.tasks()
    cases: list[tuple[int, bool]] = [(size, False) for size in sizes] + [(1, True)]
    built = {case: ({}, {}) for case in cases}  # per case: the parts and loops it built

    def cpu_s(case: tuple[int, bool]) -> float:
        size, python = case
        episode._parts, episode_batch._loops = built[case]  # type: ignore[assignment]
        os.environ["RFP_SIM_KERNEL"] = "0" if python else "1"
        try:
            start = time.process_time()
            for _ in LocalBackend(1, size).results(tasks):
                pass
            return time.process_time() - start
        finally:
            del os.environ["RFP_SIM_KERNEL"]

    for case in cases:
        cpu_s(case)
    times: dict[tuple[int, bool], list[float]] = {case: [] for case in cases}
    for r in range(repeat):
        for case in cases if r % 2 == 0 else cases[::-1]:
            times[case].append(cpu_s(case))
    return {PYTHON_LOOP if python else str(size): {
        "episodes_per_cpu_s_best": len(tasks) / min(t),
        "episodes_per_cpu_s_median": len(tasks) / float(np.median(t))}
        for (size, python), t in times.items()}


def _one_and_two_workers(batch: int, episodes: int, rounds: int
                         ) -> tuple[dict[str, float], dict[str, float]]:
    """The study's rates with 1 and with 2 local workers, each the fastest (in wall time) of
    ``rounds`` runs taken in alternating order, so a change of the machine's load or a
    preempted pool falls on both; ``runs`` in each says how many were taken."""
    best: dict[int, dict[str, float]] = {}
    for r in range(rounds):
        for workers in (1, 2) if r % 2 == 0 else (2, 1):
            rate = _study_rate(LocalBackend(workers, batch), episodes, 1)
            if workers not in best or rate["wall_s"] < best[workers]["wall_s"]:
                best[workers] = rate
    for rate in best.values():
        rate["runs"] = rounds
    return best[1], best[2]


def _max_rss_mb() -> dict[str, float]:
    """Peak resident memory [MB] of this process and of its largest finished child."""
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return {"self": own / 1024, "largest_child": children / 1024}  # ru_maxrss is in KiB


def _env_overhead(repeat: int) -> dict[str, float]:
    """Env ``step`` against the bare ``ClosedLoop.step`` of the same action period and force.

    Each step call is timed; episodes alternate (bare, env) ``repeat`` times. ``env_over_bare``
    sums, per step index, the fastest of the repeats (a preempted call on a loaded machine
    does not count, a real cost is in every repeat); ``env_over_bare_whole_episode`` is the
    ratio of the fastest whole episodes."""
    env = DisturbanceEnv(trajectory=str(PLAN), action_period_s=0.01, max_err_ee_m=10.0)
    action = np.array([0.2, -0.1, 0.05])
    force = env._actions.force_world(action)
    loop, steps = env.parts.loop, env._steps_per_action
    count = loop.steps_planned // steps
    clock = time.perf_counter

    def bare() -> np.ndarray:
        out = np.empty(count)
        loop.reset(0)
        for i in range(count):
            start = clock()
            loop.step(force, None, steps)
            out[i] = clock() - start
        return out

    def wrapped() -> np.ndarray:
        out = np.empty(count)
        env.reset(seed=0)
        for i in range(count):
            start = clock()
            env.step(action)
            out[i] = clock() - start
        return out

    bare()
    wrapped()
    t_bare, t_env = [], []
    for _ in range(repeat):  # interleaved, so load changes hit both
        t_bare.append(bare())
        t_env.append(wrapped())
    b, e = np.min(t_bare, axis=0).sum(), np.min(t_env, axis=0).sum()
    b_whole, e_whole = min(x.sum() for x in t_bare), min(x.sum() for x in t_env)
    return {"action_period_s": 0.01, "steps_per_episode": count,
            "bare_us_per_step": float(1e6 * b / count), "env_us_per_step": float(1e6 * e / count),
            "env_over_bare": float(e / b),
            "env_over_bare_whole_episode": float(e_whole / b_whole)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--episodes", type=int, default=64)
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--batch", type=int, default=BATCH_SIZE,
                        help=f"episodes per batch of the studies (default {BATCH_SIZE})")
    args = parser.parse_args()
    if args.repeat < 1 or args.episodes < 1 or args.batch < 1:
        parser.error("--repeat, --episodes and --batch must be >= 1")
    load_before = os.getloadavg()
    env = _env_overhead(args.repeat)
    _study_rate(LocalBackend(1, args.batch), 4, 0)  # warm-up: first-use costs in this process
    # (imports, the loop's build) would otherwise count against the one-worker case only
    one, two = _one_and_two_workers(args.batch, args.episodes, args.repeat)
    dask = _study_rate(DaskBackend(local_workers=2, batch_size=args.batch), args.episodes, 1)
    sizes = sorted({1, 8, 16, 32, args.batch})
    rates = _batch_sizes(sizes, args.episodes, args.repeat)
    per_core = rates[str(args.batch)]["episodes_per_cpu_s_median"] / \
        rates["1"]["episodes_per_cpu_s_median"]
    per_core_python = rates[str(args.batch)]["episodes_per_cpu_s_median"] / \
        rates[PYTHON_LOOP]["episodes_per_cpu_s_median"]
    result = {
        "python": platform.python_version(), "cpus": os.cpu_count(),
        "load_average_1_5_15_min": {"start": list(load_before), "end": list(os.getloadavg())},
        "batch_size": args.batch,
        "study": {"local_1_worker": one, "local_2_workers": two, "dask_localcluster_2": dask,
                  "speedup_1_to_2_workers": two["episodes_per_s"] / one["episodes_per_s"]},
        "study_cpu_by_batch_size": {"episodes": args.episodes, "rounds": args.repeat,
                                    "by_batch_size": rates},
        "throughput_per_core_batched_over_unbatched": per_core,
        "throughput_per_core_over_python_loop_unbatched": per_core_python,
        "env_step": env,
        "max_rss_mb": _max_rss_mb(),
        "targets": {"speedup_1_to_2_workers_min": 1.8, "env_over_bare_max": 1.5,
                    "throughput_per_core_over_python_loop_unbatched_min": 3.0},
    }
    result["targets_met"] = {
        "speedup": result["study"]["speedup_1_to_2_workers"] >= 1.8,
        "env_over_bare": env["env_over_bare"] <= 1.5,
        "throughput_per_core": per_core_python >= 3.0,
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"study: {one['episodes_per_s']:.2f} ep/s (1 worker), {two['episodes_per_s']:.2f} "
          f"(2), {dask['episodes_per_s']:.2f} (Dask 2); speed-up "
          f"{result['study']['speedup_1_to_2_workers']:.2f}x")
    print(f"batches of {args.batch}: {per_core:.2f}x the episodes per CPU second of episodes "
          f"run alone, {per_core_python:.2f}x those on the Python loop (1 worker, medians)")
    print(f"env step {env['env_us_per_step']:.0f} us vs bare {env['bare_us_per_step']:.0f} us "
          f"({env['env_over_bare']:.2f}x)")


if __name__ == "__main__":
    main()
