r"""Energy balance of a run: did the simulated arm gain energy that nothing supplied?

The rule that separates a numerical blow-up from a physical runaway (:mod:`rfp_sim.sim.loop`
applies it when a joint exceeds its speed bound). The mechanical energy of the arm is
:math:`E = T + U` (kinetic plus gravitational and spring energy, MuJoCo's ``mj_energyVel`` and
``mj_energyPos``). Over the steps the only sources are the motors and the push; range-limit
constraints and joint damping can only take energy out. So a physical run satisfies, at every
logged step K,

.. math:: E_{created}(K) = E(K) - E(0) - \sum_{k<K} \Delta t\; v_{k+1}^\top
          \bigl(\tau_{applied,k} + J(q_k)^\top f_k\bigr) \le 0,

the work of each step taken through MuJoCo's own position update
:math:`q_{k+1} - q_k = \Delta t\, v_{k+1}` (semi-implicit Euler, which on its own dissipates
:math:`\tfrac12 \lVert v_{k+1} - v_k\rVert_M^2` per step). A run whose created energy exceeds
:data:`CREATED_RTOL` of its energy scale — the energy exchanged with the motors and the push
(the sum of the steps' |work|) plus the largest kinetic energy it reached — and
:data:`CREATED_ATOL_J` gained a noticeable share of its motion from the integrator, not from
physics: that is a numerical divergence. A fast joint whose energy is accounted for (the
initial state's, the motors' and the push's) was thrown: an outcome of the experiment.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

#: Energy created beyond this share of the energy exchanged is numerical.
CREATED_RTOL = 0.01
#: ... and beyond this much [J] (an arm exchanging almost no energy).
CREATED_ATOL_J = 1e-3


class EnergyBalance(NamedTuple):
    """The balance over rows 0..K of a run [J]."""

    created_j: float  # max over rows of E(k) − E(0) − work supplied up to k
    supplied_j: float  # work of the motors and the push up to row K
    exchanged_j: float  # Σ |work| of the steps up to row K
    peak_kinetic_j: float  # largest kinetic energy of rows 0..K

    @property
    def scale_j(self) -> float:
        """The run's energy scale: exchanged plus peak kinetic [J]."""
        return self.exchanged_j + self.peak_kinetic_j

    @property
    def finite(self) -> bool:
        """The balance is a number (no NaN or infinite torque, force or energy in it)."""
        return math.isfinite(self.created_j) and math.isfinite(self.scale_j)

    @property
    def numerical(self) -> bool:
        """True if the run gained energy nothing supplied (the module's rule), or if the
        balance is not :attr:`finite` (no physics)."""
        return not self.finite or self.created_j > CREATED_RTOL * self.scale_j + CREATED_ATOL_J


def mechanical_energy(model: mujoco.MjModel, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(U, T) [J] of each state, (K, 2), from q (K, nq), v (K, nv), on a scratch ``MjData``."""
    data = mujoco.MjData(model)
    out = np.empty((q.shape[0], 2))
    for k in range(q.shape[0]):
        data.qpos[:], data.qvel[:] = q[k], v[k]
        mujoco.mj_fwdPosition(model, data)
        mujoco.mj_energyPos(model, data)
        mujoco.mj_energyVel(model, data)
        out[k] = data.energy
    return out


def push_torques(model: mujoco.MjModel, site: int, q: np.ndarray,
                 f_ext: np.ndarray) -> np.ndarray:
    """J_site(q_k)ᵀ f_k (K, nv) [N·m]: the joint torques of the force f_k (K, 3) [N, world] at
    the EE site point."""
    data = mujoco.MjData(model)
    jac = np.zeros((3, model.nv))
    out = np.zeros((q.shape[0], model.nv))
    for k in np.flatnonzero(np.any(f_ext != 0.0, axis=1)):
        data.qpos[:] = q[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jac, None, site)
        out[k] = jac.T @ f_ext[k]
    return out


def energy_balance(model: mujoco.MjModel, site: int, q: np.ndarray, v: np.ndarray,
                   tau_applied: np.ndarray, f_ext: np.ndarray, dt_s: float) -> EnergyBalance:
    """The balance over the K rows of q (K, nq), v (K, nv) [rad/s] and, applied during each
    step, τ_applied (K, nv) [N·m] and f_ext (K, 3) [N] (their last row is not used)."""
    potential_kinetic = mechanical_energy(model, q, v)  # (K, 2)
    peak_kinetic = float(np.max(potential_kinetic[:, 1]))
    if q.shape[0] < 2:
        return EnergyBalance(0.0, 0.0, 0.0, peak_kinetic)
    generalised = tau_applied[:-1] + push_torques(model, site, q[:-1], f_ext[:-1])  # (K-1, nv)
    work = dt_s * np.einsum("kj,kj->k", v[1:], generalised)  # (K-1,) [J]
    energy = potential_kinetic.sum(axis=1)  # (K,)
    created = energy[1:] - energy[0] - np.cumsum(work)
    return EnergyBalance(float(np.max(created)), float(np.sum(work)),
                         float(np.sum(np.abs(work))), peak_kinetic)
