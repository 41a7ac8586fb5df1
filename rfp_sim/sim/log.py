"""Per-step arrays of one closed-loop run.

Row k is the state at t_k = k·dt at the *start* of physics step k, together with what was
applied during [t_k, t_{k+1}). A run that ended early — ``diverged`` (a numerical failure) or
``thrown_off`` its path (a physical runaway, an outcome; see :mod:`rfp_sim.sim.loop`) — holds
the ``steps_completed`` steps before the end.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np


@dataclass(frozen=True, eq=False)
class SimLog:
    """Arrays of K = ``steps_completed`` rows; n joints; forces and positions in world axes."""

    t: np.ndarray  # (K,) [s]
    q: np.ndarray  # (K, n) [rad]
    v: np.ndarray  # (K, n) [rad/s]
    q_ref: np.ndarray  # (K, n) [rad]
    v_ref: np.ndarray  # (K, n) [rad/s]
    a_ref: np.ndarray  # (K, n) [rad/s²]
    tau_cmd: np.ndarray  # (K, n) [N·m] controller output
    tau_applied: np.ndarray  # (K, n) [N·m] after saturation
    saturated: np.ndarray  # (K, n) bool
    tau_required: np.ndarray  # (K, n) [N·m] M(q) a_ref + h(q, v) of the plant: margin torque
    f_ext: np.ndarray  # (K, 3) [N] force of the environment on the EE point, world frame
    ee_planned: np.ndarray  # (K, 3) [m] FK(q_ref)
    ee_actual: np.ndarray  # (K, 3) [m] EE site position
    err_joint_rad: np.ndarray  # (K,) ‖q_ref − q‖ [rad]
    err_ee_m: np.ndarray  # (K,) ‖ee_planned − ee_actual‖ [m]
    margin_exact_n: np.ndarray  # (K,) largest-ball radius of A(q, τ_required) [N]
    margin_pinv_n: np.ndarray  # (K,) same for the pinv zonotope [N]
    inside_exact: np.ndarray  # (K,) bool: f_ext (task axes) ∈ A(q, τ_required)
    directional_margin_exact_n: np.ndarray  # (K,) [N] exit of A along f/|f|; NaN where f = 0
    directional_margin_pinv_n: np.ndarray  # (K,) [N] same for the pinv zonotope
    dt_s: float
    steps_planned: int
    steps_completed: int
    diverged: bool = False
    divergence_reason: str = ""
    thrown_off_reason: str = ""  # "" unless a physical runaway ended the run

    @property
    def thrown_off(self) -> bool:
        """A push threw the arm off its path and the run stopped there (not an error)."""
        return bool(self.thrown_off_reason)

    @property
    def duration_s(self) -> float:
        """Simulated time [s]."""
        return self.steps_completed * self.dt_s

    def arrays(self) -> dict[str, np.ndarray]:
        """The per-step arrays by name."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if isinstance(getattr(self, f.name), np.ndarray)}

    def equal(self, other: SimLog) -> bool:
        """Equality of every array (NaN equal to NaN, as in runs without margins) and flag."""
        a, b = asdict(self), asdict(other)
        return all(np.array_equal(a[k], b[k], equal_nan=True) if isinstance(a[k], np.ndarray)
                   else a[k] == b[k] for k in a)
