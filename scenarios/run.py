"""One scenario from parsed options to exit code; the entry point of
``python -m scenarios.<name>``, which behaves as ``rfp-sim scenario <name>``.

The simulator, controllers and planners are imported by :func:`run`, after the options are
parsed, so ``--help`` and a bad option answer at once.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from types import ModuleType

import numpy as np

from rfp_sim.fileio import check_outputs
from rfp_sim.interrupts import guarded
from scenarios.options import build_parser, recording_options


def run(args: argparse.Namespace, scenario: ModuleType) -> int:
    """Check the outputs, load or plan, simulate under the scenario's disturbance, report."""
    from rfp_sim.sim import SimConfig, simulate
    from scenarios.inputs import DEFAULT_OBJECTIVE, load_inputs, make_controller
    from scenarios.outputs import Run, write_outputs

    check_outputs({"--metrics": args.metrics, "--rrd": args.rrd},
                  {"--traj": args.traj, "--robot": args.robot})
    robot, traj = load_inputs(args)
    controller = make_controller(args, robot)
    config = SimConfig(duration_s=args.duration)
    rng = np.random.default_rng(args.seed)
    duration = args.duration if args.duration is not None else traj.duration
    disturbance = scenario.make_disturbance(args, rng, duration)
    log = simulate(robot, traj, controller, disturbance, config)
    context = {"scenario": scenario.NAME, "robot": robot.name, "payload_kg": robot.payload_kg,
               "trajectory": args.traj or f"planned:{args.objective or DEFAULT_OBJECTIVE}",
               "objective": traj.meta.objective, "seed": args.seed}
    return write_outputs(robot, [Run(scenario.NAME, log, traj)], context,
                         metrics=args.metrics, rrd=args.rrd, recording=recording_options(args))


def main(scenario: ModuleType, argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m scenarios.<name>``: one line for any error or signal."""
    return guarded(scenario.NAME, lambda: run(build_parser(scenario).parse_args(argv),
                                              scenario))
