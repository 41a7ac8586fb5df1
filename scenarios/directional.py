"""A sustained push from one side: a force ramped in (raised cosine), held, optionally released."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from rfp_sim.options.disturbance import add_disturbance_options, draw_disturbance

if TYPE_CHECKING:
    import numpy as np

    from rfp_sim.disturbance.profiles import Disturbance

NAME = "directional"
HELP = "track a plan under a sustained force from one direction"


def add_options(p: argparse.ArgumentParser) -> None:
    add_disturbance_options(p, NAME)


def make_disturbance(args: argparse.Namespace, rng: np.random.Generator,
                     duration_s: float) -> Disturbance | None:
    return draw_disturbance(args, NAME, rng, duration_s)


if __name__ == "__main__":
    from rfp_sim.experiment.run import command_line

    sys.exit(command_line(sys.modules[__name__]))
