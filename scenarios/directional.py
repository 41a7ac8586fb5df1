"""A sustained push from one side: a force ramped in (raised cosine), held, optionally released."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from rfp_sim.cli import argtypes
from rfp_sim.disturbances import Disturbance, Step
from scenarios.options import add_direction_options, direction_arg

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
    direction = direction_arg(args)
    return Step(direction, args.magnitude, args.onset, args.rise, args.end)


if __name__ == "__main__":
    from scenarios.run import main

    sys.exit(main(sys.modules[__name__]))
