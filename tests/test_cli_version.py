"""``rfp-sim --version`` and ``python -m rfp_sim``, the same command line as ``rfp-sim``."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from rfp_sim.cli import main

REPO = Path(__file__).resolve().parents[1]


def _project_version() -> str:
    with open(REPO / "pyproject.toml", "rb") as f:
        return str(tomllib.load(f)["project"]["version"])


def test_version_is_the_projects_and_needs_no_command(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"rfp-sim {_project_version()}\n"


def test_python_m_rfp_sim_is_the_command_line(tmp_path):
    def run(*argv: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True,
                              cwd=tmp_path, timeout=120)

    version = run("rfp_sim", "--version")
    assert (version.returncode, version.stdout) == (0, f"rfp-sim {_project_version()}\n")
    ours, cli = run("rfp_sim", "--help"), run("rfp_sim.cli", "--help")
    assert ours.returncode == 0 and ours.stdout == cli.stdout
    assert ours.stdout.startswith("usage: rfp-sim ")
    bare = run("rfp_sim")
    assert bare.returncode == 2 and "Traceback" not in bare.stderr
    assert bare.stderr.strip().splitlines() == [
        "rfp-sim: error: the following arguments are required: COMMAND (see rfp-sim --help)"]
