"""``simulate`` reproduces, bit for bit, the arrays it gave before the stepping core
(:class:`rfp_sim.sim.ClosedLoop`) was split out of it.

``tests/data/sim_reference.json`` holds a SHA-256 of every array of seven runs recorded with the
earlier single-loop ``simulate`` (commit 0eaab57): a planned g_E under the paper's impulse,
random pushes with noise, a runaway and a MuJoCo-instability divergence, feedforward PD with a
4 ms zero-order hold and an unknown payload, a run without margins or the half-step reference,
and the planar arm under a constant force. ``sim_reference_rows.npz`` keeps every 25th row of a
few arrays (to show where a mismatch starts) and the random run's force table (so a later change
of how pushes are drawn does not move this test); the g_E plan is stored as a trajectory file.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from helpers.trajectories import hold, min_jerk

from controllers import ComputedTorque, FeedforwardPD, design_gains
from rfp_sim.disturbances import Constant, Disturbance, Impulse, Step
from rfp_sim.robot import Robot
from rfp_sim.sim import SimConfig, simulate
from rfp_sim.trajectory import Trajectory

DATA = Path(__file__).parent / "data"
REFERENCE = json.loads((DATA / "sim_reference.json").read_text())
ROWS = np.load(DATA / "sim_reference_rows.npz")


class Table(Disturbance):
    """Forces tabulated on the 1 ms grid of the recorded run."""

    def __init__(self, forces: np.ndarray) -> None:
        self.forces = forces  # (K, 3) [N]

    def force_world(self, t: np.ndarray) -> np.ndarray:
        rows = np.rint(np.asarray(t) / 1e-3).astype(int)
        return np.where((rows < len(self.forces))[:, None],
                        self.forces[np.minimum(rows, len(self.forces) - 1)], 0.0)


def _digest(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a)
    return hashlib.sha256(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()).hexdigest()


def _ct(robot: Robot) -> ComputedTorque:
    return ComputedTorque(robot, design_gains(50.0, 1.0, robot.nq, integral=True))


def _run(name: str, lwr: Robot, robot_of):
    if name == "ge_impulse":
        traj = Trajectory.load(DATA / "sim_reference_ge.npz", robot=lwr)
        return simulate(lwr, traj, _ct(lwr), Impulse())
    mj = min_jerk(lwr)
    if name == "minjerk_random":
        return simulate(lwr, mj, _ct(lwr), Table(ROWS["minjerk_random/f_ext_table"]))
    if name == "minjerk_runaway":
        return simulate(lwr, mj, _ct(lwr), Step([0, 0, 1.0], 1e5, onset_s=0.3))
    if name == "minjerk_badqacc":
        return simulate(lwr, mj, _ct(lwr), Step([0, 0, 1.0], 1e14, onset_s=0.3),
                        SimConfig(runaway_speed_factor=1e30))
    if name == "ffpd_payload_hold4ms":
        plant = robot_of("kuka_lwr4", 2.0)
        gains = design_gains(30.0, 1.0, 7).scaled(np.diag(lwr.mass_matrix(mj.q[0])))
        return simulate(plant, min_jerk(plant), FeedforwardPD(lwr, gains), Impulse(90.0, 150.0),
                        SimConfig(control_period_s=0.004))
    if name == "ct_nomargins":
        return simulate(lwr, mj, _ct(lwr), Impulse(45.0, 200.0),
                        SimConfig(compute_margins=False, integrator_consistent_reference=False))
    assert name == "planar_constant"
    planar = robot_of("planar_3dof")
    return simulate(planar, hold(planar, np.array([0.3, 0.6, -0.5])), _ct(planar),
                    Constant(180.0, 40.0), SimConfig(duration_s=0.5))


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_simulate_arrays_are_unchanged(name, lwr, robot_of):
    ref = REFERENCE[name]
    log = _run(name, lwr, robot_of)
    assert (log.steps_completed, log.steps_planned, log.diverged, log.divergence_reason) == \
        (ref["steps_completed"], ref["steps_planned"], ref["diverged"], ref["divergence_reason"])
    arrays = log.arrays()
    for key in ("q", "tau_cmd", "margin_exact_n"):
        np.testing.assert_array_equal(arrays[key][::25], ROWS[f"{name}/{key}"], err_msg=key)
    assert set(ref["hashes"]) <= set(arrays)  # arrays added since (directional margins) are new
    changed = [k for k, h in ref["hashes"].items() if _digest(arrays[k]) != h]
    assert not changed, f"arrays differ from the recorded run: {changed}"
