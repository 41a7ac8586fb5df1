"""Every command and Python snippet shown in the README and docs/ is valid as written.

Each ``rfp-sim …`` line of a ``bash`` block is parsed by the real command-line parser (no
command runs, so the check is cheap and does not depend on plans or files); each
``python -m rfp_sim.scenarios.<name>`` line by that scenario's parser; each ``python PATH`` names a
script that exists and accepts the flags shown; each ``python`` block compiles and every name
it imports exists. Comments (``# …``) and shell continuations are handled as a shell would.
"""

from __future__ import annotations

import ast
import importlib
import re
import shlex
from pathlib import Path

import pytest

from rfp_sim.cli import build_parser
from rfp_sim.options.argtypes import UsageError

ROOT = Path(__file__).parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```", re.M | re.S)


def _blocks(language: str) -> list[tuple[str, str]]:
    out = []
    for page in PAGES:
        for lang, body in BLOCK.findall(page.read_text()):
            if lang == language:
                out.append((page.relative_to(ROOT).as_posix(), body))
    return out


def _commands() -> list[tuple[str, list[str]]]:
    """(page, argv) of every command line in the bash blocks, split at ``&&`` and ``|``."""
    found = []
    for page, body in _blocks("bash"):
        for line in body.replace("\\\n", " ").splitlines():
            for part in re.split(r"&&|\|", line):
                argv = shlex.split(part, comments=True)
                if argv:
                    found.append((page, argv))
    return found


COMMANDS = _commands()


def _ids(items: list[tuple[str, list[str]]]) -> list[str]:
    return [f"{page}:{' '.join(argv)[:60]}" for page, argv in items]


RFP_SIM = [(p, a) for p, a in COMMANDS if a[0] == "rfp-sim"]
SCENARIO = [(p, a) for p, a in COMMANDS if a[:2] == ["python", "-m"] and
            a[2].startswith("rfp_sim.scenarios.")]
SCRIPTS = [(p, a) for p, a in COMMANDS if a[0] in ("python", "python3") and len(a) > 1 and
           a[1].endswith(".py")]


def test_the_pages_show_commands():
    assert len(RFP_SIM) >= 10 and SCENARIO  # the collection itself works


@pytest.mark.parametrize(("page", "argv"), RFP_SIM, ids=_ids(RFP_SIM))
def test_rfp_sim_commands_parse(page, argv):
    try:
        build_parser().parse_args(argv[1:])
    except (SystemExit, UsageError) as e:  # argparse's error (or --help) exit
        pytest.fail(f"{page}: `{' '.join(argv)}` does not parse: {e}")


@pytest.mark.parametrize(("page", "argv"), SCENARIO, ids=_ids(SCENARIO))
def test_scenario_commands_parse(page, argv):
    from rfp_sim.options.scenario import build_parser as scenario_parser

    module = importlib.import_module(argv[2])
    try:
        scenario_parser(module).parse_args(argv[3:])
    except (SystemExit, UsageError) as e:
        pytest.fail(f"{page}: `{' '.join(argv)}` does not parse: {e}")


@pytest.mark.parametrize(("page", "argv"), SCRIPTS, ids=_ids(SCRIPTS))
def test_scripts_exist_and_take_the_flags_shown(page, argv):
    script = ROOT / argv[1]
    assert script.is_file(), f"{page}: {argv[1]} does not exist"
    source = script.read_text()
    for flag in (a.split("=")[0] for a in argv[2:] if a.startswith("--")):
        assert f'"{flag}"' in source, f"{page}: {argv[1]} has no option {flag}"


PYTHON = _blocks("python")


@pytest.mark.parametrize(("page", "code"), PYTHON,
                         ids=[f"{p}:{i}" for i, (p, _) in enumerate(PYTHON)])
def test_python_snippets_compile_and_import(page, code):
    tree = ast.parse(code, filename=page)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            module = importlib.import_module(node.module)
            for alias in node.names:
                assert hasattr(module, alias.name) or importlib.util.find_spec(
                    f"{node.module}.{alias.name}") is not None, \
                    f"{page}: {node.module} has no {alias.name}"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                importlib.import_module(alias.name)
