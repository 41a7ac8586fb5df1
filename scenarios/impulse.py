"""The paper's impulse (§7.3, Fig. 9): f(t) = f_peak·exp(−(t − 0.5)²/0.02) at the EE."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from rfp_sim.options import argtypes
from rfp_sim.options.scenario import add_direction_options, direction_arg

if TYPE_CHECKING:
    import numpy as np

    from rfp_sim.disturbance.profiles import Disturbance

NAME = "impulse"
HELP = "track a plan while the paper's Gaussian impulse pushes the end-effector"


def add_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--peak", type=argtypes.force_n, default=350.0, metavar="N",
                   help="peak force [N], >= 0: the direction options say where it points "
                        "(default 350, impulse 87.73 N s)")
    add_direction_options(p)
    p.add_argument("--center", type=argtypes.non_negative, default=0.5, metavar="S",
                   help="peak time [s]")
    p.add_argument("--width", type=argtypes.positive, default=0.02, metavar="S2",
                   help="width [s²]")


def make_disturbance(args: argparse.Namespace, rng: np.random.Generator,
                     duration_s: float) -> Disturbance:
    from rfp_sim.disturbance.profiles import Impulse

    direction = direction_arg(args)
    return Impulse(direction, args.peak, args.center, args.width)


if __name__ == "__main__":
    from rfp_sim.experiment.run import command_line

    sys.exit(command_line(sys.modules[__name__]))
