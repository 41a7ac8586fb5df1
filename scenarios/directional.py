"""A sustained push from one side: a force ramped in (raised cosine), held, optionally released."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from rfp_sim.options import argtypes
from rfp_sim.options.scenario import add_direction_options, direction_arg

if TYPE_CHECKING:
    import numpy as np

    from rfp_sim.disturbance.profiles import Disturbance

NAME = "directional"
HELP = "track a plan under a sustained force from one direction"


def add_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--magnitude", type=argtypes.force_n, default=100.0, metavar="N",
                   help="force magnitude [N], >= 0: the direction options say where it points "
                        "(default 100)")
    add_direction_options(p)
    p.add_argument("--onset", type=argtypes.non_negative, default=0.2, metavar="S",
                   help="start [s]")
    p.add_argument("--rise", type=argtypes.non_negative, default=0.2, metavar="S",
                   help="ramp time [s]")
    p.add_argument("--end", type=argtypes.non_negative, default=float("inf"), metavar="S",
                   help="release [s] (default: held to the end)")


def make_disturbance(args: argparse.Namespace, rng: np.random.Generator,
                     duration_s: float) -> Disturbance:
    from rfp_sim.disturbance.profiles import Step

    direction = direction_arg(args)
    return Step(direction, args.magnitude, args.onset, args.rise, args.end)


if __name__ == "__main__":
    from rfp_sim.experiment.run import command_line

    sys.exit(command_line(sys.modules[__name__]))
