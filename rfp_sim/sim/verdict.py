r"""What a simulated run did: the verdict every report prints, computed from the log alone.

Verdict rule (the demo, ``rfp-sim scenario``, the recordings' status text):

- **diverged** — the simulation failed numerically (NaN, a state MuJoCo rejected, energy that
  nothing supplied; :mod:`rfp_sim.sim.loop`): no physical verdict.
- **failed** — the run met a failure of :class:`~rfp_sim.sim.failure.FailureCriteria` (the EE
  tracking error above its bound, a joint saturated for its bound in a row, or a runaway);
  with the first failure's reason and instant. It was **thrown off its path** if the EE error
  exceeded the bound at any step or a runaway stopped it; **recovered** says that the EE error
  was back within the bound at the end of a completed run.
- **resisted** — no joint saturated and the EE error stayed within the bound.
- **saturated, held its path** — some joint saturated but the run did not fail.

Beside the verdict, the facts it rests on: the first saturated step (instant [s] of plan time,
joints counted from 1) and how long some joint was saturated [s]; the time the force was
outside the exact admissible set of the logged state and when it first left it; the peak EE
tracking error [m] and its instant; the first step a joint was beyond its range limit (where
MuJoCo's limit constraint acts, joints from 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rfp_sim.sim.failure import Failure, FailureCriteria, FailureMonitor, above
from rfp_sim.sim.log import SimLog
from rfp_sim.sim.shown import shown_pair

RESISTED, HELD, FAILED, DIVERGED = "resisted", "saturated, held its path", "failed", "diverged"


@dataclass(frozen=True)
class RunVerdict:
    """The verdict of one run and the facts it rests on (times are plan times [s])."""

    outcome: str  # RESISTED, HELD, FAILED or DIVERGED
    criteria: FailureCriteria
    failure: Failure | None
    failure_s: float | None
    thrown_off: bool  # failed by tracking error or runaway
    recovered: bool  # failed, completed, and the final EE error within the bound
    divergence_reason: str
    thrown_off_reason: str  # why a runaway stopped the run ("" if none did)
    first_saturation_s: float | None
    first_saturated_joints: tuple[int, ...]  # counted from 1
    saturated_s: float  # time with some joint saturated
    outside_exact_s: float
    first_outside_exact_s: float | None
    peak_err_ee_m: float | None
    peak_err_ee_s: float | None
    range_limit_s: float | None
    range_limit_joints: tuple[int, ...]  # counted from 1
    steps_completed: int
    steps_planned: int

    @property
    def saturated(self) -> bool:
        return self.first_saturation_s is not None

    @property
    def resisted(self) -> bool:
        """No joint saturated and the EE error stayed within the bound (not diverged)."""
        return self.outcome == RESISTED

    def headline(self) -> str:
        """One line: the outcome and its main fact."""
        if self.outcome == DIVERGED:
            return f"diverged (numerical failure: {self.divergence_reason})"
        if self.outcome == FAILED and self.failure is not None:
            first = f"first failure at t = {self.failure_s:.3f} s: {self.failure.reason}"
            if not self.thrown_off:
                return f"failed ({first}); {self._error()}"
            how = (f"a runaway stopped the run ({self.thrown_off_reason.split(';')[0]})"
                   if self.thrown_off_reason else self._error())
            back = (f", back within {self.criteria.max_err_ee_m * 1e3:g} mm by the end"
                    if self.recovered else "")
            return f"thrown off its path: {how}{back}; {first}"
        if self.outcome == HELD:
            return (f"saturated ({_joints(self.first_saturated_joints)} first at "
                    f"t = {self.first_saturation_s:.3f} s, {self.saturated_s:.3f} s in all), "
                    "held its path")
        return "resisted: no joint saturated, EE error within " \
               f"{self.criteria.max_err_ee_m * 1e3:g} mm"

    def _error(self) -> str:
        """The peak EE error against the bound, e.g. ``EE error up to 87.4 mm (bound 50 mm)``."""
        if self.peak_err_ee_m is None:
            return "no EE error logged"
        peak, bound = self.peak_err_ee_m * 1e3, self.criteria.max_err_ee_m * 1e3
        if peak > bound:
            return f"EE error up to {above(peak, bound, 'mm')}"
        shown, limit = shown_pair(peak, bound)
        return f"EE error up to {shown} mm (bound {limit} mm)"

    def lines(self) -> list[str]:
        """The verdict and each fact, one per line."""
        out = [f"verdict: {self.headline()}"]
        if self.saturated:
            out.append(f"saturated: yes, {_joints(self.first_saturated_joints)} first at "
                       f"t = {self.first_saturation_s:.3f} s; some joint saturated for "
                       f"{self.saturated_s:.3f} s")
        else:
            out.append("saturated: no")
        if self.first_outside_exact_s is not None:
            out.append(f"outside the exact admissible set: {self.outside_exact_s:.3f} s, from "
                       f"t = {self.first_outside_exact_s:.3f} s")
        else:
            out.append("outside the exact admissible set: never")
        if self.peak_err_ee_m is not None:
            peak, bound = shown_pair(self.peak_err_ee_m * 1e3, self.criteria.max_err_ee_m * 1e3)
            out.append(f"peak EE tracking error: {peak} mm at t = {self.peak_err_ee_s:.3f} s "
                       f"(failure bound {bound} mm)")
        if self.range_limit_s is not None:
            out.append(f"range limit: {_joints(self.range_limit_joints)} reached it at "
                       f"t = {self.range_limit_s:.3f} s")
        else:
            out.append("range limit: not reached")
        if self.steps_completed < self.steps_planned:
            why = (f", thrown off its path: {self.thrown_off_reason}" if self.thrown_off_reason
                   else " (diverged)" if self.divergence_reason else "")
            out.append(f"stopped after {self.steps_completed} of {self.steps_planned} "
                       f"steps{why}")
        return out


def _joints(joints: tuple[int, ...]) -> str:
    """``"joint 4"`` or ``"joints 2, 4, 6"``."""
    return ("joint " if len(joints) == 1 else "joints ") + ", ".join(str(j) for j in joints)


def _first(flags: np.ndarray) -> int | None:
    """Index of the first True of (K,) flags, or None."""
    return int(np.argmax(flags)) if flags.any() else None


def judge(log: SimLog, q_min: np.ndarray, q_max: np.ndarray,
          criteria: FailureCriteria | None = None) -> RunVerdict:
    """The verdict of ``log`` (module docstring); ``q_min``, ``q_max`` (n,) [rad] are the
    joint range (±inf where unlimited)."""
    criteria = criteria or FailureCriteria()
    t, dt = log.t, log.dt_s
    failure = FailureMonitor(criteria, dt).check(log)
    sat_any = np.asarray(log.saturated.any(axis=1))  # (K,)
    k_sat = _first(sat_any)
    outside = ~log.inside_exact & np.isfinite(log.margin_exact_n)  # (K,) without margins: never
    k_out = _first(outside)
    beyond = (log.q < q_min) | (log.q > q_max)  # (K, n)
    k_range = _first(np.asarray(beyond.any(axis=1)))
    err = log.err_ee_m
    k_peak = int(np.nanargmax(err)) if err.size and np.isfinite(err).any() else None
    completed = log.steps_completed == log.steps_planned
    thrown = log.thrown_off or (k_peak is not None and err[k_peak] > criteria.max_err_ee_m)
    if log.diverged:
        outcome = DIVERGED
    elif failure is not None:
        outcome = FAILED
    elif k_sat is not None:
        outcome = HELD
    else:
        outcome = RESISTED
    return RunVerdict(
        outcome=outcome, criteria=criteria, failure=failure,
        failure_s=float(t[0] + failure.step * dt) if failure and len(t) else None,
        thrown_off=thrown and outcome == FAILED,  # an EE error above the bound is a failure
        recovered=(outcome == FAILED and completed and bool(err.size)
                   and bool(err[-1] <= criteria.max_err_ee_m)),
        divergence_reason=log.divergence_reason, thrown_off_reason=log.thrown_off_reason,
        first_saturation_s=None if k_sat is None else float(t[k_sat]),
        first_saturated_joints=() if k_sat is None else
        tuple(int(j) + 1 for j in np.flatnonzero(log.saturated[k_sat])),
        saturated_s=float(sat_any.sum() * dt),
        outside_exact_s=float(outside.sum() * dt),
        first_outside_exact_s=None if k_out is None else float(t[k_out]),
        peak_err_ee_m=None if k_peak is None else float(err[k_peak]),
        peak_err_ee_s=None if k_peak is None else float(t[k_peak]),
        range_limit_s=None if k_range is None else float(t[k_range]),
        range_limit_joints=() if k_range is None else
        tuple(int(j) + 1 for j in np.flatnonzero(beyond[k_range])),
        steps_completed=log.steps_completed, steps_planned=log.steps_planned)
