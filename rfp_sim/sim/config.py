"""Simulation settings (dm_control style: the control step is a whole number of physics steps)."""

from __future__ import annotations

from dataclasses import dataclass

from rfp_sim.errors import SimulationError

#: Relative tolerance when checking that the control period is a multiple of dt.
_MULTIPLE_RTOL = 1e-9


@dataclass(frozen=True)
class SimConfig:
    """Physics step, control period, duration and divergence bounds.

    ``control_period_s`` None means the controller runs every physics step; otherwise it must be
    a whole multiple of ``dt_s`` and τ is held (zero-order) in between. ``duration_s`` None
    means the trajectory's duration. The run ends when a joint speed exceeds
    ``runaway_speed_factor`` × its v_max (or ``runaway_speed_rad_s`` where v_max is infinite):
    as diverged if the energy balance shows energy nothing supplied, else as thrown off its
    path (:mod:`rfp_sim.sim.loop`); NaN and MuJoCo's instability warnings are divergences.
    ``check_every`` steps is how often the (vectorised) speed check runs.
    ``compute_margins`` False skips the Jacobians, required torques and margins (their arrays
    are then NaN / False) — for benchmarks and long runs.
    ``integrator_consistent_reference`` gives the controller v_ref half a step early, matching
    MuJoCo's semi-implicit Euler (see :mod:`rfp_sim.sim.simulate`).
    """

    dt_s: float = 1e-3
    control_period_s: float | None = None
    duration_s: float | None = None
    runaway_speed_factor: float = 10.0
    runaway_speed_rad_s: float = 100.0
    check_every: int = 10
    compute_margins: bool = True
    integrator_consistent_reference: bool = True

    def __post_init__(self) -> None:
        if not (self.dt_s > 0 and self.dt_s <= 0.1):
            raise SimulationError(f"dt_s must be in (0, 0.1] s, got {self.dt_s}")
        if self.control_period_s is not None:
            ratio = self.control_period_s / self.dt_s
            if ratio < 1 - _MULTIPLE_RTOL or abs(ratio - round(ratio)) > _MULTIPLE_RTOL * ratio:
                raise SimulationError(
                    f"control_period_s = {self.control_period_s} s must be a whole multiple of "
                    f"dt_s = {self.dt_s} s (ratio {ratio:.6g})"
                )
        if self.duration_s is not None and not self.duration_s > 0:
            raise SimulationError(f"duration_s must be positive, got {self.duration_s}")
        if not (self.runaway_speed_factor > 0 and self.runaway_speed_rad_s > 0):
            raise SimulationError("runaway speed bounds must be positive")
        if self.check_every < 1:
            raise SimulationError(f"check_every must be >= 1 step, got {self.check_every}")

    @property
    def control_every(self) -> int:
        """Physics steps per control step."""
        if self.control_period_s is None:
            return 1
        return round(self.control_period_s / self.dt_s)

    def num_steps(self, trajectory_duration_s: float) -> int:
        """Physics steps of a run: ``duration_s`` (or the trajectory's) divided by dt."""
        duration = self.duration_s if self.duration_s is not None else trajectory_duration_s
        return max(1, round(duration / self.dt_s))
