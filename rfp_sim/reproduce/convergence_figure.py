"""Fig. 6 of the paper: objective and infeasibility per solver iteration, per objective.

One row per objective, objective value (left, in the objective's unit) and infeasibility
(right, log axis) against the iteration; colour = solver, line style = payload, line width =
pipeline. Every style is in the legend; the feasibility tolerance is a grey dashed line.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rfp_sim.reproduce.figures import limit_line, save, style_legend, subplots
from rfp_sim.reproduce.solver_runs import Run

#: Infeasibility plotted at least this [NLP units], so exact zeros show on the log axis.
FLOOR = 1e-16
_COLOURS = {"ipopt": "tab:blue", "sqp": "tab:orange"}
_SOLVERS = {"ipopt": "interior point", "sqp": "active set"}
_PAYLOAD_STYLES = {0.0: "-", 2.0: "--"}
_PIPELINE_WIDTHS = {"paper": 1.8, "ours": 0.8}
#: The unit of each objective's value (the paper's, eqs. 14–19; g_B of ours is unitless).
OBJECTIVE_UNITS = {"gA": "N² m²", "gB": "N² m² (paper) / – (ours)", "gC": "N⁻³",
                   "gD": "N", "gE": "N", "gF": "N³"}


def convergence_figure(runs: Sequence[Run], out_dir: Path, name: str,
                       feasibility_tol: float) -> str:
    """Fig. 6 of ``runs`` written atomically into ``out_dir`` (module docstring); returns
    ``name``."""
    objectives = list(dict.fromkeys(r.objective for r in runs))
    fig, axes = subplots(len(objectives), 2, width_in=5.0, height_in=2.6)
    for row, objective in enumerate(objectives):
        left, right = axes[row]
        for run in (r for r in runs if r.objective == objective and r.history is not None):
            assert run.history is not None
            value = np.array([np.nan if v is None else v for v in run.history.objective])
            infeasible = np.array([np.nan if v is None else max(v, FLOOR)
                                   for v in run.history.infeasibility])
            style = {"color": _COLOURS.get(run.solver, "k"),
                     "linestyle": _PAYLOAD_STYLES.get(run.payload_kg, ":"),
                     "linewidth": _PIPELINE_WIDTHS.get(run.pipeline, 1.0),
                     "alpha": 1.0 if run.success else 0.5}
            left.plot(np.arange(len(value)), value, **style)
            right.semilogy(np.arange(len(infeasible)), infeasible, **style)
        limit_line(right, feasibility_tol)
        left.set_ylabel(f"{objective} [{OBJECTIVE_UNITS.get(objective, '?')}]", fontsize=8)
        right.set_ylabel("infeasibility [m, rad, N m]", fontsize=8)
        for ax in (left, right):
            ax.set_xlabel("iteration [–]")
            ax.grid(alpha=0.3)
    payloads = sorted({r.payload_kg for r in runs})
    style_legend(axes[0, 0], [
        *((f"{_SOLVERS.get(s, s)}", {"color": c}) for s, c in _COLOURS.items()
          if any(r.solver == s for r in runs)),
        *((f"{kg:g} kg payload", {"color": "k", "linestyle": _PAYLOAD_STYLES.get(kg, ":")})
          for kg in payloads),
        *((f"{p} pipeline", {"color": "k", "linewidth": w})
          for p, w in _PIPELINE_WIDTHS.items() if any(r.pipeline == p for r in runs)),
        ("unconverged (faint)", {"color": "k", "alpha": 0.5}),
    ])
    style_legend(axes[0, 1], [(f"feasibility tolerance {feasibility_tol:g}",
                               {"color": "0.4", "linestyle": "--", "linewidth": 1.0})])
    return save(fig, out_dir, name)
