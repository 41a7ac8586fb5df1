"""``simulate`` reproduces the arrays of seven reference runs, to floating-point reordering.

The runs: a planned g_E under the paper's impulse, random pushes with noise, a runaway that
throws the arm off its path (an outcome) and a MuJoCo-instability divergence, feedforward PD
with a 4 ms zero-order hold and an unknown payload, a run without margins or the half-step
reference, and the planar arm under a constant force. ``tests/data/sim_reference.json`` holds
each run's step counts and how it ended (diverged or thrown off, with the reasons; compared
exactly); ``sim_reference_rows.npz`` holds every ``EVERY``-th row of every array the log has
(compared with the tolerances below) and the random run's force table, so a later change of
how pushes are drawn does not move this test. The g_E plan is stored as a trajectory file.
``tests/data/make_sim_reference.py`` regenerates both files when a change of behaviour is
intended.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers.trajectories import hold, min_jerk

from rfp_sim.controllers import ComputedTorque, FeedforwardPD, design_gains
from rfp_sim.disturbance.profiles import Constant, Disturbance, Impulse, Step
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim import SimConfig, simulate

DATA = Path(__file__).parent / "data"
REFERENCE = json.loads((DATA / "sim_reference.json").read_text())
ROWS = np.load(DATA / "sim_reference_rows.npz")
EVERY = 10  # rows kept per array: enough to show where a mismatch starts, small enough to ship

# The same code on another CPU (or another BLAS/MuJoCo build of the same version) may order
# floating-point sums differently, which moves results by a few ulp (2e-16 absolute was seen
# on an AVX-512 EPYC). The closed loop is stable, so such differences stay near rounding size;
# in the runaway run they grow by the loop's divergence, still far below 1e-9 of each array's
# scale before the divergence stop. A real change of behaviour moves values by far more.
RTOL = 1e-9
ATOL_OF_SCALE = 1e-9  # absolute tolerance, as a share of the array's largest finite |value|


class Table(Disturbance):
    """Forces tabulated on the 1 ms grid of the recorded run."""

    def __init__(self, forces: np.ndarray) -> None:
        self.forces = forces  # (K, 3) [N]

    def force_world(self, t: np.ndarray) -> np.ndarray:
        rows = np.rint(np.asarray(t) / 1e-3).astype(int)
        return np.where((rows < len(self.forces))[:, None],
                        self.forces[np.minimum(rows, len(self.forces) - 1)], 0.0)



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


def _assert_close(actual: np.ndarray, reference: np.ndarray, key: str) -> None:
    """Booleans, integers and non-finite entries exactly; floats to ``RTOL`` and a share of
    the array's scale (see the module's tolerance note)."""
    assert actual.shape == reference.shape, key
    if actual.dtype.kind != "f":
        np.testing.assert_array_equal(actual, reference, err_msg=key)
        return
    finite = np.isfinite(reference)
    np.testing.assert_array_equal(np.isfinite(actual), finite, err_msg=f"{key}: non-finite")
    np.testing.assert_array_equal(actual[~finite], reference[~finite], err_msg=key)
    scale = float(np.max(np.abs(reference[finite]), initial=0.0))
    np.testing.assert_allclose(actual[finite], reference[finite], rtol=RTOL,
                               atol=ATOL_OF_SCALE * scale, err_msg=key)


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_simulate_arrays_are_unchanged(name, lwr, robot_of):
    ref = REFERENCE[name]
    log = _run(name, lwr, robot_of)
    assert (log.steps_completed, log.steps_planned, log.diverged, log.divergence_reason,
            log.thrown_off_reason) == (ref["steps_completed"], ref["steps_planned"],
                                       ref["diverged"], ref["divergence_reason"],
                                       ref["thrown_off_reason"])
    arrays = log.arrays()
    stored = {key.split("/", 1)[1] for key in ROWS.files if key.startswith(f"{name}/")}
    stored.discard("f_ext_table")
    assert stored == set(arrays), "the log's arrays differ from the reference's (regenerate?)"
    for key in sorted(stored):
        _assert_close(arrays[key][::EVERY], ROWS[f"{name}/{key}"], key)
