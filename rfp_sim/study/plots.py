"""Plots of a study (matplotlib, no display needed): each a PNG at :data:`DPI` with an SVG and
a PDF beside it.

- ``failure_rate.png`` — for a sweep, one panel per plan on one scale: the failure rate at
  each value of the sweep's axis (``direction`` where it is swept,
  :func:`~rfp_sim.study.summary.rate_axis`), a bar each, and the plan's overall rate; without
  a sweep, a bar per plan; whiskers: the 95 % Wilson interval where the episodes vary with
  their seed (:mod:`rfp_sim.study.summary`).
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
from typing import IO, Any, NamedTuple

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


class RatesAlong(NamedTuple):
    """Failure rates along a sweep axis (:func:`~rfp_sim.study.summary.rates_along`)."""

    axis: str  # the sweep axis, e.g. "direction"
    unit: str  # its unit (the table's field metadata), e.g. "deg"
    per_trajectory: Mapping[str, Mapping[str, Any]]


def failure_rate_figure(summary: Mapping[str, Mapping[str, Any]],
                        along: RatesAlong | None = None) -> Any:
    """The ``failure_rate`` figure. With a sweep, one panel per plan on shared scales: a bar
    per value of the sweep's axis (the failed share of the episodes at that value) and the
    plan's rate over all its episodes as a dashed line; without one, a bar per plan. Whiskers:
    the 95 % Wilson interval where the episodes of a bar vary with their seed. Each plan's
    bars (rectangles, heights in %) have the ``gid`` ``"<label>/failure_rate"``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if along is None:
        labels = list(summary)
        fig, ax = plt.subplots(figsize=(max(4.0, 1.2 * len(labels) + 2), 3.6))
        for k, label in enumerate(labels):
            entry = summary[label]
            _bars(ax, np.array([k]), [entry["failure_rate"]], [entry["failure_rate_ci95"]],
                  "#4c72b0", f"{label}/failure_rate",
                  name="failed episodes" if k == 0 else "_nolegend_")
        ax.set_xticks(range(len(labels)),
                      [f"{k}\n(n={summary[k]['episodes']})" for k in labels])
        ax.set_title("Episodes failed per plan", fontsize=10)
        axes = [ax]
    else:
        labels = list(along.per_trajectory)
        values = [float(v) for v in along.per_trajectory[labels[0]][along.axis]]
        panel_in = max(3.6, 0.3 * len(values) + 1.6)  # width of one panel [in]
        fig, grid = plt.subplots(1, len(labels), sharex=True, sharey=True, squeeze=False,
                                 figsize=(panel_in * len(labels) + 0.6, 3.8))
        axes = list(grid[0])
        for ax, label in zip(axes, labels, strict=True):
            entry = along.per_trajectory[label]
            _bars(ax, np.arange(len(values)), entry["failure_rate"],
                  entry["failure_rate_ci95"], "#4c72b0", f"{label}/failure_rate",
                  name=f"failed at this {along.axis}")
            whole = summary[label]["failure_rate"] if label in summary else np.nan
            ax.axhline(100 * whole, color="#c44e52", ls="--", lw=1.0,
                       label="all the plan's episodes")
            ax.set_title(f"{label} (n={sum(entry['episodes'])})", fontsize=10)
            unit = f" [{along.unit}]" if along.unit and along.unit != "1" else ""
            ax.set_xlabel(f"{along.axis}{unit}")
        axes[0].set_xticks(range(len(values)), [f"{v:g}" for v in values],
                           rotation=90 if len(values) > 8 else 0)
        fig.suptitle(f"Episodes failed by {along.axis} (bars: over every other sweep point "
                     "and replicate)", fontsize=10)
    axes[0].set_ylim(0, 105)
    axes[0].set_ylabel("failure rate [%]")
    for ax in axes:
        ax.grid(axis="y", alpha=0.3)
        ax.tick_params(axis="x", labelsize=8)
    handles, names = axes[0].get_legend_handles_labels()
    handles.append(matplotlib.lines.Line2D([], [], color="black", marker="_", ls="", ms=8))
    names.append("whiskers: 95 % Wilson (seeded episodes only)")
    fig.legend(handles, names, loc="lower center", ncol=1 if along is None else 3, fontsize=8,
               frameon=False)
    fig.tight_layout(rect=(0.0, 0.16 if along is None else 0.1, 1.0, 1.0))
    return fig


def _bars(ax: Any, x: np.ndarray, rate: Any, ci: Any, color: str, gid: str,
          name: str = "failure rate") -> None:
    """Bars of ``rate`` (fractions) [%] at ``x`` with whiskers where ``ci`` has an interval."""
    rate = np.array(rate, dtype=float)
    bounds = np.array([c if c is not None else (np.nan, np.nan) for c in ci],
                      dtype=float).reshape(-1, 2)  # (V, 2); NaN: a value, not an estimate
    for bar in ax.bar(x, 100 * rate, width=0.7, color=color, label=name):
        bar.set_gid(gid)
    has = np.isfinite(bounds[:, 0])
    if has.any():
        ax.errorbar(x[has], 100 * rate[has],
                    yerr=100 * np.abs(np.stack([rate - bounds[:, 0],
                                                bounds[:, 1] - rate]))[:, has],
                    fmt="none", ecolor="black", capsize=4, lw=0.9)


def failure_rate_plot(summary: Mapping[str, Mapping[str, Any]], path: Path,
                      along: RatesAlong | None = None) -> Path:
    """Write :func:`failure_rate_figure` to ``path`` (and its SVG and PDF)."""
    return _save(failure_rate_figure(summary, along), path)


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
