r"""Per-trajectory aggregates of a study table.

For each trajectory: episodes, failures and the failure rate p̂ = failures / episodes with its
95 % Wilson score interval

.. math:: \frac{\hat p + \frac{z^2}{2N} \pm z\sqrt{\frac{\hat p(1-\hat p)}{N}
          + \frac{z^2}{4N^2}}}{1 + \frac{z^2}{N}}, \qquad z = 1.96,

(which stays inside [0, 1] and is not empty at p̂ = 0 or 1, unlike the normal approximation);
the saturation rate (share of episodes in which some joint saturated) and the mean % of steps
saturated; quantiles (50, 90, 99 %) of the max EE tracking error; the smallest exact margin.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pyarrow as pa

Z_95 = 1.959963984540054  # standard normal quantile at 0.975
QUANTILES = (0.5, 0.9, 0.99)


def wilson_interval(failures: int, episodes: int, z: float = Z_95) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial rate (0, 1 for no episodes)."""
    if episodes <= 0:
        return 0.0, 1.0
    p, n = failures / episodes, float(episodes)
    centre = p + z * z / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    scale = 1 + z * z / n
    return max(0.0, (centre - half) / scale), min(1.0, (centre + half) / scale)


_KINDS = (("EE tracking", "tracking"), ("torque saturated", "saturation"),
          ("thrown off", "thrown off"), ("diverged", "diverged"), ("error", "error"))


def _kind(reason: str) -> str:
    """tracking, saturation, thrown off (a physical runaway), diverged (numerical) or error
    (see :mod:`rfp_sim.sim.failure`)."""
    return next((kind for prefix, kind in _KINDS if reason.startswith(prefix)), "other")


def _finite(values: np.ndarray) -> np.ndarray:
    return values[np.isfinite(values)]


def per_trajectory(table: pa.Table) -> dict[str, dict[str, Any]]:
    """The aggregates above, by trajectory label (in the table's order)."""
    cols = table.to_pydict()
    labels = list(dict.fromkeys(cols["trajectory"]))
    out: dict[str, dict[str, Any]] = {}
    for label in labels:
        idx = [i for i, t in enumerate(cols["trajectory"]) if t == label]
        failed = np.array([cols["failed"][i] for i in idx], dtype=bool)
        sat = np.array([cols["saturated_pct"][i] for i in idx], dtype=float)
        err = _finite(np.array([cols["max_err_ee_m"][i] for i in idx], dtype=float))
        margin = _finite(np.array([cols["min_margin_exact_n"][i] for i in idx], dtype=float))
        low, high = wilson_interval(int(failed.sum()), len(idx))
        reasons: dict[str, int] = {}
        for i in idx:
            reason = _kind(str(cols["failure_reason"][i])) if cols["failed"][i] else ""
            if reason:
                reasons[reason] = reasons.get(reason, 0) + 1
        out[label] = {
            "episodes": len(idx), "failures": int(failed.sum()),
            "failure_rate": float(failed.mean()) if idx else float("nan"),
            "failure_rate_ci95": [low, high], "failure_kinds": reasons,
            "saturation_rate": float(np.mean(_finite(sat) > 0)) if _finite(sat).size else None,
            "saturated_pct_mean": float(np.mean(_finite(sat))) if _finite(sat).size else None,
            "max_err_ee_m_quantiles": {f"q{round(q * 100)}": float(np.quantile(err, q))
                                       for q in QUANTILES} if err.size else None,
            "min_margin_exact_n": float(margin.min()) if margin.size else None,
        }
    return out
