"""Scalar summary of one run: what the scenario tables print and the metrics JSON holds."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from rfp_sim.sim.log import SimLog


@dataclass(frozen=True)
class RunSummary:
    """Numbers of one run; ``None`` where a value does not exist (no steps)."""

    steps_planned: int
    steps_completed: int
    duration_s: float
    diverged: bool
    divergence_reason: str
    max_err_joint_rad: float | None
    rms_err_joint_rad: float | None
    max_err_ee_m: float | None
    rms_err_ee_m: float | None
    saturated_pct: list[float]  # per joint, % of steps
    saturated_any_pct: float  # % of steps with at least one joint saturated
    min_margin_exact_n: float | None
    min_margin_pinv_n: float | None
    max_f_ext_n: float | None
    impulse_ns: float  # ∫|f| dt [N·s]
    time_outside_exact_s: float  # time with f_ext outside A(q, τ_required) [s]

    def to_dict(self) -> dict:
        return asdict(self)


def _stat(values: np.ndarray, fn) -> float | None:
    return float(fn(values)) if values.size else None


def summarize(log: SimLog) -> RunSummary:
    """Max/RMS tracking errors, saturation share per joint, margins, force and admissibility."""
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
        saturated_pct=[float(x) for x in sat],
        saturated_any_pct=sat_any,
        min_margin_exact_n=_stat(log.margin_exact_n, np.min),
        min_margin_pinv_n=_stat(log.margin_pinv_n, np.min),
        max_f_ext_n=_stat(f_norm, np.max),
        impulse_ns=float(f_norm.sum() * log.dt_s),
        time_outside_exact_s=float((~log.inside_exact).sum() * log.dt_s),
    )
