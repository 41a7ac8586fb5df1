r"""Per-trajectory aggregates of a study table, with intervals only where episodes vary.

An episode's only randomness is its seeded disturbance draw (the plant, controller and loop
are deterministic). A setting (cell of the sweep grid) whose disturbance does not vary with the
seed (:func:`seeded_variation`: an impulse, a step, a constant) gives identical replicates: its
failure rate is a value, 0 or 1, and no interval is reported. Where the disturbance is random,
the replicates are independent Bernoulli trials and the cell's failure rate
p̂ = failures / episodes gets its 95 % Wilson score interval

.. math:: \frac{\hat p + \frac{z^2}{2N} \pm z\sqrt{\frac{\hat p(1-\hat p)}{N}
          + \frac{z^2}{4N^2}}}{1 + \frac{z^2}{N}}, \qquad z = 1.96,

(which stays inside [0, 1] and is not empty at p̂ = 0 or 1, unlike the normal approximation).

For each trajectory: episodes, failures and the failure rate over all its episodes — with the
cell's interval when the study has one cell with seeded variation; over a sweep the rate is the
share of the grid's episodes that failed, a description of the grid rather than an estimate,
so it has none — and ``failure_rate_interval`` says which; ``cells``, per setting, the same
with each cell's own interval; ``failure_kinds``, the failed episodes counted by their
``failure_kind`` (:data:`~rfp_sim.sim.failure.FAILURE_KINDS`: a push that throws the arm off
its path is a failure; ``diverged`` is a numerical failure of the simulation); the saturation
rate (share of episodes in which some joint saturated) and the mean % of steps saturated;
quantiles (50, 90, 99 %) of the max EE tracking error; the smallest exact margin.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa

from rfp_sim.sim.failure import FAILURE_KINDS

if TYPE_CHECKING:
    from rfp_sim.disturbance.specs import DisturbanceSpec
    from rfp_sim.study.spec import StudySpec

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


def _finite(values: np.ndarray) -> np.ndarray:
    return values[np.isfinite(values)]


#: Samples per second of the force histories :func:`seeded_variation` compares.
_VARIATION_HZ = 1000.0


def seeded_variation(disturbance: DisturbanceSpec, duration_s: float) -> bool:
    """Whether episodes of ``disturbance`` over ``duration_s`` [s] vary with their seed: two
    draws from different seeds give different force histories on a 1 ms grid."""
    t = np.arange(0.0, duration_s, 1.0 / _VARIATION_HZ)
    draws = [disturbance.draw(np.random.default_rng(seed), duration_s) for seed in (1, 2)]
    if draws[0] is None or draws[1] is None:
        return False
    return not np.array_equal(draws[0].force_world(t), draws[1].force_world(t))


def seeded_settings(spec: StudySpec) -> dict[int, bool]:
    """:func:`seeded_variation` of each setting index of ``spec`` (its first trajectory's
    duration; every trajectory of a setting shares its disturbance)."""
    out: dict[int, bool] = {}
    for task in spec.tasks():
        if task.setting not in out:
            duration = spec.trajectories[0].trajectory.duration
            out[task.setting] = seeded_variation(task.disturbance, duration)
    return out


def _rate(failed: np.ndarray, seeded: bool) -> dict[str, Any]:
    """Episodes, failures, rate and (seeded only) its Wilson interval of one cell."""
    n, k = len(failed), int(failed.sum())
    return {"episodes": n, "failures": k, "failure_rate": k / n if n else float("nan"),
            "deterministic": not seeded,
            "failure_rate_ci95": list(wilson_interval(k, n)) if seeded and n else None}


def per_trajectory(table: pa.Table, seeded: Mapping[int, bool] | None = None
                   ) -> dict[str, dict[str, Any]]:
    """The aggregates above, by trajectory label (in the table's order). ``seeded`` maps each
    setting index to whether its episodes vary with the seed (:func:`seeded_settings`); None
    treats every setting as seeded."""
    cols = table.to_pydict()
    labels = list(dict.fromkeys(cols["trajectory"]))
    out: dict[str, dict[str, Any]] = {}
    for label in labels:
        idx = [i for i, t in enumerate(cols["trajectory"]) if t == label]
        failed = np.array([cols["failed"][i] for i in idx], dtype=bool)
        sat = np.array([cols["saturated_pct"][i] for i in idx], dtype=float)
        err = _finite(np.array([cols["max_err_ee_m"][i] for i in idx], dtype=float))
        margin = _finite(np.array([cols["min_margin_exact_n"][i] for i in idx], dtype=float))
        settings = [int(cols["setting"][i]) for i in idx]
        cells = {s: _rate(failed[[j for j, x in enumerate(settings) if x == s]],
                          True if seeded is None else seeded.get(s, True))
                 for s in dict.fromkeys(settings)}
        whole = _rate(failed, True)
        if len(cells) == 1:
            (cell,) = cells.values()
            whole["failure_rate_ci95"], whole["deterministic"] = (cell["failure_rate_ci95"],
                                                                 cell["deterministic"])
            interval = (f"Wilson 95 % over {cell['episodes']} seeded replicates"
                        if cell["failure_rate_ci95"] is not None else
                        "none: the episodes are deterministic (the disturbance does not vary "
                        "with the seed), so the rate is a value, not an estimate")
        else:
            whole["failure_rate_ci95"], whole["deterministic"] = None, all(
                c["deterministic"] for c in cells.values())
            interval = (f"none: the rate pools the {len(cells)} settings of the sweep; each "
                        "cell has its own (Wilson 95 % over its seeded replicates, none where "
                        "they are deterministic)")
        kinds = [cols["failure_kind"][i] for i in idx if cols["failed"][i]]
        reasons = {kind: kinds.count(kind) for kind in FAILURE_KINDS if kind in kinds}
        out[label] = {
            **whole, "failure_rate_interval": interval,
            "cells": [{"setting": s, **c} for s, c in cells.items()],
            "failure_kinds": reasons,
            "saturation_rate": float(np.mean(_finite(sat) > 0)) if _finite(sat).size else None,
            "saturated_pct_mean": float(np.mean(_finite(sat))) if _finite(sat).size else None,
            "max_err_ee_m_quantiles": {f"q{round(q * 100)}": float(np.quantile(err, q))
                                       for q in QUANTILES} if err.size else None,
            "min_margin_exact_n": float(margin.min()) if margin.size else None,
        }
    return out


def rate_axis(sweep: Mapping[str, Any]) -> str | None:
    """The sweep axis the failure rates are shown along: ``direction`` where it is swept (the
    side a push comes from), else the first axis; None without a sweep."""
    return "direction" if "direction" in sweep else next(iter(sweep), None)


def rates_along(table: pa.Table, axis: str, seeded: Mapping[int, bool] | None = None, *,
                other_axes: bool = False) -> dict[str, dict[str, Any]]:
    """Per trajectory and value of the sweep ``axis`` (ascending): episodes, failures and the
    failure rate of the episodes at that value, over every other sweep point and replicate.

    Where ``axis`` is the study's only sweep axis a value is one cell, and a seeded cell
    (``seeded``, as in :func:`per_trajectory`) gets its Wilson interval; where other axes are
    swept too (``other_axes``, or several settings share a value in the table) the rate pools
    their points, a description of the grid with no interval."""
    cols = table.to_pydict()
    settings_at: dict[float, set[int]] = {}
    for value, setting in zip(cols[axis], cols["setting"], strict=True):
        settings_at.setdefault(float(value), set()).add(int(setting))
    one_cell = not other_axes and all(len(s) == 1 for s in settings_at.values())
    values = sorted(settings_at)
    out: dict[str, dict[str, Any]] = {}
    for label in dict.fromkeys(cols["trajectory"]):
        entry: dict[str, list[Any]] = {axis: values, "episodes": [], "failures": [],
                                       "failure_rate": [], "failure_rate_ci95": []}
        for value in values:
            failed = np.array([f for t, v, f in zip(cols["trajectory"], cols[axis],
                                                    cols["failed"], strict=True)
                               if t == label and float(v) == value], dtype=bool)
            (setting,) = settings_at[value] if one_cell else (-1,)
            cell = _rate(failed, one_cell and (seeded is None or seeded.get(setting, True)))
            for name in ("episodes", "failures", "failure_rate", "failure_rate_ci95"):
                entry[name].append(cell[name])
        out[label] = entry
    return out
