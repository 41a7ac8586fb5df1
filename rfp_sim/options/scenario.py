"""Command-line options shared by the scenarios, and the parser of one scenario.

A scenario module defines ``NAME``, ``HELP``, ``add_options(parser)`` and
``make_disturbance(args, rng, duration_s) -> Disturbance``; :func:`build_parser` adds the
options every scenario has (input plan, robot, controller, outputs) to the scenario's own.
"""

from __future__ import annotations

import argparse
from types import ModuleType
from typing import TYPE_CHECKING

from rfp_sim.options import argtypes

if TYPE_CHECKING:
    from rfp_sim.recording import RecordingOptions


def add_common_options(p: argparse.ArgumentParser) -> None:
    from rfp_sim.model.compose import DEFAULT_ROBOT  # NumPy: after the command line started

    src = p.add_mutually_exclusive_group()
    src.add_argument("--traj", metavar="FILE", help="planned trajectory .npz to track")
    src.add_argument("--objective", default=None,
                     help="plan on the fly with this objective (gA..gF; default gE)")
    p.add_argument("--robot", default=None, metavar="NAME_OR_PATH",
                   help=f"robot (default: the plan's model with --traj, else {DEFAULT_ROBOT}); "
                        "with --traj only the plan's own model, unless --allow-other-robot")
    p.add_argument("--allow-other-robot", action="store_true",
                   help="track a --traj plan on a --robot it was not planned for (warns)")
    p.add_argument("--payload", type=argtypes.non_negative, default=None, metavar="KG",
                   help="payload mass at the EE [kg] (default: the plan's with --traj, else 0)")
    p.add_argument("--unknown-payload", action="store_true",
                   help="the controller's model leaves the payload out")
    p.add_argument("--seed", type=argtypes.seed, default=0,
                   help="random seed, an integer >= 0 (default 0)")
    p.add_argument("--rrd", metavar="FILE", help="write a Rerun recording")
    add_recording_options(p)
    p.add_argument("--metrics", metavar="FILE.json", help="write the summary as JSON")
    p.add_argument("--duration", type=argtypes.sim_duration, default=None, metavar="S",
                   help="simulated time [s], at most "
                        f"{argtypes.MAX_SIM_DURATION_S:g} (default: the trajectory's)")
    p.add_argument("--bandwidth", type=argtypes.positive, default=50.0, metavar="RAD_S",
                   help="controller bandwidth [rad/s] (default 50)")
    p.add_argument("--damping", type=argtypes.positive, default=1.0,
                   help="damping ratio (default 1)")
    p.add_argument("--no-integral", action="store_true", help="computed torque without ∫e")
    p.add_argument("--no-cache", action="store_true", help="plan again even if cached")


def add_recording_options(p: argparse.ArgumentParser) -> None:
    """``--record-hz`` and ``--force-scale``: how the recording draws its 3-D view."""
    p.add_argument("--record-hz", type=argtypes.positive, default=100.0, metavar="HZ",
                   help="rate of the recording's 3-D frames: links, force arrow, admissible set "
                        "[Hz] (default 100; the plotted series keep every step)")
    p.add_argument("--force-scale", type=argtypes.positive, default=0.25, metavar="MM_PER_N",
                   help="length of 1 N of the force arrow and the admissible set in the "
                        "recording's 3-D view [mm] (default 0.25)")


def recording_options(args: argparse.Namespace) -> RecordingOptions:
    """The :class:`~rfp_sim.recording.RecordingOptions` of :func:`add_recording_options`."""
    from rfp_sim.recording import RecordingOptions

    return RecordingOptions(record_hz=args.record_hz,
                            force_scale_m_per_n=1e-3 * args.force_scale)


def add_direction_options(p: argparse.ArgumentParser) -> None:
    """``--direction DEG`` (the side a push comes from) or ``--direction-vector X Y Z``."""
    group = p.add_mutually_exclusive_group()
    group.add_argument("--direction", type=argtypes.finite, default=0.0, metavar="DEG",
                       help="side the push comes from, about +z: 0 front, 90 left (default 0)")
    group.add_argument("--direction-vector", type=argtypes.finite, nargs=3,
                       metavar=("X", "Y", "Z"), help="force direction as a vector (instead of "
                       "--direction)")


def direction_arg(args: argparse.Namespace) -> float | list[float]:
    """The direction the options of :func:`add_direction_options` name: vector or angle."""
    return args.direction_vector if args.direction_vector else args.direction


def build_parser(scenario: ModuleType, parser: argparse.ArgumentParser | None = None
                 ) -> argparse.ArgumentParser:
    """The parser of ``python -m rfp_sim.scenarios.<name>`` (or ``parser``, filled in)."""
    p = parser or argtypes.Parser(prog=f"python -m rfp_sim.scenarios.{scenario.NAME}",
                                  description=scenario.HELP)
    add_common_options(p)
    scenario.add_options(p)
    return p
