"""What an objective builder returns: the minimised cost and the paper's reported value."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as cs
import numpy as np


@dataclass
class ObjectiveTerm:
    """Minimised ``cost`` (SX, or built on MX by ``mx_cost``) and the paper's ``value``.

    ``initial`` fills extra variable blocks from a guess of the trajectory blocks with their
    tight values (at which ``cost`` is the objective of the guess); the solver starts them at
    ``interior`` times those (:meth:`start`), strictly inside their constraints.
    ``limited_memory`` asks the solver for an L-BFGS Hessian (objectives through callbacks).
    """

    cost: cs.SX | None
    value: cs.SX | None
    sense: str  # "min" or "max": value = cost (min) or value = −cost (max)
    initial: Callable[[dict[str, np.ndarray]], dict[str, np.ndarray]] = field(
        default=lambda guess: {})
    mx_cost: Callable[[cs.MX], cs.MX] | None = None
    limited_memory: bool = False
    interior: float = 1.0

    def start(self, guess: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The extra blocks the solver starts from: ``interior`` × ``initial(guess)``."""
        return {name: self.interior * block for name, block in self.initial(guess).items()}
