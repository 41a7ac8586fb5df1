"""CPU cost per physics step of the one-arm ClosedLoop, for comparing two checkouts.

Uses only the API the loop has had on every branch (``ClosedLoop``, ``SimConfig``,
``Impulse``, ``default_controller``), so ``PYTHONPATH=<other checkout> python
benchmarks/one_arm_loop.py ROUNDS`` times that checkout's loop on the same runs; it prints one
JSON object: per case the best CPU time (``process_time``) over ROUNDS interleaved rounds, in
µs per physics step. :mod:`simulation` (``--compare-with``) runs it alternately under both
checkouts.

Cases (1000 steps of a 1 s min-jerk plan with the computed-torque controller):
``margins_push`` — margins on and the paper's impulse at every step (the issue's measure);
``margins`` — margins, no push; ``push`` — no margins, the impulse; ``neither``; and
``calls_of_10`` — margins and push in 100 calls of 10 steps (the environment's pattern).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable

import numpy as np

from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.profiles import Impulse
from rfp_sim.model.compose import DEFAULT_ROBOT
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim import ClosedLoop, SimConfig

STEPS = 1000


def min_jerk_plan(robot: Robot) -> Trajectory:
    """A min-jerk motion of all joints by 0.3 rad over 1 s, torques from inverse dynamics."""
    t = np.linspace(0.0, 1.0, 11)
    q0 = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.6, 0.0])[: robot.nq]
    s = t[:, None]
    q = q0 + 0.3 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    v = 0.3 * (30 * s**2 - 60 * s**3 + 30 * s**4) * np.ones(robot.nq)
    a = 0.3 * (60 * s - 180 * s**2 + 120 * s**3) * np.ones(robot.nq)
    tau = np.stack([robot.inverse_dynamics(q[k], v[k], a[k]) for k in range(10)])
    return Trajectory(t, q, v, tau, {"robot": robot.name, "joint_names": list(robot.joint_names)})


def cases(robot: Robot, traj: Trajectory) -> dict[str, Callable[[], None]]:
    """One function per case (module docstring), each a whole run from reset."""
    def loop(margins: bool, push: bool) -> ClosedLoop:
        controller = default_controller(robot)
        return ClosedLoop(robot, traj, controller, SimConfig(compute_margins=margins),
                          disturbance=Impulse(30.0, 120.0) if push else None)

    def run(closed: ClosedLoop, chunk: int) -> Callable[[], None]:
        def fn() -> None:
            closed.reset()
            for _ in range(STEPS // chunk):
                closed.step(steps=chunk)
        return fn

    return {"margins_push": run(loop(True, True), STEPS), "margins": run(loop(True, False), STEPS),
            "push": run(loop(False, True), STEPS), "neither": run(loop(False, False), STEPS),
            "calls_of_10": run(loop(True, True), 10)}


def _rounds(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rounds", nargs="?", type=_rounds, default=7,
                        help="interleaved rounds, best of them (default 7)")
    rounds = parser.parse_args().rounds
    robot = Robot.load(DEFAULT_ROBOT)
    fns = cases(robot, min_jerk_plan(robot))
    for fn in fns.values():
        fn()  # warm-up
    best = dict.fromkeys(fns, np.inf)
    for _ in range(rounds):
        for name, fn in fns.items():
            start = time.process_time()
            fn()
            best[name] = min(best[name], time.process_time() - start)
    print(json.dumps({"us_per_step": {k: 1e6 * v / STEPS for k, v in best.items()},
                      "load_average": os.getloadavg()[0]}))


if __name__ == "__main__":
    main()
