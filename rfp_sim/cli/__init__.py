"""The ``rfp-sim`` command line.

Each sub-command lives in its own module exposing ``register(subparsers)``, which adds a parser
whose ``func`` default takes the parsed arguments and returns an exit code. Any
:class:`~rfp_sim.errors.RfpSimError` becomes a one-line message on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Sequence

from rfp_sim.errors import RfpSimError, RfpSimWarning

# modules of rfp_sim.cli that each register one or more sub-commands, in help order
COMMAND_MODULES = ("models", "planning", "scenarios", "demo")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rfp-sim",
        description="Plan, track and push 7-DoF arm trajectories; measure their residual "
        "force polytope margins.",
    )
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


def one_line_warnings(prog: str) -> None:
    """Print each :class:`RfpSimWarning` as one line ``PROG: warning: MESSAGE`` on stderr."""
    def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
             file: object = None, line: str | None = None) -> None:
        print(f"{prog}: warning: {message}", file=sys.stderr)

    warnings.simplefilter("always", RfpSimWarning)
    warnings.showwarning = show


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    one_line_warnings(f"rfp-sim {args.command}")
    try:
        return int(args.func(args) or 0)
    except RfpSimError as e:
        print(f"rfp-sim {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rfp-sim {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
