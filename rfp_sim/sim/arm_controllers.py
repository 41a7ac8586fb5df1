"""The :class:`~rfp_sim.sim.controller.ArmControllers` of K arms: batched where the
controllers offer it, else one :meth:`~rfp_sim.sim.controller.Controller.command` per arm.

A controller class that defines a ``batched(controllers)`` class method itself (all K
controllers of exactly that class) evaluates the K laws in one go; mixed classes or classes
without it fall back to :class:`PerArm`, which calls each arm's own controller — so those
controllers carry their state (integrators, filters) per object, and one object must not
serve two arms.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rfp_sim.errors import SimulationError
from rfp_sim.sim.controller import ArmControllers, Controller


class PerArm:
    """K controllers called one by one (any :class:`Controller`)."""

    def __init__(self, controllers: Sequence[Controller]) -> None:
        if len({id(c) for c in controllers}) != len(controllers):
            raise SimulationError(
                f"each arm needs its own {type(controllers[0]).__name__} object (it keeps its "
                "state per object); pass K controllers, or one that offers batched()")
        self.controllers = tuple(controllers)
        self._rows: list[tuple] = []

    def bind(self, state: np.ndarray, reference: np.ndarray, out: np.ndarray) -> None:
        """Per arm, views of its rows (see :class:`ArmControllers`)."""
        self._rows = [(c.command, state[i, 0], state[i, 1], reference[i, 0], reference[i, 1],
                       reference[i, 2], out[i]) for i, c in enumerate(self.controllers)]

    def reset(self, arm: int) -> None:
        """Nothing to take: each controller was reset by the loop."""

    def command(self, arms: Sequence[int]) -> None:
        """Each arm's ``command`` on its rows (see :class:`ArmControllers`)."""
        rows = self._rows
        for i in arms:
            command, q, v, q_ref, v_ref, a_ref, out = rows[i]
            out[:] = command(q, v, q_ref, v_ref, a_ref)


def arm_controllers(controllers: Sequence[Controller]) -> ArmControllers:
    """One :class:`ArmControllers` for ``controllers`` (one per arm; module docstring)."""
    kind = type(controllers[0])
    own = "batched" in vars(kind)  # the class's own: a subclass may change the law
    if own and all(type(c) is kind for c in controllers):
        batched: ArmControllers = kind.batched(controllers)  # type: ignore[attr-defined]
        return batched
    return PerArm(controllers)
