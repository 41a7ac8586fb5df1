"""Callables the closed loop runs around each MuJoCo integration step (tests, probes)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco

#: A hook gets the step index and the live MjData; it may read or change the data.
StepHook = Callable[[int, mujoco.MjData], None]


@dataclass(frozen=True)
class StepHooks:
    """Callables run right before and right after each ``mj_step2``."""

    before_step: Sequence[StepHook] = ()
    after_step: Sequence[StepHook] = ()
