r"""The plant's inverse dynamics from MuJoCo's step 1, offered to the arms' controllers.

After ``mj_step1`` of a row, MuJoCo holds the plant's joint-space mass matrix M(q) and bias
forces h(q, v) (Coriolis, centrifugal and gravity: ``qfrc_bias``), so

.. math:: \tau = M(q)\,a + h(q, v)

is one ``mj_mulM`` and one addition. A computed-torque law whose model *is* the plant evaluates
exactly this (Pinocchio's RNEA of the same rigid bodies), so the loop offers it
(:class:`~rfp_sim.sim.controller.PlantInverseDynamics`) in place of a second pass over the
bodies. It is the rigid-body law only where MuJoCo's M has nothing the robot's rigid-body model
lacks: :func:`rigid_body_plant` requires zero joint armature and checks τ against the robot's
RNEA at a test state.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from rfp_sim.model.robot import Robot

#: Agreement asked of the two inverse dynamics at the test state, relative to the torque scale:
#: both sum the same rigid-body terms in different orders (rounding ~1e-15 of the scale).
AGREEMENT_REL = 1e-9


def rigid_body_plant(robot: Robot, model: mujoco.MjModel) -> bool:
    """``model`` (the robot's MuJoCo plant) has no joint armature and its M(q) a + h(q, v)
    equals the robot's RNEA at a fixed test state within :data:`AGREEMENT_REL` of the torque
    scale."""
    if model.nv != robot.nq or np.any(model.dof_armature != 0.0):
        return False
    n = robot.nq
    lim = robot.limits
    mid = np.where(np.isfinite(lim.q_min + lim.q_max), 0.5 * (lim.q_min + lim.q_max), 0.0)
    q = mid + 0.3 * np.cos(np.arange(1.0, n + 1.0))
    v = 0.7 * np.sin(np.arange(1.0, n + 1.0))
    a = np.linspace(2.0, -1.5, n)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q, v
    mujoco.mj_forward(model, data)
    tau = np.zeros(n)
    mujoco.mj_mulM(model, data, tau, a)
    tau += data.qfrc_bias
    reference = robot.inverse_dynamics(q, v, a)
    scale = 1.0 + float(np.max(np.abs(reference)))
    return bool(np.max(np.abs(tau - reference)) <= AGREEMENT_REL * scale)


class PlantDynamics:
    """:class:`~rfp_sim.sim.controller.PlantInverseDynamics` of K arms' MuJoCo plants, each
    arm's model and data bound once (the data as the loop's step 1 leaves it)."""

    def __init__(self, models: Sequence[mujoco.MjModel], datas: Sequence[mujoco.MjData]) -> None:
        self._rows = [(model, data, data.qfrc_bias) for model, data in
                      zip(models, datas, strict=True)]

    def __call__(self, arm: int, a: np.ndarray, out: np.ndarray) -> None:
        model, data, bias = self._rows[arm]
        mujoco.mj_mulM(model, data, out, a)
        out += bias
