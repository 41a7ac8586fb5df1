r"""The controllers whose closed loop the linear method models, and their feedback gains.

The linearised response (:mod:`.response`) is derived for computed torque with a perfect model,

.. math:: \tau = M(q)\,\big(a_{ref} + K_p e + K_d \dot e + K_i \textstyle\int e\,dt\big)
          + h(q, v), \qquad e = q_{ref} - q,

whose error obeys :math:`\ddot e = -(K_p e + K_d \dot e + K_i \int e) - M^{-1} J^T f` under a
force f on the EE. A controller declares that it is such a law by having
``acceleration_gains`` — (K_p [1/s²], K_d [1/s], K_i [1/s³] or None), each (n,) — and the
``model`` its inverse dynamics is evaluated on (:class:`AccelerationFeedback`;
:class:`rfp_sim.controllers.ComputedTorque` has both). The response also needs that model to be the
plant: with a model error (an unknown payload) the loop does not follow the reference even
without a push, and the linearisation about the reference does not hold.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from rfp_sim.errors import PredictionError
from rfp_sim.model.robot import Robot
from rfp_sim.sim.controller import Controller


@runtime_checkable
class AccelerationFeedback(Protocol):
    """A computed-torque law: inverse dynamics of ``model`` at a_ref + PID feedback."""

    @property
    def model(self) -> Robot:
        """The model whose inverse dynamics the controller evaluates."""
        ...

    @property
    def acceleration_gains(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(K_p [1/s²], K_d [1/s], K_i [1/s³] or None), each (n,)."""
        ...


class FeedbackGains(NamedTuple):
    """Acceleration feedback per joint, each (n,); ``ki`` zero without integral action."""

    kp: np.ndarray  # [1/s²]
    kd: np.ndarray  # [1/s]
    ki: np.ndarray  # [1/s³]


def feedback_gains(controller: Controller, robot: Robot) -> FeedbackGains:
    """The gains of ``controller`` if the linear model covers it on the plant ``robot``.

    Raises :class:`~rfp_sim.errors.PredictionError` (saying why) for a controller that is not
    an :class:`AccelerationFeedback` law, or whose model is not the plant.
    """
    name = type(controller).__name__
    if not isinstance(controller, AccelerationFeedback):
        raise PredictionError(
            f"the linear closed-loop model covers computed-torque controllers (with "
            f"acceleration_gains, e.g. controllers.ComputedTorque), not {name}")
    if controller.model.sha256 != robot.sha256:
        raise PredictionError(
            f"the linear closed-loop model needs the controller's model to be the plant; "
            f"{name} models {controller.model!r}, the plant is {robot!r}")
    kp, kd, ki = controller.acceleration_gains
    n = robot.nq
    gains = FeedbackGains(np.asarray(kp, dtype=float), np.asarray(kd, dtype=float),
                          np.zeros(n) if ki is None else np.asarray(ki, dtype=float))
    if any(g.shape != (n,) for g in gains):
        raise PredictionError(f"{name}'s gains must each be ({n},), got "
                              f"{[g.shape for g in gains]}")
    return gains
