"""Fig. 6 of the paper: objective and infeasibility per solver iteration, per objective."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rfp_sim.reproduce.figures import save, subplots
from rfp_sim.reproduce.solver_runs import Run

#: Infeasibility plotted at least this [NLP units], so exact zeros show on the log axis.
FLOOR = 1e-16
_COLOURS = {"ipopt": "tab:blue", "sqp": "tab:orange"}
_LABELS = {"ipopt": "interior point", "sqp": "active set"}


def _label(run: Run) -> str:
    mode = "" if run.derivatives == "exact" else ", paper's FD"
    failed = "" if run.success else " (failed)"
    return f"{_LABELS.get(run.solver, run.solver)}, {run.payload_kg:g} kg{mode}{failed}"


def convergence_figure(runs: Sequence[Run], out_dir: Path, name: str,
                       feasibility_tol: float) -> str:
    """One row per objective: objective (left) and infeasibility (right, log) against the
    iteration, a line per run; the tolerance a solve must meet is the dotted line. Returns
    ``name`` (written atomically into ``out_dir``)."""
    objectives = list(dict.fromkeys(r.objective for r in runs))
    fig, axes = subplots(len(objectives), 2, width_in=5.0, height_in=2.6)
    for row, objective in enumerate(objectives):
        left, right = axes[row]
        for run in (r for r in runs if r.objective == objective and r.history is not None):
            assert run.history is not None
            value = np.array([np.nan if v is None else v for v in run.history.objective])
            infeasible = np.array([np.nan if v is None else max(v, FLOOR)
                                   for v in run.history.infeasibility])
            style = {"color": _COLOURS.get(run.solver, "k"), "label": _label(run),
                     "linestyle": "-" if run.payload_kg == 0.0 else "--",
                     "linewidth": 1.4 if run.derivatives == "exact" else 0.8,
                     "alpha": 1.0 if run.derivatives == "exact" else 0.7}
            if run.derivatives == "paper":
                style["linestyle"] = ":"
            left.plot(np.arange(len(value)), value, **style)
            right.semilogy(np.arange(len(infeasible)), infeasible, **style)
        right.axhline(feasibility_tol, color="tab:green", alpha=0.4, linewidth=1.0)
        left.set_ylabel(f"{objective} objective")
        right.set_ylabel("infeasibility")
        for ax in (left, right):
            ax.set_xlabel("iteration")
            ax.grid(alpha=0.3)
        left.legend(fontsize=7)
    return save(fig, out_dir, name)
