r"""Torque saturation to the actuator limits, with a per-joint flag.

.. math:: \tau_{applied,i} = \min(\max(\tau_{cmd,i}, \tau_{min,i}), \tau_{max,i}), \qquad
          s_i = [\tau_{cmd,i} < \tau_{min,i}] \lor [\tau_{cmd,i} > \tau_{max,i}]

A command exactly on a limit is not flagged: the actuator delivers it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rfp_sim.errors import RfpSimError
from rfp_sim.sim.controller import ControlOutput


@dataclass(frozen=True, eq=False)
class TorqueSaturation:
    """Clip torques to [tau_min, tau_max] [N·m], each (n,)."""

    tau_min: np.ndarray
    tau_max: np.ndarray

    def __post_init__(self) -> None:
        lo = np.asarray(self.tau_min, dtype=float)
        hi = np.asarray(self.tau_max, dtype=float)
        if lo.shape != hi.shape or lo.ndim != 1:
            raise RfpSimError(f"torque limits must be two (n,) arrays, got {lo.shape}, {hi.shape}")
        if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
            raise RfpSimError(f"torque limits must satisfy tau_min <= tau_max, got {lo}, {hi}")
        object.__setattr__(self, "tau_min", lo)
        object.__setattr__(self, "tau_max", hi)

    @classmethod
    def from_robot(cls, robot: object) -> TorqueSaturation:
        """The actuator limits of a :class:`~rfp_sim.model.robot.Robot`."""
        limits = robot.limits  # type: ignore[attr-defined]
        return cls(limits.tau_min, limits.tau_max)

    def clip(self, tau_cmd: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """τ_applied, same shape as ``tau_cmd`` ((n,) or (K, n)); ``out`` may alias nothing else."""
        out = np.maximum(tau_cmd, self.tau_min, out=out)
        return np.minimum(out, self.tau_max, out=out)

    def flags(self, tau_cmd: np.ndarray) -> np.ndarray:
        """Bool array of ``tau_cmd``'s shape: True where the command is outside the limits."""
        return (tau_cmd < self.tau_min) | (tau_cmd > self.tau_max)

    def __call__(self, tau_cmd: np.ndarray) -> ControlOutput:
        tau_cmd = np.asarray(tau_cmd, dtype=float)
        return ControlOutput(tau_cmd, self.clip(tau_cmd), self.flags(tau_cmd))
