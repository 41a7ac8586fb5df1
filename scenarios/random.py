"""Random pushes (direction, magnitude, onset, duration) plus band-limited force noise."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from rfp_sim.options import argtypes

if TYPE_CHECKING:
    import numpy as np

    from rfp_sim.disturbance.profiles import Disturbance

NAME = "random"
HELP = "track a plan under random pushes and band-limited noise (deterministic per --seed)"


def add_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--pushes", type=argtypes.pushes, default=3,
                   help=f"number of pushes, 0 to {argtypes.MAX_PUSHES} (default 3)")
    p.add_argument("--peak-range", type=argtypes.force_n, nargs=2, default=(20.0, 150.0),
                   action=argtypes.OrderedRange, metavar=("MIN", "MAX"),
                   help="range of each push's peak [N]; overlapping pushes add (default 20 150)")
    p.add_argument("--push-duration", type=argtypes.positive, nargs=2, default=(0.05, 0.3),
                   action=argtypes.OrderedRange, metavar=("MIN", "MAX"),
                   help="push duration range [s] (default 0.05 0.3)")
    p.add_argument("--horizontal", action="store_true", help="pushes in the horizontal plane")
    p.add_argument("--noise-std", type=argtypes.non_negative, default=5.0, metavar="N",
                   help="noise standard deviation per axis [N] (default 5; 0 = none)")
    p.add_argument("--noise-cutoff", type=argtypes.positive, default=10.0, metavar="HZ",
                   help="noise low-pass cutoff [Hz] (default 10)")


def make_disturbance(args: argparse.Namespace, rng: np.random.Generator,
                     duration_s: float) -> Disturbance:
    from rfp_sim.disturbance.profiles import Noise, RandomPushes

    pushes = RandomPushes.draw(rng, args.pushes, window_s=(0.0, duration_s),
                               peak_per_push_n=tuple(args.peak_range),
                               duration_range_s=tuple(args.push_duration),
                               horizontal=args.horizontal)
    if args.noise_std <= 0:
        return pushes
    noise = Noise.draw(rng, std_n=args.noise_std, cutoff_hz=args.noise_cutoff,
                       duration_s=duration_s)
    return pushes + noise


if __name__ == "__main__":
    from rfp_sim.experiment.run import command_line

    sys.exit(command_line(sys.modules[__name__]))
