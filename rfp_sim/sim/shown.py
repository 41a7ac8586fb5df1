"""Numbers printed beside a bound: enough digits that the printed values compare as the values
do (a 50.004 mm error over a 50 mm bound is not "50 mm above 50 mm", and a 349.6 N margin
against a 350 N push is not "350 N, saturates")."""

from __future__ import annotations

import math


def _relation(a: float, b: float) -> int:
    return (a > b) - (a < b)


def shown_pair(value: float, bound: float, digits: int = 3) -> tuple[str, str]:
    """``value`` and ``bound`` in ``%g`` with the fewest significant digits (at least
    ``digits``) whose printed values are ordered as the values are."""
    if not (math.isfinite(value) and math.isfinite(bound)):
        return f"{value:.{digits}g}", f"{bound:.{digits}g}"
    want = _relation(value, bound)
    for d in range(digits, 18):
        a, b = f"{value:.{d}g}", f"{bound:.{d}g}"
        if _relation(float(a), float(b)) == want:
            return a, b
    return repr(value), repr(bound)
