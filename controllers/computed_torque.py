r"""Computed-torque (inverse-dynamics) control with PD feedback on the acceleration.

.. math:: \tau_{cmd} = \hat M(q)\,\big(a_{ref} + K_d (v_{ref} - v) + K_p (q_{ref} - q)\big)
          + \hat h(q, v)

evaluated by Pinocchio's RNEA on the *controller's* model :math:`\hat M, \hat h`, which may
differ from the simulated one (e.g. a payload the controller does not know about). With a
perfect model the error obeys :math:`\ddot e + K_d \dot e + K_p e = 0`; gains from
:func:`rfp_sim.controllers.gains.design_gains`. With ``gains.ki`` the acceleration also gets
:math:`K_i \int e\,dt`, integrated by the rectangle rule over the control period (no
anti-windup: under saturation the integral keeps growing, which is what a test of "can the
robot hold this force" wants to see).

Hot path (every control step): the rectangle rule :math:`\int e\,dt = \Delta t \sum_j e_j`
is folded into the integral gain, and the feedback
:math:`a_{cmd} = ((K_p e + K_d \dot e) + (K_i \Delta t) \sum_j e_j) + a_{ref}` is evaluated
element by element, in that order, by :func:`feedback_acceleration` — for one arm (n,) in
:meth:`ComputedTorque.command` and for K arms (K, n) at once in :class:`ComputedTorqueArms`,
the closed loop's batched form (:mod:`rfp_sim.sim.batch`). Elementwise operations round each
entry the same way whatever the array's shape, so an arm stepped alone and the same arm
stepped among K others get the same bits; only the RNEA stays one call per arm.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from rfp_sim.controllers.base import TorqueController
from rfp_sim.controllers.gains import PDGains
from rfp_sim.controllers.saturation import TorqueSaturation
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.sim.controller import PlantInverseDynamics
from rfp_sim.sim.kernel import CompiledLaw


def feedback_acceleration(gains: tuple[np.ndarray, np.ndarray, np.ndarray | None],
                          e: np.ndarray, e_dot: np.ndarray, error_sum: np.ndarray,
                          a_ref: np.ndarray, out: np.ndarray, scratch: np.ndarray) -> np.ndarray:
    r"""a_cmd = ((K_p e + K_d ė) + (K_i Δt) Σe) + a_ref [rad/s²] into ``out``, element by element.

    ``gains`` is (K_p [1/s²], K_d [1/s], K_i Δt [1/s²] or None); every array has the same
    shape, (n,) or (K, n) (or broadcasts to it); ``scratch`` is a buffer of that shape.
    """
    kp, kd, ki_dt = gains
    np.multiply(kp, e, out=out)
    out += np.multiply(kd, e_dot, out=scratch)
    if ki_dt is not None:
        out += np.multiply(ki_dt, error_sum, out=scratch)
    out += a_ref
    return out


class ComputedTorque(TorqueController):
    """Inverse dynamics of ``model`` plus PD acceleration feedback; gains [1/s²], [1/s]."""

    def __init__(self, model: Robot, gains: PDGains,
                 saturation: TorqueSaturation | None = None) -> None:
        super().__init__(saturation or TorqueSaturation.from_robot(model))
        self.model = model
        self.gains = gains.checked(model.nq, model.name)
        n = model.nq
        self._e, self._e_dot = np.zeros(n), np.zeros(n)  # [rad], [rad/s]
        self._error_sum = np.zeros(n)  # Σe over control steps [rad]
        self._a_cmd, self._scratch = np.zeros(n), np.zeros(n)
        self._pin_model = model.pin_model
        self._pin_data = model.pin_model.createData()  # own workspace: model.pin_data stays free
        self.reset(self.control_period_s)

    @property
    def acceleration_gains(self) -> PDGains:
        """(K_p [1/s²], K_d [1/s], K_i [1/s³] or None), each (n,): the feedback on the
        acceleration, which :mod:`rfp_sim.prediction`'s linear model of the loop reads."""
        return self.gains

    def feedback_gains(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(K_p [1/s²], K_d [1/s], K_i Δt [1/s²] or None), each (n,), at the control period
        of the last :meth:`reset`: the gains :func:`feedback_acceleration` takes."""
        kp, kd, ki = self.gains
        return kp, kd, None if ki is None else ki * self.control_period_s

    @classmethod
    def batched(cls, controllers: Sequence[ComputedTorque]) -> ComputedTorqueArms:
        """The law of K arms' controllers evaluated at once (:class:`ComputedTorqueArms`)."""
        return ComputedTorqueArms(controllers)

    def command(self, q: np.ndarray, v: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray,
                a_ref: np.ndarray) -> np.ndarray:
        e = np.subtract(q_ref, q, out=self._e)  # (n,) [rad]
        e_dot = np.subtract(v_ref, v, out=self._e_dot)  # (n,) [rad/s]
        if self._gains[2] is not None:
            np.add(self._error_sum, e, out=self._error_sum)  # Δt Σe = ∫e dt
        a_cmd = feedback_acceleration(self._gains, e, e_dot, self._error_sum, a_ref,
                                      self._a_cmd, self._scratch)  # (n,) [rad/s²]
        return pin.rnea(self._pin_model, self._pin_data, q, v, a_cmd)  # a new array each call

    def reset(self, control_period_s: float = 1e-3) -> None:
        super().reset(control_period_s)
        self._error_sum[:] = 0.0
        self._gains = self.feedback_gains()


class ComputedTorqueArms:
    r"""K :class:`ComputedTorque` laws as one: gains and error sums (K, n), one RNEA per arm.

    Arm i uses controller i's model, gains and control period (each arm gets its own Pinocchio
    workspace, so one controller may serve several arms). The closed loop calls
    :meth:`reset` for an arm after ``controllers[i].reset(period)`` and :meth:`command` at
    each control step (:class:`rfp_sim.sim.controller.ArmControllers`), on the buffers it
    :meth:`bind` s (views of each arm's rows made once). The errors
    :math:`E = [e, \dot e, \sum e]` (K, 3, n) come from one subtraction of the stacked state
    from the stacked reference (and one addition to the sums); they meet the stacked gains
    :math:`G = [K_p, K_d, K_i \Delta t]` in one product, whose terms are added in
    :func:`feedback_acceleration`'s order, :math:`((K_p e + K_d \dot e) + K_i \Delta t
    \sum e) + a_{ref}`. An arm without an integral term has :math:`K_i \Delta t = 0` and
    :math:`\sum e = 0`, so its sum adds an exact zero.
    """

    def __init__(self, controllers: Sequence[ComputedTorque]) -> None:
        if not controllers or not all(isinstance(c, ComputedTorque) for c in controllers):
            raise RfpSimError("ComputedTorqueArms needs one ComputedTorque per arm")
        n = controllers[0].model.nq
        if any(c.model.nq != n for c in controllers):
            raise RfpSimError("the arms' controllers must all have the same number of joints")
        self.controllers = tuple(controllers)
        k = len(controllers)
        self._integrates = [c.gains.ki is not None for c in controllers]
        #: the arms that add e to Σe: all, or some (those flagged in ``_integrates``)
        self._sum_all = all(self._integrates)
        self._sum_some = any(self._integrates) and not self._sum_all
        self._gains = np.zeros((k, 3, n))  # [K_p [1/s²], K_d [1/s], K_i Δt [1/s²]] per arm
        self._errors = np.zeros((k, 3, n))  # [e [rad], ė [rad/s], Σe [rad]] per arm
        self._products = np.zeros((k, 3, n))  # [K_p e, K_d ė, K_i Δt Σe]
        self._a_cmd = np.zeros((k, n))  # [rad/s²]
        self._e_e_dot, self._e, self._error_sum = self._errors[:, :2], self._errors[:, 0], \
            self._errors[:, 2]  # views
        self._pin = [(c._pin_model, c._pin_model.createData()) for c in controllers]
        self._plant: PlantInverseDynamics | None = None
        self._from_plant = [False] * k  # per arm: RNEA by the plant's dynamics
        self._buffers: tuple[np.ndarray, np.ndarray, np.ndarray]
        self.bind(np.zeros((k, 2, n)), np.zeros((k, 3, n)), np.zeros((k, n)))
        for i in range(k):
            self.reset(i)

    def bind(self, state: np.ndarray, reference: np.ndarray, out: np.ndarray) -> None:
        """Evaluate from ``state`` (K, 2, n) = [q, v] and ``reference`` (K, 3, n) = [q_ref,
        v_ref, a_ref] into ``out`` (K, n) [N·m] from now on (views made here, once)."""
        self._buffers = state, reference, out
        self._bind_rows()

    def _bind_rows(self) -> None:
        state, reference, out = self._buffers
        plant = self._plant
        rows = [(model, data, state[i, 0], state[i, 1], self._a_cmd[i], out[i],
                 plant if self._from_plant[i] else None)
                for i, (model, data) in enumerate(self._pin)]
        products = self._products
        self._bound = (reference[:, :2], state, self._e_e_dot, self._e, self._error_sum,
                       self._gains, self._errors, products, products[:, 0], products[:, 1],
                       products[:, 2], self._a_cmd, reference[:, 2], rows, self._sum_all,
                       self._sum_some)

    def use_plant_dynamics(self, dynamics: PlantInverseDynamics, plants: Sequence[Robot],
                           rigid: Sequence[bool]) -> None:
        """Evaluate RNEA(q, v, a_cmd) of arm i as ``dynamics(i, a_cmd, out)`` where
        controller i's model is arm i's plant ``plants[i]`` itself and ``rigid[i]`` (the
        loop's MuJoCo plant is that robot's rigid-body model, checked by the loop:
        :mod:`rfp_sim.sim.plant_dynamics`): the same law, one MuJoCo call instead of
        Pinocchio's pass over the bodies. A controller with a model of its own (an unknown
        payload) keeps Pinocchio."""
        self._plant = dynamics
        self._from_plant = [bool(r) and c.model is p for c, p, r in
                            zip(self.controllers, plants, rigid, strict=True)]
        self._bind_rows()

    def compiled_law(self) -> CompiledLaw:
        """The law's gains, error sums and flags for the compiled loop
        (:mod:`rfp_sim.sim.kernel`), which evaluates the same arithmetic in C."""
        return CompiledLaw(self._gains, self._error_sum, tuple(self._integrates),
                           tuple(self._from_plant))

    def reset(self, arm: int) -> None:
        """Take arm ``arm``'s gains at its controller's current period; clear its Σe."""
        kp, kd, ki_dt = self.controllers[arm].feedback_gains()
        self._gains[arm, 0], self._gains[arm, 1] = kp, kd
        self._gains[arm, 2] = 0.0 if ki_dt is None else ki_dt
        self._error_sum[arm] = 0.0

    def command(self, arms: Sequence[int]) -> None:
        """τ_cmd [N·m] of ``arms`` into their rows of the bound ``out``; the other rows of
        ``out`` and their Σe are left as they are."""
        (ref_q_v, state, e_e_dot, e, error_sum, gains, errors, products, kp_e, kd_e_dot,
         ki_sum, a_cmd, a_ref, rows, sum_all, sum_some) = self._bound
        np.subtract(ref_q_v, state, out=e_e_dot)  # (K, 2, n) [e, ė]
        if sum_all:  # Σe += e of the arms with an integral term
            if len(arms) == len(rows):
                error_sum += e
            else:
                error_sum[arms] += e[arms]
        elif sum_some:
            adding = [i for i in arms if self._integrates[i]]
            if adding:
                error_sum[adding] += e[adding]
        np.multiply(gains, errors, out=products)  # (K, 3, n)
        np.add(kp_e, kd_e_dot, out=a_cmd)
        a_cmd += ki_sum
        a_cmd += a_ref
        rnea = pin.rnea
        for i in arms:
            model, data, q, v, a_cmd_i, out, plant = rows[i]
            if plant is None:
                out[:] = rnea(model, data, q, v, a_cmd_i)
            else:
                plant(i, a_cmd_i, out)
