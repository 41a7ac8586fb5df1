"""The plant's inverse dynamics the loop offers a computed-torque controller (τ = M(q) a +
h(q, v) from MuJoCo's step 1): equal to Pinocchio's M and h, used only where the controller's
model is the plant itself, and giving the run RNEA gives."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers.trajectories import min_jerk

import rfp_sim.sim.batch as batch_module
from rfp_sim.controllers import ComputedTorque, design_gains
from rfp_sim.disturbance.profiles import Impulse
from rfp_sim.sim.batch import Arm, BatchLoop
from rfp_sim.sim.plant_dynamics import PlantDynamics, rigid_body_plant


def _ct(model):
    return ComputedTorque(model, design_gains(50.0, 1.0, model.nq, integral=True))


@pytest.mark.parametrize("name", ["lwr", "lwr_payload", "iiwa"])
def test_plant_dynamics_is_pinocchios_mass_matrix_and_bias(name, request):
    """At random states: MuJoCo's M a + h against Pinocchio's CRBA M(q) and NLE h(q, v) — a
    different algorithm in a different library; 1e-9 of the torque scale (both round the same
    rigid-body sums, ~1e-15)."""
    robot = request.getfixturevalue(name)
    model = robot.mj_model
    data = mujoco.MjData(model)
    dynamics = PlantDynamics([model], [data])
    rng = np.random.default_rng(3)
    assert rigid_body_plant(robot, model)
    for _ in range(5):
        q, v, a = rng.uniform(-1.0, 1.0, (3, robot.nq))
        data.qpos[:], data.qvel[:] = q, v
        mujoco.mj_step1(model, data)  # what the loop has run when the law is evaluated
        tau = np.zeros(robot.nq)
        dynamics(0, a, tau)
        expected = robot.mass_matrix(q) @ a + robot.bias_forces(q, v)
        assert np.max(np.abs(tau - expected)) <= 1e-9 * (1.0 + np.max(np.abs(expected)))


def test_a_model_with_armature_is_not_the_rigid_body_plant(lwr):
    model = mujoco.MjModel.from_xml_string(lwr.composed.xml)
    model.dof_armature[:] = 0.05  # [kg m²] rotor inertia: in MuJoCo's M, not in the robot's
    assert not rigid_body_plant(lwr, model)


def test_only_a_controller_whose_model_is_the_plant_takes_its_dynamics(lwr, lwr_payload):
    """A perfect model (the plant's own robot) takes it; a model without the plant's payload
    keeps Pinocchio."""
    plan = min_jerk(lwr_payload)
    loop = BatchLoop([Arm(lwr_payload, plan, _ct(lwr_payload)), Arm(lwr_payload, plan, _ct(lwr))])
    assert loop._controllers._from_plant == [True, False]


def test_a_run_on_the_plant_dynamics_is_the_run_on_rnea(lwr, monkeypatch):
    """The same pushed runs with the plant's dynamics and with Pinocchio's RNEA (the offer
    refused): the joint angles agree to 1e-12 rad — the two laws differ by rounding (~1e-15
    N·m), which 1000 closed-loop steps do not amplify beyond that."""
    plan = min_jerk(lwr)
    pushes = [Impulse(30.0, 150.0), Impulse(200.0, 300.0)]

    def run() -> np.ndarray:
        loop = BatchLoop([Arm(lwr, plan, _ct(lwr), push) for push in pushes])
        loop.reset()
        loop.step(loop.steps_planned.max())
        return np.stack([log.q for log in loop.logs()])

    with_plant = run()
    monkeypatch.setattr(batch_module, "rigid_body_plant", lambda robot, model: False)
    with_rnea = run()
    assert np.max(np.abs(with_plant - with_rnea)) <= 1e-12
