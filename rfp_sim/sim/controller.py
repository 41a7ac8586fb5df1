r"""What the closed loop needs from a controller: a joint-torque law and its torque limits.

The simulator depends on this protocol only; :mod:`rfp_sim.controllers` implements it. Each control
step the loop calls :meth:`Controller.command` for the unsaturated τ_cmd [N·m] and applies

.. math:: \tau_{applied} = \min(\max(\tau_{cmd}, \tau_{min}), \tau_{max})

with the controller's :attr:`Controller.saturation` limits (a command exactly on a limit is not
saturated: the actuator delivers it). :class:`ControlOutput` is the triple one control step
yields.

K arms stepped in lock-step (:mod:`rfp_sim.sim.batch`) evaluate their laws at once through
:class:`ArmControllers`: a controller class that offers ``batched(controllers)`` returns one
(for example :class:`rfp_sim.controllers.ComputedTorque`, whose arithmetic runs on (K, n) arrays);
any other controller is called arm by arm (:mod:`rfp_sim.sim.arm_controllers`). An
:class:`ArmControllers` that also has ``use_plant_dynamics`` is offered the plant's own inverse
dynamics (:class:`PlantInverseDynamics`) for the arms where it is the rigid-body law.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np


class ControlOutput(NamedTuple):
    """One control step: each (n,), torques [N·m]."""

    tau_cmd: np.ndarray  # what the control law asks for
    tau_applied: np.ndarray  # clipped to the actuator limits
    saturated: np.ndarray  # bool, True where tau_cmd was outside the limits


class TorqueLimits(Protocol):
    """Lower and upper joint-torque limits, each (n,) [N·m]."""

    @property
    def tau_min(self) -> np.ndarray: ...

    @property
    def tau_max(self) -> np.ndarray: ...


class Controller(Protocol):
    """A joint-space torque law with the limits its commands are clipped to."""

    @property
    def saturation(self) -> TorqueLimits:
        """The limits τ_cmd is clipped to before it reaches the actuators."""
        ...

    def command(self, q: np.ndarray, v: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray,
                a_ref: np.ndarray) -> np.ndarray:
        """Unsaturated τ_cmd (n,) [N·m] from state q [rad], v [rad/s] and the reference
        q_ref [rad], v_ref [rad/s], a_ref [rad/s²], each (n,)."""
        ...

    def reset(self, control_period_s: float = 1e-3) -> None:
        """Forget internal state (integrators, filters) before a run; ``command`` will then be
        called every ``control_period_s`` [s]."""
        ...


class PlantInverseDynamics(Protocol):
    r"""The plant's inverse dynamics at an arm's current row, as MuJoCo's step 1 left it:

    .. math:: \tau = M(q)\,a + h(q, v)

    (``mj_mulM`` and ``qfrc_bias``) [N·m]. The loop offers it, through
    ``use_plant_dynamics(dynamics, plants, rigid)``, to the controllers of K arms that have
    that method: ``plants[i]`` is arm i's robot and ``rigid[i]`` says whether its MuJoCo model
    is that robot's rigid-body model (no armature, and its τ matched the robot's RNEA at a
    test state), so that a controller whose model *is* ``plants[i]`` may evaluate
    RNEA(q, v, a) as this one call instead."""

    def __call__(self, arm: int, a: np.ndarray, out: np.ndarray) -> None:
        """τ (n,) [N·m] of arm ``arm`` for joint accelerations ``a`` (n,) [rad/s²] into
        ``out``."""
        ...


class ArmControllers(Protocol):
    """The control laws of K arms evaluated together; rows are arms, n joints each.

    The loop :meth:`bind` s its (K, ·) buffers once; each control step then names the arms
    whose law to evaluate.
    """

    def bind(self, state: np.ndarray, reference: np.ndarray, out: np.ndarray) -> None:
        """Read ``state`` (K, 2, n) = [q [rad], v [rad/s]] and ``reference`` (K, 3, n) =
        [q_ref, v_ref, a_ref] and write τ_cmd [N·m] into ``out`` (K, n) at every
        :meth:`command` from now on (the loop's buffers, overwritten in place)."""
        ...

    def reset(self, arm: int) -> None:
        """Arm ``arm`` starts a run: its controller was just reset (with the control period);
        take its gains and clear its internal state."""
        ...

    def command(self, arms: Sequence[int]) -> None:
        """Unsaturated τ_cmd of ``arms`` into their rows of the bound ``out`` from their rows
        of ``state`` and ``reference``; other rows are left alone (their entries may be stale
        or non-finite and must not be used)."""
        ...
