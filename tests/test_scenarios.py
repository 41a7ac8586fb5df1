"""Scenarios and the demo from the command line: outputs, bad input, divergence."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers.trajectories import min_jerk

import rfp_sim.planners.cache
from rfp_sim.cli import main

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def traj_file(tmp_path_factory, lwr) -> Path:
    path = tmp_path_factory.mktemp("traj") / "min_jerk.npz"
    return min_jerk(lwr).save(path)


def test_python_m_impulse_writes_metrics(traj_file, tmp_path):
    metrics = tmp_path / "m.json"
    proc = subprocess.run([sys.executable, "-m", "rfp_sim.scenarios.impulse", "--traj", str(traj_file),
                           "--metrics", str(metrics)], capture_output=True, text=True, cwd=REPO,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "min margin exact [N]" in proc.stdout
    body = json.loads(metrics.read_text())
    assert body["scenario"] == "impulse" and body["diverged"] is False
    assert body["impulse_ns"] == pytest.approx(87.73, abs=0.05)
    assert body["max_f_ext_n"] == pytest.approx(350.0, rel=1e-3)
    assert len(body["saturated_pct"]) == 7


@pytest.mark.parametrize("name", ["directional", "random"])
def test_other_scenarios_run(traj_file, tmp_path, name, capsys):
    metrics = tmp_path / f"{name}.json"
    assert main(["scenario", name, "--traj", str(traj_file), "--metrics", str(metrics),
                 "--seed", "5"]) == 0
    body = json.loads(metrics.read_text())
    assert body["steps_completed"] == 1000 and body["max_f_ext_n"] > 0
    assert "time outside exact set [s]" in capsys.readouterr().out


def _npz_with_nan(path: Path, src: Path) -> Path:
    with np.load(src) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["q"] = arrays["q"].copy()
    arrays["q"][3, 2] = np.nan
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize("case", ["corrupt", "truncated", "nan", "other_robot"])
def test_bad_trajectory_input(traj_file, tmp_path, case, capsys):
    args = ["scenario", "impulse", "--metrics", str(tmp_path / "m.json")]
    if case == "corrupt":
        bad = tmp_path / "corrupt.npz"
        bad.write_bytes(b"this is not a zip file at all")
        expected = "not a readable trajectory"
    elif case == "truncated":
        bad = tmp_path / "truncated.npz"
        bad.write_bytes(traj_file.read_bytes()[:400])
        expected = "not a readable trajectory"
    elif case == "nan":
        bad = _npz_with_nan(tmp_path / "nan.npz", traj_file)
        expected = "non-finite value"
    else:
        bad, expected = traj_file, "has 7 joints; planar_3dof has 3"
        args += ["--robot", "planar_3dof", "--allow-other-robot"]  # it cannot track this
    assert main([*args, "--traj", str(bad)]) == 2
    err = capsys.readouterr().err
    assert expected in err and "error" in err
    assert not (tmp_path / "m.json").exists()  # nothing half-written


def test_divergence_keeps_marked_partial_results(lwr, tmp_path, capsys):
    """A 1e14 N step (beyond what --magnitude accepts): MuJoCo rejects the state, a numerical
    failure: exit 3, partial results written and marked."""
    from rfp_sim.controllers import default_controller
    from rfp_sim.disturbance.profiles import Step
    from rfp_sim.experiment.outputs import Run, write_outputs
    from rfp_sim.sim import simulate

    metrics, rrd = tmp_path / "m.json", tmp_path / "run.rrd"
    traj = min_jerk(lwr)
    log = simulate(lwr, traj, default_controller(lwr), Step([0, 0, 1.0], 1e14, onset_s=0.3))
    code = write_outputs(lwr, [Run("directional", log, traj)], {"scenario": "directional"},
                         metrics=metrics, rrd=rrd)
    assert code == 3
    err = capsys.readouterr().err
    assert "diverged" in err and f"partial results written to {metrics}, {rrd}" in err
    body = json.loads(metrics.read_text())
    assert body["diverged"] is True and 300 <= body["steps_completed"] < 1000
    assert body["divergence_reason"] and body["verdict"] == "diverged"
    assert rrd.stat().st_size > 0


def test_an_arm_thrown_off_its_path_is_a_result(traj_file, tmp_path, capsys):
    """A 100 kN step throws the arm (energy balance holds): failed, exit 0."""
    metrics = tmp_path / "m.json"
    code = main(["scenario", "directional", "--traj", str(traj_file), "--magnitude", "1e5",
                 "--direction-vector", "0", "0", "1", "--onset", "0.3", "--rise", "0",
                 "--metrics", str(metrics)])
    assert code == 0
    out = capsys.readouterr().out
    assert "verdict: thrown off its path" in out and "prediction (static" in out
    body = json.loads(metrics.read_text())
    assert body["diverged"] is False and body["thrown_off"] is True
    assert body["verdict"] == "failed" and body["failure_reason"]


def test_demo_fresh_then_cached(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert (tmp_path / "demo.rrd").stat().st_size > 0
    assert any(line.split() == ["gA", "gE"] for line in out.splitlines())  # the table header
    assert "push direction by the demo's rule" in out  # no --direction: the rule picks it
    assert len(list((tmp_path / "cache" / "rfp-sim" / "plans").glob("*.npz"))) == 2

    def no_planning(*args, **kwargs):
        raise AssertionError("the cached plans should have been used")

    monkeypatch.setattr(planners.cache, "solve", no_planning)
    os.remove(tmp_path / "demo.rrd")
    assert main(["demo", "--metrics", "demo.json"]) == 0
    body = json.loads((tmp_path / "demo.json").read_text())
    assert set(body["runs"]) == {"gA", "gE"}
    assert body["runs"]["gA"]["max_f_ext_n"] == pytest.approx(350.0, rel=1e-3)
    # the headline is the simulation's verdict; the table's numbers agree with it
    out = capsys.readouterr().out
    resisted = [line.split(":")[0].strip() for line in out.splitlines()
                if line.startswith("  g") and "resisted" in line]
    for name, run in body["runs"].items():
        assert (name in resisted) == (run["saturated_any_pct"] == 0
                                      and run["max_err_ee_m"] <= 0.05)
        assert run["verdict"] in ("resisted", "saturated, held its path", "failed")
    assert "prediction: exact margin over the push" in out and "Simulated onsets" in out
    assert set(body["simulated_onset_n"]) == {"gA", "gE"}
