"""`rfp-sim plan` and `rfp-sim margins` end to end: outputs, the trapezoidal transcription,
infeasible requests, failed plans kept on request, live progress."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rfp_sim.cli import main
from rfp_sim.plan.trajectory import Trajectory


def test_plan_and_margins_cli(tmp_path, capsys):
    out = tmp_path / "ge.npz"
    assert main(["plan", "--objective", "gE", "--intervals", "6", "--out", str(out), "--json"]) == 0
    meta = json.loads(capsys.readouterr().out)
    assert meta["objective"] == "gE" and meta["status"] == "Solve_Succeeded"
    traj = Trajectory.load(out)
    assert traj.num_nodes == 7 and traj.meta.polytope == "exact"
    assert main(["margins", str(out), "--json"]) == 0
    margins = json.loads(capsys.readouterr().out)
    assert len(margins["margin_n"]) == 7 and margins["integrator"] == "trapezoidal"
    # the default trapezoidal plan bounds both one-sided margins at every node
    sides = np.minimum(margins["margin_before_n"], margins["margin_after_n"])
    assert float(np.sum(sides)) == pytest.approx(meta["objective_value"], rel=1e-6)
    # the nodes are points of the motion; between them it dips a little lower (trapezoidal)
    node_min = float(np.min(sides))
    assert 0.98 * node_min <= margins["motion_min_margin_n"] <= node_min * (1 + 1e-9)


def test_trapezoidal_cli_plan_is_its_own_motion(tmp_path, capsys):
    """--integrator trapezoidal --no-one-sided: q_{k+1} − q_k = h (v_k + v_{k+1})/2 at every
    node; the smoothing tie-break reports the plan's objective: the sum of its margins."""
    out = tmp_path / "ge.npz"
    assert main(["plan", "--objective", "gE", "--intervals", "6", "--integrator", "trapezoidal",
                 "--no-one-sided",
                 "--smoothing", "0.05", "--out", str(out), "--json"]) == 0
    meta = json.loads(capsys.readouterr().out)
    assert meta["integrator"] == "trapezoidal" and meta["smoothing"] == 0.05
    traj = Trajectory.load(out)
    h = np.diff(traj.t)[:, None]
    np.testing.assert_allclose(np.diff(traj.q, axis=0), h * (traj.v[1:] + traj.v[:-1]) / 2,
                               atol=1e-8)
    assert main(["margins", str(out), "--json"]) == 0
    margins = json.loads(capsys.readouterr().out)
    assert sum(margins["margin_n"]) == pytest.approx(meta["objective_value"], rel=1e-6)
    assert main(["plan", "--objective", "gA", "--integrator", "rk4", "--out", str(out)]) == 2
    assert "argument --integrator: invalid choice: 'rk4'" in capsys.readouterr().err


@pytest.mark.parametrize("args", [
    ["--board-half-size", "2", "1", "--end", "1.9", "0"],  # p_F out of reach
    ["--board-center", "2.5", "0", "0.45"],  # the whole rectangle out of reach
    ["--torque-scale", "0.05"],  # torque bounds that cannot hold the arm against gravity
    ["--velocity-scale", "0.02"],  # velocity bounds too tight for the stroke in 1 s
])
def test_infeasible_requests_exit_nonzero_and_write_nothing(tmp_path, capsys, args):
    out = tmp_path / "never.npz"
    assert main(["plan", "--objective", "gA", "--intervals", "6", "--out", str(out), *args]) != 0
    err = capsys.readouterr().err
    assert "status" in err and "Infeasible" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_keep_failed_writes_a_marked_trajectory(tmp_path):
    out = tmp_path / "failed.npz"
    code = main(["plan", "--objective", "gA", "--intervals", "4", "--torque-scale", "0.05",
                 "--keep-failed", "--out", str(out)])
    assert code != 0 and Trajectory.load(out).failed


def test_verbose_progress_reports_the_papers_objective(tmp_path, capsys):
    """One line per iteration; the last objective is the reported value (Σ radii [N])."""
    out = tmp_path / "ge.npz"
    assert main(["plan", "--objective", "gE", "--intervals", "6", "--verbose", "--json",
                 "--out", str(out)]) == 0
    captured = capsys.readouterr()
    meta = json.loads(captured.out)
    rows = [line.split() for line in captured.err.splitlines() if line.startswith("plan gE:")]
    assert rows[0][2:] == ["iter", "objective", "infeasibility"]
    iterations = [int(r[2]) for r in rows[1:]]
    assert iterations == list(range(len(iterations))) and iterations[-1] == meta["iterations"]
    assert float(rows[-1][3]) == pytest.approx(meta["objective_value"], rel=1e-6)
