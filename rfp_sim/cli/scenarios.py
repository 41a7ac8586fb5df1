"""``rfp-sim scenario <name>``: the closed-loop scenarios of the :mod:`rfp_sim.scenarios` package."""

from __future__ import annotations

import argparse
import importlib
from types import ModuleType

SCENARIOS = ("impulse", "directional", "random")


def register(sub: argparse._SubParsersAction) -> None:
    from rfp_sim.options.scenario import build_parser

    p = sub.add_parser("scenario", help="track a plan in MuJoCo under a disturbance")
    names = p.add_subparsers(dest="scenario", metavar="NAME", required=True)
    for name in SCENARIOS:
        module = importlib.import_module(f"rfp_sim.scenarios.{name}")
        sp = names.add_parser(name, help=module.HELP, description=module.HELP)
        build_parser(module, sp)
        sp.set_defaults(func=lambda args, m=module: _run(args, m))


def _run(args: argparse.Namespace, scenario: ModuleType) -> int:
    from rfp_sim.experiment.run import run

    return run(args, scenario)
