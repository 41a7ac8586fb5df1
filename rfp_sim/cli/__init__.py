"""The ``rfp-sim`` command line (also ``python -m rfp_sim``; ``--version`` prints the version).

Each sub-command lives in its own module exposing ``register(subparsers)``, which adds a parser
whose ``func`` default takes the parsed arguments and returns an exit code. Any
:class:`~rfp_sim.errors.RfpSimError` becomes a one-line message on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from rfp_sim import __version__
from rfp_sim.options.argtypes import Parser
from rfp_sim.process.command_line import start_command_line
from rfp_sim.process.interrupts import guarded, set_prog

# modules of rfp_sim.cli that each register one or more sub-commands, in help order
COMMAND_MODULES = ("robots", "planning", "torques", "onset", "scenarios", "demo", "study",
                   "reproduce")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="rfp-sim",
        description="Plan, track and push 7-DoF arm trajectories; measure their residual "
        "force polytope margins.",
    )
    parser.add_argument("--version", action="version", version=f"rfp-sim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"rfp_sim.cli.{name}")
        except ModuleNotFoundError as e:
            if e.name != f"rfp_sim.cli.{name}":
                raise
            continue  # a command group not built yet
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse and run one sub-command; errors and signals end in one line
    (rfp_sim.process.interrupts). Callable in-process (it installs no signal handler); the
    ``rfp-sim`` program is :func:`entry_point`."""
    def command() -> int:
        parser = build_parser()
        args, extra = parser.parse_known_args(argv)
        set_prog(f"rfp-sim {args.command}")
        if extra:  # named by the sub-command that does not know them, not by rfp-sim
            sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
            sub.choices[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
        return int(args.func(args) or 0)

    return guarded("rfp-sim", command)


def entry_point() -> int:
    """The ``rfp-sim`` program: :func:`~rfp_sim.process.command_line.start_command_line`, then
    :func:`main`; the sub-commands' modules, and NumPy with them, are imported after it."""
    start_command_line("rfp-sim")
    return main()


if __name__ == "__main__":
    sys.exit(entry_point())
