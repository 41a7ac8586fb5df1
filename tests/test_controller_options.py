"""The controller options (``--bandwidth``, ``--damping``, ``--no-integral``) are one set: the
same help, bounds and defaults in every command that tracks a plan, the defaults those of
``default_controller``, and a bad value one line on stderr with exit code 2."""

from __future__ import annotations

import argparse
import inspect
from pathlib import Path

import pytest

from rfp_sim.cli import build_parser
from rfp_sim.cli import main as cli_main
from rfp_sim.controllers import default_controller

PLAN = Path(__file__).parent / "data" / "sim_reference_ge.npz"
OPTIONS = ("--bandwidth", "--damping", "--no-integral")
#: argv before the controller options of each command that has them.
COMMANDS = {"onset": ["onset", str(PLAN)],
            "study": ["study", "--traj", str(PLAN), "--disturbance", "impulse", "--quiet"],
            "scenario": ["scenario", "impulse", "--traj", str(PLAN)]}


def _subparser(parser: argparse.ArgumentParser, path: list[str]) -> argparse.ArgumentParser:
    for name in path:
        (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        parser = sub.choices[name]
    return parser


def _options(path: list[str]) -> dict[str, tuple]:
    parser = _subparser(build_parser(), path)
    return {a.option_strings[0]: (a.help, a.default, a.type, a.metavar) for a in parser._actions
            if a.option_strings and a.option_strings[0] in OPTIONS}


def test_every_command_declares_the_same_controller_options():
    onset = _options(["onset"])
    assert set(onset) == set(OPTIONS)
    assert _options(["study"]) == onset
    assert _options(["scenario", "impulse"]) == onset
    defaults = inspect.signature(default_controller).parameters
    assert onset["--bandwidth"][1] == defaults["bandwidth_rad_s"].default
    assert onset["--damping"][1] == defaults["damping"].default


@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize(("option", "value", "words"), [
    ("--bandwidth", "-1", "must be a positive number"),
    ("--damping", "0", "must be a positive number"),
    ("--bandwidth", "nan", "must be a finite number")])
def test_a_bad_controller_option_is_one_line_and_exit_2(command, option, value, words,
                                                        tmp_path, capsys):
    argv = [*COMMANDS[command], "--out" if command == "study" else "--metrics",
            str(tmp_path / "out"), option, value]
    if command == "onset":
        argv = argv[:2] + argv[4:]  # onset writes nothing
    try:
        code = cli_main(argv)
    except SystemExit as stop:
        code = stop.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert f"{option}: {words}, got {value!r}" in err[0]
    assert not (tmp_path / "out").exists()
