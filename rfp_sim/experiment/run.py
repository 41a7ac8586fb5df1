"""One scenario from parsed options to exit code; the entry point of
``python -m rfp_sim.scenarios.<name>``, which behaves as ``rfp-sim scenario <name>``.

The simulator, controllers and planners are imported by :func:`run`, after the options are
parsed, so ``--help`` and a bad option answer at once.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from types import ModuleType

from rfp_sim.process.command_line import start_command_line
from rfp_sim.process.interrupts import guarded


def run(args: argparse.Namespace, scenario: ModuleType) -> int:
    """Check the outputs, load or plan, simulate under the scenario's disturbance, report."""
    import numpy as np

    from rfp_sim.experiment.inputs import load_inputs, make_controller
    from rfp_sim.experiment.outputs import Run, write_outputs
    from rfp_sim.options.scenario import recording_options
    from rfp_sim.plan.tracked import DEFAULT_OBJECTIVE
    from rfp_sim.process.files import check_outputs
    from rfp_sim.sim import SimConfig, simulate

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
    """Parse ``argv`` and run the scenario: one line for any error or signal. Callable
    in-process (it installs no signal handler); ``python -m rfp_sim.scenarios.<name>`` is
    :func:`command_line`."""
    from rfp_sim.options.scenario import build_parser

    return guarded(scenario.NAME, lambda: run(build_parser(scenario).parse_args(argv),
                                              scenario))


def command_line(scenario: ModuleType) -> int:
    """``python -m rfp_sim.scenarios.<name>``: :func:`~rfp_sim.process.command_line.start_command_line`
    before NumPy loads, then :func:`main` on ``sys.argv``."""
    start_command_line(scenario.NAME)
    return main(scenario)
