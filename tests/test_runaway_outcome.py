"""A runaway joint speed is a numerical divergence only if the arm gained energy nothing
supplied; an arm thrown by its push is an outcome (``failed``, exit 0).

The energy balance is recomputed here with MuJoCo's own energy bookkeeping (``mjENBL_ENERGY``
on a private copy of the model, filled by ``mj_forward``) and the work integrated from the
log's torques and forces through a separately built Jacobian — not with
:mod:`rfp_sim.sim.energy`.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers.trajectories import hold, min_jerk

from rfp_sim.controllers import ComputedTorque, design_gains
from rfp_sim.disturbance.profiles import Step
from rfp_sim.experiment.outputs import EXIT_DIVERGED, Run, write_outputs
from rfp_sim.sim import ClosedLoop, SimConfig, SimLog, simulate, summarize
from rfp_sim.sim.failure import FailureCriteria, FailureMonitor, above


class _Passive:
    """No torque at all: the arm swings under gravity from its initial state."""

    def __init__(self, robot) -> None:
        self.saturation = robot.limits

    def command(self, q, v, q_ref, v_ref, a_ref):
        return np.zeros_like(q)

    def reset(self, control_period_s: float = 1e-3) -> None:
        pass


def _created_energy(robot, log: SimLog) -> tuple[float, float]:
    """(max created energy, energy scale) [J] by MuJoCo's energy flag and a fresh Jacobian."""
    model = mujoco.MjModel.from_xml_string(robot.composed.xml)
    model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    data = mujoco.MjData(model)
    jac = np.zeros((3, model.nv))
    energy, kinetic, work = [], [], [0.0]
    for k in range(log.steps_completed):
        data.qpos[:], data.qvel[:] = log.q[k], log.v[k]
        mujoco.mj_forward(model, data)
        energy.append(float(data.energy.sum()))
        kinetic.append(float(data.energy[1]))
        if k + 1 < log.steps_completed:
            mujoco.mj_jacSite(model, data, jac, None, robot.mj_site_id)
            force = log.tau_applied[k] + jac.T @ log.f_ext[k]
            work.append(log.dt_s * float(log.v[k + 1] @ force))
    created = np.array(energy) - energy[0] - np.cumsum(work)
    return float(created.max()), float(np.abs(work).sum() + max(kinetic))


@pytest.fixture(scope="module")
def thrown(lwr):
    """A 100 kN push from 0.3 s on the min-jerk motion: joint 6 above 10 x its speed limit."""
    controller = ComputedTorque(lwr, design_gains(50.0, 1.0, lwr.nq, integral=True))
    return simulate(lwr, min_jerk(lwr), controller, Step([0, 0, 1.0], 1e5, onset_s=0.3))


def test_a_push_that_throws_the_arm_is_an_outcome(lwr, thrown):
    log = thrown
    assert log.thrown_off and not log.diverged
    assert 300 <= log.steps_completed < 400 and np.all(np.isfinite(log.v))
    assert "runaway joint speed: joint 6" in log.thrown_off_reason  # counted from 1
    created, scale = _created_energy(lwr, log)
    assert created <= 1e-6 * scale  # the motors and the push supplied every joule
    failure = FailureMonitor(FailureCriteria(), log.dt_s).check(log)
    assert failure is not None and not failure.reason.startswith("diverged")
    assert summarize(log).ending() == (f"thrown off its path at step {log.steps_completed} "
                                       f"of {log.steps_planned}")  # the report's "run" cell


def test_energy_from_the_integrator_is_a_divergence(robot_of):
    """A passive planar arm spun at 10 rad/s with a 30 ms step: semi-implicit Euler adds
    energy at every joint-limit impact until a joint exceeds 10 x its speed limit."""
    planar = robot_of("planar_3dof")
    loop = ClosedLoop(planar, hold(planar, np.full(3, 0.3)), _Passive(planar),
                      SimConfig(dt_s=0.03))
    loop.reset(v0=np.full(3, 10.0))
    loop.step(steps=loop.steps_planned)
    log = loop.log()
    assert log.diverged and not log.thrown_off
    assert summarize(log).ending().startswith(f"diverged at step {log.steps_completed} ")
    assert "energy" in log.divergence_reason and "runaway" in log.divergence_reason
    created, scale = _created_energy(planar, log)
    assert created > 0.1 * scale  # far beyond the 1 % the rule allows


def test_exit_code_is_3_only_for_a_numerical_failure(lwr, thrown, capsys):
    traj = min_jerk(lwr)
    assert write_outputs(lwr, [Run("thrown", thrown, traj)], {}) == 0
    out = capsys.readouterr().out
    assert "thrown off" in out
    controller = ComputedTorque(lwr, design_gains(50.0, 1.0, lwr.nq, integral=True))
    blown = simulate(lwr, traj, controller, Step([0, 0, 1.0], 1e14, onset_s=0.3))
    assert blown.diverged and "BADQACC" in blown.divergence_reason  # MuJoCo rejected it
    assert write_outputs(lwr, [Run("blown", blown, traj)], {}) == EXIT_DIVERGED


@pytest.mark.parametrize(("value", "bound"), [(50.004, 50.0), (50.0000001, 50.0),
                                              (0.1230001, 0.123), (87.4, 50.0)])
def test_a_value_above_its_bound_prints_above_it(value, bound):
    shown, limit = above(value, bound, "mm").removesuffix(" mm").split(" mm above ")
    assert float(shown) > float(limit) and float(limit) == pytest.approx(bound)
