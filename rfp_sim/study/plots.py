"""Plots of a study (matplotlib, no display needed): each a PNG at :data:`DPI` with an SVG and
a PDF beside it.

- ``failure_rate.png`` — failure rate per trajectory, with its 95 % Wilson interval where its
  episodes vary with their seed (:mod:`rfp_sim.study.summary`).
- ``sweep_polar.png`` — for an impulse sweep over ``direction`` and ``peak``, one polar panel
  per plan on one radial scale [N]: per direction the predicted onset (the ``static``
  prediction, hollow where a check flags it; the curve between directions dotted where
  flagged), the measured first saturation (bisection in MuJoCo) and the failure threshold as
  the sweep brackets it (the smallest failing peak, a line down to the largest peak that held;
  a hollow marker at the largest peak tried where none failed) — the arrays of
  :mod:`rfp_sim.study.sweep_onsets`.

Matplotlib is imported when the plots are drawn, at the end of a study.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from rfp_sim.process.files import write_atomic
from rfp_sim.study.sweep_onsets import DENSE_STEP_DEG, DirectionOnsets

#: Resolution of the PNG figures [dots per inch].
DPI = 200
#: Formats written beside the PNG (same stem).
VECTOR_FORMATS = ("svg", "pdf")


def _write(fig: Any, fmt: str, f: IO[bytes]) -> None:
    fig.savefig(f, format=fmt, dpi=DPI)


def _save(fig: Any, path: Path) -> Path:
    """``path`` (PNG at :data:`DPI`) and the :data:`VECTOR_FORMATS` beside it, atomically."""
    import matplotlib.pyplot as plt

    for fmt in ("png", *VECTOR_FORMATS):
        write_atomic(path.with_suffix(f".{fmt}"), functools.partial(_write, fig, fmt))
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


#: (label, marker, colour) of what the polar figure draws per direction.
_STYLE = {"predicted": ("predicted onset (static)", "o", "#4c72b0"),
          "flagged": ("predicted, flagged", "o", "#4c72b0"),
          "measured": ("measured first saturation (bisection)", "x", "black"),
          "failure": ("failure: smallest failing peak", "v", "#c44e52"),
          "held": ("no failure up to the largest peak", "v", "#c44e52")}


def _closed(angles_deg: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """θ [rad] and values with the first point repeated at the end (a closed polar curve)."""
    return np.deg2rad(np.append(angles_deg, angles_deg[:1])), np.append(values, values[:1])


def polar_figure(onsets: Mapping[str, DirectionOnsets]) -> Any:
    """The ``sweep_polar`` figure of ``onsets`` (per plan label, module docstring). Each drawn
    line has the ``gid`` ``"<label>/<kind>"`` (kinds: predicted_curve, flagged_curve,
    predicted, flagged, measured, failure, held) so its data can be read back."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(onsets)
    fig, axes = plt.subplots(1, len(labels), subplot_kw={"projection": "polar"},
                             figsize=(4.4 * len(labels), 5.0), squeeze=False)
    top = max(_radius(o) for o in onsets.values())
    for ax, label in zip(axes[0], labels, strict=True):
        o = onsets[label]
        theta = np.deg2rad(o.angles_deg)
        ok = np.where(o.dense_flagged, np.nan, o.dense_predicted_n)
        bad = np.where(o.dense_flagged, o.dense_predicted_n, np.nan)
        ax.plot(*_closed(o.dense_angles_deg, ok), "-", color="#4c72b0", lw=1.2,
                gid=f"{label}/predicted_curve",
                label=f"static every {DENSE_STEP_DEG:g}° (dotted: flagged)")
        ax.plot(*_closed(o.dense_angles_deg, bad), ":", color="#4c72b0", lw=1.2,
                gid=f"{label}/flagged_curve")
        kinds = {"predicted": (theta[~o.flagged], o.predicted_n[~o.flagged]),
                 "flagged": (theta[o.flagged], o.predicted_n[o.flagged]),
                 "measured": (theta, o.measured_n),
                 "failure": (theta, o.failure_n),
                 "held": (theta[np.isnan(o.failure_n)],
                          np.full(int(np.isnan(o.failure_n).sum()), o.top_peak_n))}
        for kind, (t, r) in kinds.items():
            name, marker, color = _STYLE[kind]
            hollow = kind in ("flagged", "held")
            ax.plot(t, r, marker, ls="", color=color, ms=7 if kind != "measured" else 6,
                    mew=1.4, mfc="none" if hollow else color, label=name,
                    gid=f"{label}/{kind}", zorder=4 if kind == "measured" else 3)
        for t, lo, hi in zip(theta, o.held_n, o.failure_n, strict=True):
            if np.isfinite(lo) and np.isfinite(hi):
                ax.plot([t, t], [lo, hi], "-", color="#c44e52", lw=0.8, alpha=0.7)
        ax.set_ylim(0.0, top)
        ax.set_theta_zero_location("E")
        ax.set_rlabel_position(22.5)
        ax.tick_params(axis="y", labelsize=7)
        ax.tick_params(axis="x", labelsize=8, pad=1)
        for tick in ax.get_yticklabels():
            tick.set_bbox({"facecolor": "white", "alpha": 0.8, "lw": 0, "pad": 0.5})
        ax.set_title(label, pad=14)
    handles, names = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("Impulse by the side it comes from (angle): peak force [N], one radial "
                 "scale for all plans", fontsize=10)
    fig.tight_layout(rect=(0.0, 0.1, 1.0, 0.95))
    return fig


def _radius(o: DirectionOnsets) -> float:
    """The radial extent a panel needs [N]: 5 % over its largest finite value."""
    values = np.concatenate([o.predicted_n, o.measured_n, o.failure_n, o.dense_predicted_n,
                             [o.top_peak_n]])
    finite = values[np.isfinite(values)]
    return 1.05 * float(finite.max()) if finite.size else 1.0


def sweep_polar_plot(onsets: Mapping[str, DirectionOnsets], path: Path) -> Path:
    """Write :func:`polar_figure` to ``path`` (and its SVG and PDF)."""
    return _save(polar_figure(onsets), path)
