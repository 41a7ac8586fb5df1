"""Real-time factor of a 1 s, 1 kHz closed-loop run, layer by layer.

(a) bare ``mj_step`` in a Python loop; (b) the runner with the computed-torque controller
(margins off); (c) + per-step margins (Jacobian and required torque in the loop, batched exact
and pinv balls, directional margins and admissibility after it); (d) + the paper's impulse and
a Rerun recording written to disk (scalar series at every step, the 3-D entities — links, EE
point, force arrow, admissible-set mesh and edges — at ``--record-hz``, default 100 Hz). Each
is the best of ``--repeat`` runs after warm-ups (one-time costs such as Rerun's first
``send_columns`` in a process are excluded); ``cost_vs_a`` is time / time(a).

``vector_env`` compares environment steps per CPU second of the native vector environment
(``vectorization_mode="vector_entry_point"``) with gymnasium's SyncVectorEnv over ``--arms``
single environments.

``--compare-with CHECKOUT`` adds ``k1_vs_other``: the one-arm loop's CPU cost per step here
and in another checkout (:mod:`one_arm_loop` in alternating processes), e.g. main's.

``batched`` compares, in CPU time (``time.process_time``, best of ``--repeat`` interleaved
rounds, with wall time beside it and the load average before and after), per arm-step with
margins and a push on every step (the paper's impulse, a different direction and peak per
arm): bare ``mj_step``; the one-arm :class:`~rfp_sim.sim.ClosedLoop`; a
:class:`~rfp_sim.sim.batch.BatchLoop` of ``--arms`` arms, stepping only and with its logs
(margins of every row), and the same batch stepping on the Python loop (``RFP_SIM_KERNEL=0``;
``compiled`` says whether the others ran the compiled physics steps); and each target with
``met``.

    python benchmarks/simulation.py --json [--compare-with /path/to/main]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
from one_arm_loop import min_jerk_plan
from timing import best_of, interleaved_cpu

from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.profiles import Impulse
from rfp_sim.model.compose import DEFAULT_ROBOT
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.recording import RecordingOptions, RunRecord, write_recording
from rfp_sim.sim import ClosedLoop, SimConfig, simulate
from rfp_sim.sim.batch import Arm, BatchLoop

STEPS, DT = 1000, 1e-3


def _batched(robot: Robot, traj: Trajectory, arms: int, rounds: int) -> dict[str, object]:
    """Per arm-step CPU cost of the one-arm loop and of a batch of ``arms`` (module doc)."""
    model = robot.mj_model

    def bare() -> None:
        data = mujoco.MjData(model)
        data.qpos[:] = traj.q[0]
        for _ in range(STEPS):
            mujoco.mj_step(model, data)

    pushes = [Impulse(360.0 * i / arms, 100.0 + 100.0 * i / arms) for i in range(arms)]
    one = ClosedLoop(robot, traj, default_controller(robot), disturbance=pushes[0])
    batch = BatchLoop([Arm(robot, traj, default_controller(robot), push) for push in pushes])
    os.environ["RFP_SIM_KERNEL"] = "0"  # the same batch on the Python loop, for the ratio
    try:
        python_batch = BatchLoop([Arm(robot, traj, default_controller(robot), push)
                                  for push in pushes])
    finally:
        del os.environ["RFP_SIM_KERNEL"]

    def one_step() -> None:
        one.reset()
        one.step(steps=STEPS)

    def one_log() -> None:
        one_step()
        one.log()

    def batch_step() -> None:
        batch.reset()
        batch.step(STEPS)

    def batch_log() -> None:
        batch_step()
        batch.logs()

    def python_step() -> None:
        python_batch.reset()
        python_batch.step(STEPS)

    fns = {"bare_mj_step": bare, "k1_step": one_step, "k1_with_log": one_log,
           f"k{arms}_step": batch_step, f"k{arms}_with_logs": batch_log,
           f"k{arms}_step_python_loop": python_step}
    arm_steps = {"bare_mj_step": STEPS, "k1_step": STEPS, "k1_with_log": STEPS,
                 f"k{arms}_step": STEPS * arms, f"k{arms}_with_logs": STEPS * arms,
                 f"k{arms}_step_python_loop": STEPS * arms}
    batch_log()
    one_log()  # warm-up
    load_before = os.getloadavg()
    best = interleaved_cpu(fns, rounds)
    base = best["bare_mj_step"]["cpu_s"] / STEPS
    rows = {name: {**row, "cpu_us_per_arm_step": 1e6 * row["cpu_s"] / arm_steps[name],
                   "cost_vs_bare_mj_step": row["cpu_s"] / arm_steps[name] / base}
            for name, row in best.items()}
    step_cost = rows[f"k{arms}_step"]["cost_vs_bare_mj_step"]
    log_cost = rows[f"k{arms}_with_logs"]["cost_vs_bare_mj_step"]
    return {
        "arms": arms, "rounds": rounds, "compiled": batch.compiled and one.batch.compiled,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(), "per_arm_step": rows,
        "targets": {
            f"k{arms}_step_cost_vs_bare_max": {"target": 2.0, "value": step_cost,
                                               "met": step_cost <= 2.0},
            f"k{arms}_with_logs_cost_vs_bare_max": {"target": 2.0, "value": log_cost,
                                                    "met": log_cost <= 2.0},
        },
        "notes": "CPU time, best of `rounds` interleaved rounds; margins on, the paper's "
                 "impulse (non-zero at every step) on every arm; *_with_logs adds the SimLogs "
                 "with the margins of every row; the K = 1 rows are the one-arm ClosedLoop; "
                 "`compiled`: the loops ran the compiled physics steps, and *_python_loop is "
                 "the same batch on the Python loop (RFP_SIM_KERNEL=0)",
    }


def _vector_env(traj: Trajectory, envs: int, rounds: int, steps: int = 100
                ) -> dict[str, object]:
    """Environment steps per CPU second of ``gymnasium.make_vec`` with the native vector
    environment and with SyncVectorEnv over ``envs`` single environments (same settings:
    this plan, random pushes, force actions; ``steps`` steps of random actions after a
    seeded reset, autoresets included), and what bounds their ratio, in the same rounds:

    - ``physics``: the native environment's batched loop alone stepping the same forces
      (no observation, reward, reset or bookkeeping), per sub-environment step that ran —
      the cost no native design avoids, so sync / physics is the largest ratio any native
      vector environment can reach (``native_vs_sync_ceiling``);
    - ``single``: ``envs`` single environments' own ``step`` calls in a Python loop (resets
      untimed), and ``single_bare``: their loops' ``ClosedLoop.step`` with the same forces,
      per step; sync − single is SyncVectorEnv's own cost per step. With the single step at
      1.5 × its bare step (``benchmarks/study.py``'s ``env_over_bare`` target) sync would
      cost sync − single + 1.5 · bare, and the ceiling would be that over physics
      (``native_vs_sync_ceiling_at_env_over_bare_1_5``)."""
    import gymnasium

    import rfp_sim  # noqa: F401  (registers the environment)
    from rfp_sim.env import DisturbanceEnv

    settings = {"trajectory": traj, "action_period_s": 0.01, "disturbance": "random"}
    made = {mode: gymnasium.make_vec("rfp_sim/Disturbance-v0", num_envs=envs,
                                     vectorization_mode=mode, **settings)
            for mode in ("vector_entry_point", "sync")}
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, (steps, envs, 3)).astype(np.float32)

    def rollout(env: gymnasium.vector.VectorEnv) -> Callable[[], None]:
        def run() -> None:
            env.reset(seed=0)
            for a in actions:
                env.step(a * env.single_action_space.high)
        return run

    native = made["vector_entry_point"].unwrapped
    action_map = native.envs[0].action_map
    forces = [action_map.force_world(np.clip(a.astype(float), -1.0, 1.0)) for a in actions]
    per_action = native.envs[0].steps_per_action
    singles = [DisturbanceEnv(**settings) for _ in range(envs)]
    ran: dict[str, int] = {}

    def physics() -> float:
        native.reset(seed=0)
        start, count = time.process_time(), 0
        for f in forces:
            count += int(np.sum(native.batch.step(per_action, f, None)))
        ran["physics"] = count
        return time.process_time() - start

    def single(bare: bool) -> float:
        spent, count = 0.0, 0
        for i, env in enumerate(singles):
            env.reset(seed=i)
            loop = env.parts.loop
            for a, f in zip(actions[:, i], forces, strict=True):
                start = time.process_time()
                if bare:
                    loop.step(f[i], None, per_action)
                    done = loop.current().stopped or loop.k >= loop.steps_planned
                else:
                    _, _, terminated, truncated, _ = env.step(a)
                    done = terminated or truncated
                spent += time.process_time() - start
                count += 1
                if done:
                    break
        ran["single_bare" if bare else "single"] = count
        return spent

    fns = {"native": rollout(made["vector_entry_point"]), "sync": rollout(made["sync"])}
    own = {"physics": physics, "single": lambda: single(False),
           "single_bare": lambda: single(True)}
    for fn in [*fns.values(), *own.values()]:
        fn()  # warm-up
    load_before = os.getloadavg()
    best = {name: {"cpu_s": np.inf, "wall_s": np.inf} for name in fns}
    best_own = dict.fromkeys(own, np.inf)
    for _ in range(rounds):  # interleaved: a change of load falls on every case
        for name, row in interleaved_cpu(fns, 1).items():
            best[name] = {k: min(best[name][k], v) for k, v in row.items()}
        for name, fn in own.items():
            best_own[name] = min(best_own[name], fn())
    rate = {name: envs * steps / row["cpu_s"] for name, row in best.items()}
    us = {name: 1e6 / r for name, r in rate.items()}  # CPU µs per sub-environment step
    us["physics"] = 1e6 * best_own["physics"] / (ran["physics"] / per_action)
    us["single"] = 1e6 * best_own["single"] / ran["single"]
    us["single_bare"] = 1e6 * best_own["single_bare"] / ran["single_bare"]
    speedup = rate["native"] / rate["sync"]
    sync_at_target = us["sync"] - us["single"] + 1.5 * us["single_bare"]
    for env in made.values():
        env.close()
    return {
        "num_envs": envs, "steps": steps, "rounds": rounds, "load_average_before": load_before,
        "load_average_after": os.getloadavg(), "cpu_s": best,
        "env_steps_per_cpu_s": rate, "native_vs_sync": speedup,
        "cpu_us_per_env_step": us,
        "native_over_physics": us["native"] / us["physics"],
        "native_vs_sync_ceiling": us["sync"] / us["physics"],
        "native_vs_sync_ceiling_at_env_over_bare_1_5": sync_at_target / us["physics"],
        "targets": {"native_vs_sync_min": {"target": 5.0, "value": speedup,
                                           "met": speedup >= 5.0}},
        "notes": "CPU time, best of `rounds` interleaved rounds; an env step is one sub-env "
                 "step (10 physics steps); cpu_us_per_env_step: physics is the native "
                 "batch's stepping alone, single and single_bare a single environment's step "
                 "and its loop's (see the function's docstring for the ceilings)",
    }


def _one_arm_vs(other: Path, processes: int, rounds: int) -> dict[str, object]:
    """The one-arm loop of this checkout against ``other``'s (a checkout's root):
    :mod:`one_arm_loop` in ``processes`` fresh interpreters per checkout, alternating, each
    the best of ``rounds``; per case the best over the processes and this / other."""
    this = Path(__file__).resolve().parents[1]
    worker = Path(__file__).resolve().parent / "one_arm_loop.py"
    best: dict[str, dict[str, float]] = {"this": {}, "other": {}}
    loads = []
    with tempfile.TemporaryDirectory() as cwd:  # no checkout on the path but PYTHONPATH's
        for _ in range(processes):
            for label, root in (("this", this), ("other", other)):
                env = {**os.environ, "PYTHONPATH": str(root)}
                out = subprocess.run([sys.executable, str(worker), str(rounds)], env=env,
                                     cwd=cwd, check=True, capture_output=True, text=True)
                row = json.loads(out.stdout)
                loads.append(row["load_average"])
                for case, us in row["us_per_step"].items():
                    best[label][case] = min(best[label].get(case, np.inf), us)
    ratio = {case: best["this"][case] / best["other"][case] for case in best["this"]}
    return {
        "other": str(other), "processes": processes, "rounds": rounds,
        "load_average_1min": [min(loads), max(loads)],
        "cpu_us_per_step": best, "this_vs_other": ratio,
        "targets": {f"{case}_this_vs_other_max": {"target": 1.0, "value": r, "met": r <= 1.0}
                    for case, r in ratio.items()},
        "notes": "separate processes per checkout, alternating; CPU time, best of all; on a "
                 "shared machine ratios within a few per cent of 1 are within the "
                 "measurement's resolution",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--robot", default=DEFAULT_ROBOT)
    parser.add_argument("--arms", type=int, default=16, help="arms of the batch (default 16)")
    parser.add_argument("--record-hz", type=float, default=RecordingOptions().record_hz,
                        help="rate of the recording's 3-D frames [Hz] (default 100)")
    parser.add_argument("--compare-with", type=Path, metavar="CHECKOUT",
                        help="another checkout's root: time its one-arm loop beside this one's "
                             "(one_arm_loop.py in alternating processes)")
    args = parser.parse_args()
    if args.compare_with is not None and not (args.compare_with / "rfp_sim").is_dir():
        parser.error(f"--compare-with: {args.compare_with} is not a checkout (no rfp_sim/)")
    options = RecordingOptions(record_hz=args.record_hz)

    robot = Robot.load(args.robot)
    traj = min_jerk_plan(robot)
    controller = default_controller(robot)
    model = robot.mj_model

    def bare() -> None:
        data = mujoco.MjData(model)
        data.qpos[:] = traj.q[0]
        for _ in range(STEPS):
            mujoco.mj_step(model, data)

    no_margins = SimConfig(compute_margins=False)
    impulse = Impulse(0.0)
    tmp = Path(tempfile.mkdtemp())

    def full() -> None:
        log = simulate(robot, traj, controller, impulse)
        write_recording(tmp / "bench.rrd", robot, [RunRecord("bench", log, traj)], options=options)

    pushed = simulate(robot, traj, controller, impulse)

    def record_only(opts: RecordingOptions = options) -> None:
        write_recording(tmp / "bench.rrd", robot, [RunRecord("bench", pushed, traj)],
                        options=opts)

    layers = {
        "a_bare_mj_step": bare,
        "b_controller": lambda: simulate(robot, traj, controller, None, no_margins),
        "c_margins": lambda: simulate(robot, traj, controller),
        "d_disturbance_recording": full,
    }
    simulate(robot, traj, controller)  # warm-up (imports, caches)
    record_only()  # warm-up: Rerun's first send_columns in a process costs ~12 ms once
    seconds = {name: best_of(fn, args.repeat) for name, fn in layers.items()}
    d_parts = {
        "simulate_with_impulse_s": best_of(
            lambda: simulate(robot, traj, controller, impulse), args.repeat),
        "write_recording_s": best_of(record_only, args.repeat),
        "write_recording_1hz_s": best_of(
            lambda: record_only(RecordingOptions(record_hz=1.0)), args.repeat)}
    frames = int(np.ceil(STEPS * DT * args.record_hz))
    d_parts["per_3d_frame_s"] = (d_parts["write_recording_s"]
                                 - d_parts["write_recording_1hz_s"]) / max(frames - 1, 1)
    d_parts["write_recording_vs_simulate"] = (d_parts["write_recording_s"]
                                              / d_parts["simulate_with_impulse_s"])
    base = seconds["a_bare_mj_step"]
    result = {
        "robot": robot.name, "steps": STEPS, "dt_s": DT, "sim_time_s": STEPS * DT,
        "repeat": args.repeat, "record_hz": args.record_hz,
        "python": platform.python_version(), "mujoco": mujoco.__version__,
        "layers": {name: {"wall_s": s, "real_time_factor": STEPS * DT / s,
                          "us_per_step": 1e6 * s / STEPS, "cost_vs_a": s / base}
                   for name, s in seconds.items()},
        "d_breakdown": d_parts,
        "notes": "each layer is the best of `repeat` runs after a warm-up run of the simulation "
                 "and of the recording, so one-time costs (imports, Rerun's first send_columns "
                 "in a process, ~12 ms) are excluded; d_breakdown times d's two parts alone, "
                 "and the recording with its 3-D frames at 1 Hz (the part that does not scale with "
                 "--record-hz) to give the cost per 3-D frame",
        "targets": {"d_real_time_factor_min": 50.0, "c_cost_vs_a_max": 4.0},
    }
    result["targets_met"] = {
        "d_real_time_factor": result["layers"]["d_disturbance_recording"]["real_time_factor"]
        >= 50.0,
        "c_cost_vs_a": result["layers"]["c_margins"]["cost_vs_a"] <= 4.0,
    }
    result["batched"] = _batched(robot, traj, args.arms, max(args.repeat, 3))
    result["vector_env"] = _vector_env(traj, args.arms, max(args.repeat, 3))
    if args.compare_with is not None:
        result["k1_vs_other"] = _one_arm_vs(args.compare_with, 3, max(args.repeat, 5))
    if args.json:
        print(json.dumps(result, indent=2))
        return
    for name, row in result["layers"].items():
        print(f"{name:<26} {row['real_time_factor']:8.1f}x real time  "
              f"{row['us_per_step']:7.2f} us/step  {row['cost_vs_a']:5.2f}x (a)")
    if "k1_vs_other" in result:
        for case, r in result["k1_vs_other"]["this_vs_other"].items():  # type: ignore[index]
            print(f"one-arm loop {case:<14} {r:5.3f}x the other checkout's")
    vector = result["vector_env"]
    print(f"vector env, {vector['num_envs']} envs: native "  # type: ignore[index]
          f"{vector['env_steps_per_cpu_s']['native']:.0f} env steps per CPU s, sync "  # type: ignore[index]
          f"{vector['env_steps_per_cpu_s']['sync']:.0f} ({vector['native_vs_sync']:.2f}x)")  # type: ignore[index]
    print(f"  physics alone {vector['cpu_us_per_env_step']['physics']:.1f} us per env step: "  # type: ignore[index]
          f"no native design exceeds {vector['native_vs_sync_ceiling']:.2f}x, "
          f"{vector['native_vs_sync_ceiling_at_env_over_bare_1_5']:.2f}x with env_over_bare "
          "at 1.5")
    for name, row in result["batched"]["per_arm_step"].items():  # type: ignore[index]
        print(f"{name:<26} {row['cpu_us_per_arm_step']:7.2f} us CPU per arm-step  "
              f"{row['cost_vs_bare_mj_step']:5.2f}x bare mj_step")


if __name__ == "__main__":
    main()
