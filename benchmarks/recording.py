"""Cost of a recorded run per simulated second, 1 s and 10 s runs measured side by side.

For a 1 s and a 10 s motion (the same min-jerk path, slowed ten times) under the paper's
impulse: ``simulate`` (margins on), ``encode_recording`` at the default 3-D rate and at 1 Hz
(the part that does not scale with ``--record-hz``), and the two together. Each is the best of
``--repeat`` interleaved rounds after a warm-up, in CPU time (``time.process_time``) and wall
time; the load average is recorded before and after. ``real_time_factor`` is simulated time
over the CPU time of simulate + record; the target is a recorded 10 s run at ≥ 50× real time.

    python benchmarks/recording.py --json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from one_arm_loop import min_jerk_plan

from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.profiles import Impulse
from rfp_sim.model.compose import DEFAULT_ROBOT
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.recording import RecordingOptions, RunRecord
from rfp_sim.recording.writer import encode_recording
from rfp_sim.sim import simulate

TARGET_REAL_TIME_FACTOR_10S = 50.0


def _slowed(robot: Robot, traj: Trajectory, factor: float) -> Trajectory:
    """``traj`` run ``factor`` times slower (velocities / factor, torques re-derived)."""
    v = traj.v / factor
    tau = np.stack([robot.inverse_dynamics(traj.q[k], v[k], np.zeros(robot.nq))
                    for k in range(len(traj.t) - 1)])
    return Trajectory(traj.t * factor, traj.q, v, tau, traj.meta)


def _timed(fn: Callable[[], object]) -> tuple[float, float]:
    cpu, wall = time.process_time(), time.perf_counter()
    fn()
    return time.process_time() - cpu, time.perf_counter() - wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--repeat", type=int, default=5, help="interleaved rounds (>= 1)")
    parser.add_argument("--robot", default=DEFAULT_ROBOT)
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error(f"--repeat must be >= 1, got {args.repeat}")
    load_before = os.getloadavg()
    robot = Robot.load(args.robot)
    controller = default_controller(robot)
    one = min_jerk_plan(robot)
    runs = {"1s": one, "10s": _slowed(robot, one, 10.0)}
    push = Impulse(0.0)
    logs = {name: simulate(robot, traj, controller, push) for name, traj in runs.items()}
    parts: dict[str, dict[str, Callable[[], object]]] = {
        name: {
            "simulate": lambda traj=traj: simulate(robot, traj, controller, push),
            "record": lambda name=name, traj=traj: encode_recording(
                robot, [RunRecord("bench", logs[name], traj)]),
            "record_1hz": lambda name=name, traj=traj: encode_recording(
                robot, [RunRecord("bench", logs[name], traj)],
                options=RecordingOptions(record_hz=1.0)),
        } for name, traj in runs.items()}
    for fns in parts.values():  # warm-up: imports, Rerun's first stream in a process
        for fn in fns.values():
            fn()
    best: dict[str, dict[str, list[float]]] = {
        name: {part: [np.inf, np.inf] for part in fns} for name, fns in parts.items()}
    for _ in range(args.repeat):  # interleaved rounds: a load change hits every part
        for name, fns in parts.items():
            for part, fn in fns.items():
                cpu, wall = _timed(fn)
                cell = best[name][part]
                cell[0], cell[1] = min(cell[0], cpu), min(cell[1], wall)
    result: dict[str, object] = {
        "robot": robot.name, "python": platform.python_version(), "repeat": args.repeat,
        "record_hz": RecordingOptions().record_hz,
        "load_average_1_5_15_min": {"start": list(load_before), "end": list(os.getloadavg())},
    }
    runs_out = {}
    for name, traj in runs.items():
        sim_s = float(traj.t[-1] - traj.t[0])
        cells = {part: {"cpu_s": c, "wall_s": w} for part, (c, w) in best[name].items()}
        total_cpu = best[name]["simulate"][0] + best[name]["record"][0]
        runs_out[name] = {
            "simulated_s": sim_s, **cells,
            "record_cpu_s_per_simulated_s": best[name]["record"][0] / sim_s,
            "record_fixed_cpu_s": best[name]["record_1hz"][0],
            "record_over_simulate_cpu": best[name]["record"][0] / best[name]["simulate"][0],
            "real_time_factor_cpu": sim_s / total_cpu}
    result["runs"] = runs_out
    factor = runs_out["10s"]["real_time_factor_cpu"]
    result["targets"] = {"recorded_10s_real_time_factor_min": TARGET_REAL_TIME_FACTOR_10S,
                         "recorded_10s_real_time_factor": factor,
                         "met": bool(factor >= TARGET_REAL_TIME_FACTOR_10S)}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    for name, row in runs_out.items():
        print(f"{name}: simulate {row['simulate']['cpu_s'] * 1e3:.0f} ms, record "
              f"{row['record']['cpu_s'] * 1e3:.0f} ms CPU ({row['record_fixed_cpu_s'] * 1e3:.0f} "
              f"ms at 1 Hz): {row['real_time_factor_cpu']:.1f}x real time")


if __name__ == "__main__":
    main()
