"""When a tracked run counts as failed: a tracking error, a saturation too long, a runaway.

One definition for the environment (which checks it block by block as it steps and terminates
the episode) and the studies (which check a whole log): a run fails at the first step k where

- the EE tracking error ‖FK(q_ref) − p_EE‖ exceeds ``max_err_ee_m`` [m], or
- some joint has been saturated at every one of the last ``max_saturated_s`` [s] of steps, or
- the arm was thrown off its path (a joint beyond its runaway speed with the energy balance
  holding: an outcome, see :mod:`rfp_sim.sim.loop`), or
- the simulation diverged (a numerical failure: NaN, MuJoCo's instability warnings, energy
  that nothing supplied) — an error of the simulation rather than a result, which the reason
  (``"diverged: ..."``) and the log's ``diverged`` flag keep apart.

:class:`FailureMonitor` carries the length of the current saturated streak between blocks, so
checking a log in one block or in many gives the same step and reason.

Each failure has a :class:`FailureKind` beside its free-text reason — one member per way of
failing above, plus ``none`` for a run that did not fail — the category a study's table
(``failure_kind``) and summary count by.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from rfp_sim.errors import RfpSimError
from rfp_sim.sim.log import SimLog
from rfp_sim.sim.shown import shown_pair


@dataclass(frozen=True)
class FailureCriteria:
    """Bounds of a failed run: EE error [m] and continuous saturation [s] (inf: never)."""

    max_err_ee_m: float = 0.05
    max_saturated_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ("max_err_ee_m", "max_saturated_s"):
            value = getattr(self, name)
            if math.isnan(value) or not value > 0:
                raise RfpSimError(f"failure bound {name} must be positive, got {value}")


class FailureKind(StrEnum):
    """How a run failed: the criteria of the module docstring, in that order (``none``: it
    did not)."""

    NONE = "none"
    TRACKING = "tracking"  # EE tracking error above max_err_ee_m
    SATURATED = "saturated"  # a joint saturated for max_saturated_s in a row
    THROWN_OFF = "thrown_off"  # a physical runaway: an outcome
    DIVERGED = "diverged"  # a numerical failure of the simulation


#: Every failure kind's name, in :class:`FailureKind` order (the categories of a table).
FAILURE_KINDS: tuple[str, ...] = tuple(kind.value for kind in FailureKind)


@dataclass(frozen=True)
class Failure:
    """The first failed step (index into the log), why (in words) and its kind."""

    step: int
    reason: str
    kind: FailureKind


class FailureMonitor:
    """Checks consecutive blocks of a run at ``dt_s`` [s] per step against ``criteria``."""

    def __init__(self, criteria: FailureCriteria, dt_s: float) -> None:
        self.criteria = criteria
        self.dt_s = dt_s
        limit = criteria.max_saturated_s / dt_s
        self._streak_limit = math.inf if math.isinf(limit) else max(1, math.ceil(limit - 1e-9))
        self._streak = 0  # saturated steps in a row before the current block
        self._offset = 0  # steps already checked

    def update(self, err_ee_m: np.ndarray, saturated_any: np.ndarray | np.bool_
               ) -> Failure | None:
        """Next block: EE errors (B,) [m] and whether any joint saturated (B,) at each step."""
        offset, self._offset = self._offset, self._offset + len(err_ee_m)
        first = len(err_ee_m)
        reason, kind = "", FailureKind.NONE
        bound = self.criteria.max_err_ee_m
        if first and not np.maximum.reduce(err_ee_m) <= bound:  # the max is NaN if one is
            first = int(np.flatnonzero(~(err_ee_m <= bound))[0])  # NaN fails too
            reason = f"EE tracking error {above(float(err_ee_m[first]) * 1e3, bound * 1e3, 'mm')}"
            kind = FailureKind.TRACKING
        sat = np.asarray(saturated_any, dtype=bool)
        streaks = math.isfinite(self._streak_limit) and sat.size > 0
        if streaks and not np.logical_or.reduce(sat, axis=None):
            self._streak = 0  # what _streaks gives for a block without saturation
        elif streaks:
            run = _streaks(sat, self._streak)
            long_enough = np.flatnonzero(run >= self._streak_limit)
            if long_enough.size and long_enough[0] < first:
                first, kind = int(long_enough[0]), FailureKind.SATURATED
                reason = (f"torque saturated for {self.criteria.max_saturated_s * 1e3:.3g} ms "
                          f"in a row")
            self._streak = int(run[-1])
        return Failure(offset + first, reason, kind) if reason else None

    def update_clean(self, steps: int) -> None:
        """:meth:`update` of a block of ``steps`` steps known to have no EE error above the
        bound and no saturation: no failure, and any saturation streak ends."""
        self._offset += steps
        if steps > 0 and math.isfinite(self._streak_limit):
            self._streak = 0

    def check(self, log: SimLog) -> Failure | None:
        """The first failure of a whole log (a runaway last: it ends the log)."""
        found = self.update(log.err_ee_m, np.any(log.saturated, axis=1))
        if found is None:
            return stopped_failure(log.steps_completed, log.divergence_reason,
                                   log.thrown_off_reason)
        return found


def stopped_failure(step: int, divergence_reason: str, thrown_off_reason: str
                    ) -> Failure | None:
    """The failure of a run that ended early at ``step``, if it did."""
    if divergence_reason:
        return Failure(step, f"diverged: {divergence_reason}", FailureKind.DIVERGED)
    if thrown_off_reason:
        return Failure(step, f"thrown off its path: {thrown_off_reason}",
                       FailureKind.THROWN_OFF)
    return None


def above(value: float, bound: float, unit: str) -> str:
    """``"<value> <unit> above <bound> <unit>"`` with enough digits that the printed value
    exceeds the printed bound (a 50.004 mm error over a 50 mm bound is not "50 mm above
    50 mm")."""
    if not np.isfinite(value):
        return f"{value} {unit} (not finite), bound {bound:.3g} {unit}"
    shown, limit = shown_pair(value, bound)
    return f"{shown} {unit} above {limit} {unit}"


def _streaks(flags: np.ndarray, carry: int) -> np.ndarray:
    """Length of the run of True ending at each index (B,), continuing ``carry`` before."""
    idx = np.arange(flags.size)
    last_false = np.maximum.accumulate(np.where(flags, -1, idx))  # (B,)
    run = idx - last_false
    return np.where(last_false < 0, run + carry, run)
