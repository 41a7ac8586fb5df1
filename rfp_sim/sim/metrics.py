"""Scalar summary of one run: what the scenario tables print and the metrics JSON holds."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from rfp_sim.plan.static_torques import torque_ratio
from rfp_sim.sim.log import SimLog

if TYPE_CHECKING:
    from rfp_sim.model.robot import Limits


@dataclass(frozen=True)
class RunSummary:
    """Numbers of one run; ``None`` where a value does not exist (no steps)."""

    steps_planned: int
    steps_completed: int
    duration_s: float
    diverged: bool  # a numerical failure ended the run
    divergence_reason: str
    max_err_joint_rad: float | None
    rms_err_joint_rad: float | None
    max_err_ee_m: float | None
    rms_err_ee_m: float | None
    saturated_pct_per_joint: list[float]  # per joint, % of steps with it saturated
    saturated_pct: float  # % of steps with at least one joint saturated
    min_margin_exact_n: float | None
    min_margin_pinv_n: float | None
    max_f_ext_n: float | None
    impulse_ns: float  # ∫|f| dt [N·s]
    time_outside_exact_s: float  # time with f_ext outside A(q, τ_required) [s]
    # per joint, max over steps of |τ| normalised by the limits (±1 on them; τ/τ_lim for
    # symmetric limits, see rfp_sim.plan.static_torques.torque_ratio); None without limits or steps
    peak_tau_applied_ratio: list[float] | None = None
    peak_tau_cmd_ratio: list[float] | None = None
    thrown_off: bool = False  # a physical runaway ended the run (an outcome, not an error)
    thrown_off_reason: str = ""

    def to_dict(self) -> dict:
        return asdict(self)

    def ending(self) -> str:
        """How the run ended, in words: to its end, thrown off its path (an outcome) or
        diverged (a numerical failure), with the step it stopped at."""
        at = f"at step {self.steps_completed} of {self.steps_planned}"
        if self.diverged:
            return f"diverged {at}"
        if self.thrown_off:
            return f"thrown off its path {at}"
        return "ran to its end"


def _stat(values: np.ndarray, fn) -> float | None:
    return float(fn(values)) if values.size else None


def _peak_ratio(tau: np.ndarray, limits: Limits | None) -> list[float] | None:
    if limits is None or tau.shape[0] == 0:
        return None
    ratio = np.abs(torque_ratio(tau, limits.tau_min, limits.tau_max))  # (K, n)
    return [float(x) for x in ratio.max(axis=0)]


def summarize(log: SimLog, limits: Limits | None = None) -> RunSummary:
    """Max/RMS tracking errors, saturation share per joint, margins, force and admissibility;
    with the robot's ``limits`` also the peak |τ_applied| and |τ_cmd| per joint over them."""
    f_norm = np.linalg.norm(log.f_ext, axis=1)  # (K,)
    n = log.q.shape[1]
    sat = 100.0 * log.saturated.mean(axis=0) if log.steps_completed else np.zeros(n)
    sat_any = 100.0 * float(log.saturated.any(axis=1).mean()) if log.steps_completed else 0.0
    return RunSummary(
        steps_planned=log.steps_planned,
        steps_completed=log.steps_completed,
        duration_s=log.duration_s,
        diverged=log.diverged,
        divergence_reason=log.divergence_reason,
        max_err_joint_rad=_stat(log.err_joint_rad, np.max),
        rms_err_joint_rad=_stat(log.err_joint_rad, lambda x: np.sqrt(np.mean(x * x))),
        max_err_ee_m=_stat(log.err_ee_m, np.max),
        rms_err_ee_m=_stat(log.err_ee_m, lambda x: np.sqrt(np.mean(x * x))),
        saturated_pct_per_joint=[float(x) for x in sat],
        saturated_pct=sat_any,
        min_margin_exact_n=_stat(log.margin_exact_n, np.min),
        min_margin_pinv_n=_stat(log.margin_pinv_n, np.min),
        max_f_ext_n=_stat(f_norm, np.max),
        impulse_ns=float(f_norm.sum() * log.dt_s),
        time_outside_exact_s=float((~log.inside_exact).sum() * log.dt_s),
        peak_tau_applied_ratio=_peak_ratio(log.tau_applied, limits),
        peak_tau_cmd_ratio=_peak_ratio(log.tau_cmd, limits),
        thrown_off=log.thrown_off,
        thrown_off_reason=log.thrown_off_reason,
    )
