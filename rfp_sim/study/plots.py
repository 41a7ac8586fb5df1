"""PNG plots of a study (matplotlib, no display needed).

- ``failure_rate.png`` — failure rate per trajectory, with its 95 % Wilson interval where its
  episodes vary with their seed (:mod:`rfp_sim.study.summary`).
- ``sweep_polar.png`` — for an impulse sweep over ``direction`` and ``peak``: per trajectory, the
  smallest failing peak [N] in each direction (hollow markers at the largest peak tried where
  none failed) beside the polytope's prediction, the directional margin of the exact admissible
  set at the impulse's peak time (:mod:`rfp_sim.study.prediction`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from rfp_sim.process.files import write_atomic


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt

    write_atomic(path, lambda f: fig.savefig(f, format="png", dpi=110))
    plt.close(fig)
    return path


def failure_rate_plot(summary: Mapping[str, Mapping[str, Any]], path: Path) -> Path:
    """Bars of the failure rate per trajectory with 95 % interval whiskers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(summary)
    rate = np.array([summary[k]["failure_rate"] for k in labels], dtype=float)
    ci = np.array([summary[k]["failure_rate_ci95"] or (np.nan, np.nan) for k in labels],
                  dtype=float)  # (T, 2); NaN where the rate is a value, not an estimate
    fig, ax = plt.subplots(figsize=(max(4.0, 1.2 * len(labels) + 2), 3.6))
    x = np.arange(len(labels))
    ax.bar(x, 100 * rate, color="#4c72b0")
    has = np.isfinite(ci[:, 0])
    if has.any():
        ax.errorbar(x[has], 100 * rate[has],
                    yerr=100 * np.abs(np.stack([rate - ci[:, 0], ci[:, 1] - rate]))[:, has],
                    fmt="none", ecolor="black", capsize=5)
    ax.set_xticks(x, [f"{k}\n(n={summary[k]['episodes']})" for k in labels])
    ax.set_ylim(0, 100)
    ax.set_ylabel("failure rate [%]\n(whiskers: 95 % Wilson, seeded runs)")
    ax.set_title("Episodes failed per trajectory")
    fig.tight_layout()
    return _save(fig, path)


def smallest_failing_peak(table: pa.Table, label: str) -> tuple[np.ndarray, np.ndarray, float]:
    """Directions [deg] (D,), the smallest failing peak [N] per direction (NaN: none failed),
    and the largest peak tried [N], for one trajectory."""
    cols = table.to_pydict()
    idx = [i for i, t in enumerate(cols["trajectory"]) if t == label]
    direction = np.array([cols["direction"][i] for i in idx], dtype=float)
    peak = np.array([cols["peak"][i] for i in idx], dtype=float)
    failed = np.array([cols["failed"][i] for i in idx], dtype=bool)
    angles = np.unique(direction)
    smallest = np.array([peak[(direction == a) & failed].min()
                         if np.any((direction == a) & failed) else np.nan for a in angles])
    return angles, smallest, float(peak.max()) if peak.size else float("nan")


def sweep_polar_plot(table: pa.Table, predictions: Mapping[str, tuple[np.ndarray, np.ndarray]],
                     path: Path) -> Path:
    """Polar map per trajectory: smallest failing peak per direction and the prediction."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(predictions)
    fig, axes = plt.subplots(1, len(labels), subplot_kw={"projection": "polar"},
                             figsize=(4.2 * len(labels), 4.4), squeeze=False)
    for ax, label in zip(axes[0], labels, strict=True):
        angles, smallest, top = smallest_failing_peak(table, label)
        theta = np.deg2rad(angles)
        ax.plot(theta, smallest, "o", color="#c44e52", label="smallest failing peak")
        held = np.isnan(smallest)
        ax.plot(theta[held], np.full(held.sum(), top), "o", mfc="none", color="#c44e52",
                label=f"none failed up to {top:g} N")
        p_angles, p_peak = predictions[label]
        closed = np.append(np.argsort(p_angles), np.argsort(p_angles)[:1])
        ax.plot(np.deg2rad(p_angles[closed]), p_peak[closed], "-", color="#4c72b0",
                label="directional margin at the peak time")
        ax.set_title(label)
        ax.set_theta_zero_location("E")
    axes[0][0].legend(loc="lower left", bbox_to_anchor=(0.0, -0.32), fontsize=8)
    fig.suptitle("Push direction (side it comes from) vs peak force [N]")
    fig.tight_layout()
    return _save(fig, path)
