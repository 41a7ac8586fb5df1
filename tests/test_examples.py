"""Each script in ``examples/`` runs in its short mode (what CI runs), in this process."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path
from types import ModuleType

import numpy as np

from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import motion_margins
from rfp_sim.plan.trajectory import Trajectory

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PLAN = Path(__file__).parent / "data" / "sim_reference_ge.npz"  # a g_E plan, 1 s


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_adversarial_push_search_short(capsys, monkeypatch):
    """The margin's weakest push is never below the plan's smallest exact margin (the ball
    radius, batched here over the same step mid-points): a push of peak F reaches at most F."""
    monkeypatch.setenv("RFP_SIM_EXAMPLE_SHORT", "1")
    assert _load("adversarial_push_search").main(["--traj", str(PLAN)]) == 0
    out = capsys.readouterr().out
    predicted = float(re.search(r"margin's weakest push: predicted ([\d.]+) N", out).group(1))
    measured = [float(x) for x in re.findall(r"measured onset ([\d.]+) N", out)]
    assert re.search(r"search: weakest saturating push [\d.]+ N along", out)
    assert len(measured) == 1 and measured[0] > 0
    traj = Trajectory.load(PLAN)
    robot = Robot.load("kuka_lwr4")  # the model the plan names (an older file: no hash)
    mids = traj.t[0] + 0.005 + 0.01 * np.arange(100)  # the 10 ms steps' mid-points [s]
    radius = motion_margins(traj, robot, mids)  # (100,) [N]
    assert predicted >= radius.min() * (1 - 1e-3)  # printed to 0.1 N


def test_vector_rollout_short(capsys):
    """Two environments for 2 × 20 steps and the step that resets them: at least two episodes
    each end (more if pushes make some fail)."""
    assert _load("vector_rollout").main(["--short", "--traj", str(PLAN)]) == 0
    out = capsys.readouterr().out
    episodes = int(re.search(r"^(\d+) episodes: ", out, re.MULTILINE).group(1))
    assert episodes >= 4
    assert "margin_exact_n [6:7]" in out  # the sorted flat layout, 7 joints
