"""A plan knows the exact model it was made for: `rfp-sim margins` reloads it by content hash.

The plan is made on an edited copy of the bundled LWR4+ that keeps ``model="kuka_lwr4"`` but
halves every torque limit; the margins printed must be that model's LP radii, not the bundled
model's.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from helpers.oracles import lp_radius

from rfp_sim.model.compose import resolve_model_path
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory


def rfp_sim(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(["rfp-sim", *argv], capture_output=True, text=True, timeout=600)


def _halve_torques(xml: str) -> str:
    def halve(m: re.Match) -> str:
        lo, hi = (float(x) / 2 for x in m.group(1).split())
        return f'ctrlrange="{lo:g} {hi:g}"'
    return re.sub(r'ctrlrange="([^"]+)"', halve, xml)


@pytest.fixture(scope="module")
def edited(tmp_path_factory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("identity")
    model = folder / "edited_lwr.xml"
    model.write_text(_halve_torques(resolve_model_path("kuka_lwr4").read_text()))
    plan = folder / "plan.npz"
    done = rfp_sim("plan", "--robot", str(model), "--objective", "gA", "--intervals", "4",
                   "--out", str(plan))
    assert done.returncode == 0, done.stderr
    return model, plan


def _lp_radii(traj: Trajectory, robot: Robot) -> np.ndarray:
    lim = robot.limits
    tau = np.vstack([traj.tau, robot.gravity_torques(traj.q[-1])])
    return np.array([lp_radius(robot.ee_jacobian(q), t, lim.tau_min, lim.tau_max)
                     for q, t in zip(traj.q, tau, strict=True)])


def test_margins_use_the_edited_model(edited):
    model, plan = edited
    done = rfp_sim("margins", str(plan), "--json")
    assert done.returncode == 0 and done.stderr == "", done.stderr
    traj = Trajectory.load(plan)
    truth = _lp_radii(traj, Robot.load(model))
    bundled = _lp_radii(traj, Robot.load("kuka_lwr4"))
    assert np.max(bundled - truth) > 10.0  # the two models give clearly different answers
    np.testing.assert_allclose(json.loads(done.stdout)["margin_n"], truth, rtol=1e-6, atol=1e-6)


def _one_line_error(done: subprocess.CompletedProcess, *words: str) -> None:
    assert done.returncode == 2 and "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    for word in words:
        assert word in lines[0], lines[0]


def test_changed_or_missing_model_file_is_refused(edited, tmp_path):
    model, plan = edited
    moved = tmp_path / "plan.npz"
    moved.write_bytes(plan.read_bytes())
    changed = tmp_path / "copy.xml"
    text = model.read_text()
    changed.write_text(text)
    traj = Trajectory.load(plan)
    Trajectory(traj.t, traj.q, traj.v, traj.tau,
               {**traj.meta.to_json(), "model_source": str(changed)}).save(moved)
    changed.write_text(text.replace('ctrlrange="-88 88"', 'ctrlrange="-80 80"', 1))
    before = moved.read_bytes()
    _one_line_error(rfp_sim("margins", str(moved)), "content hash", "the file changed")
    changed.unlink()
    _one_line_error(rfp_sim("margins", str(moved)), str(changed), "no longer exists")
    assert moved.read_bytes() == before


def test_robot_override_and_old_files_warn_in_one_line(edited, tmp_path):
    _, plan = edited
    done = rfp_sim("margins", str(plan), "--robot", "kuka_lwr4", "--json")
    assert done.returncode == 0 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert "warning:" in done.stderr and "kuka_lwr4" in done.stderr
    traj = Trajectory.load(plan)
    np.testing.assert_allclose(json.loads(done.stdout)["margin_n"],
                               _lp_radii(traj, Robot.load("kuka_lwr4")), rtol=1e-6, atol=1e-6)
    old = {k: v for k, v in traj.meta.to_json().items()
           if k not in ("model_source", "model_sha256")}
    Trajectory(traj.t, traj.q, traj.v, traj.tau, old).save(tmp_path / "old.npz")
    done = rfp_sim("margins", str(tmp_path / "old.npz"))
    assert done.returncode == 0 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert "no model hash" in done.stderr
    bundled = Robot.load("kuka_lwr4")
    tau = traj.tau.copy()
    tau[2, 5] = 1.5 * bundled.limits.tau_max[5]
    Trajectory(traj.t, traj.q, traj.v, tau, traj.retarget(bundled).meta).save(
        tmp_path / "over.npz")
    _one_line_error(rfp_sim("margins", str(tmp_path / "over.npz")), "leaves the limits",
                    "tau of joint a6 at node 3")
    assert sorted(os.listdir(tmp_path)) == ["old.npz", "over.npz"]
