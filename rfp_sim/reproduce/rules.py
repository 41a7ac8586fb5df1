"""The verdict rules: pure functions from counted or measured facts to an outcome.

Every claim of the report names one of these rules and its thresholds in one sentence
(:mod:`.claims`), written before any number is computed; a section counts the cases and calls
the rule. The thresholds are the rules' parameters, never fitted to a run:

* :func:`count_rule` — a claim made about every case, tested case by case: holds in at least
  80 % of the cases (⌈0.8 n⌉ of n), fails in at most 20 % (⌊0.2 n⌋), partly otherwise;
* :func:`all_rule` — a claim about all cases that one exception breaks: holds in all, fails in
  at most half, partly otherwise;
* :func:`majority_rule` — a claim about "the majority": holds in more than half, fails in at
  most a quarter, partly otherwise;
* :func:`threshold_rule` — a claimed size: holds at or above the threshold, fails below it;
* :func:`pair_rule` — two findings both needed (holds: both; fails: neither; partly: one).

No cases give "not run": a rule never decides on nothing.
"""

from __future__ import annotations

import math

from rfp_sim.errors import RfpSimError
from rfp_sim.reproduce.section import Outcome

#: :func:`count_rule`'s shares: holds at or above, fails at or below.
HOLD_SHARE, FAIL_SHARE = 0.8, 0.2


def _check(k: int, n: int) -> None:
    if not (0 <= k <= n):
        raise RfpSimError(f"a rule needs 0 <= cases held <= cases, got {k} of {n}")


def count_rule(k: int, n: int) -> Outcome:
    """Holds if k ≥ ⌈0.8 n⌉, fails if k ≤ ⌊0.2 n⌋, partly otherwise (n = 5: holds from 4,
    fails at 1 or 0); "not run" for n = 0."""
    _check(k, n)
    if n == 0:
        return "not run"
    if k >= math.ceil(HOLD_SHARE * n - 1e-9):
        return "holds"
    return "fails" if k <= math.floor(FAIL_SHARE * n + 1e-9) else "partly"


def all_rule(k: int, n: int) -> Outcome:
    """Holds if k = n, fails if k ≤ n / 2, partly otherwise; "not run" for n = 0."""
    _check(k, n)
    if n == 0:
        return "not run"
    return "holds" if k == n else "fails" if 2 * k <= n else "partly"


def majority_rule(k: int, n: int) -> Outcome:
    """Holds if k > n / 2, fails if k ≤ n / 4, partly otherwise; "not run" for n = 0."""
    _check(k, n)
    if n == 0:
        return "not run"
    return "holds" if 2 * k > n else "fails" if 4 * k <= n else "partly"


def threshold_rule(value: float | None, threshold: float) -> Outcome:
    """Holds if value ≥ threshold, fails otherwise (also for NaN); "not run" for None."""
    if value is None:
        return "not run"
    return "holds" if value >= threshold else "fails"


def pair_rule(first: bool | None, second: bool | None) -> Outcome:
    """Holds if both findings hold, fails if neither does, partly if one; "not run" if
    either is undecided (None)."""
    if first is None or second is None:
        return "not run"
    return "holds" if first and second else "partly" if first or second else "fails"


def within_factor(value: float, reference: float, factor: float) -> bool:
    """value / reference in [1 / factor, factor] (both positive)."""
    if not (value > 0 and reference > 0 and factor >= 1):
        return False
    return 1.0 / factor <= value / reference <= factor
