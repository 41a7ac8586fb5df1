r"""Section 2 — Figs 7 and 8: the margin along the motion of every objective.

For every objective, payload (none, 2 kg) and polytope method (``exact``, ``pinv``; the paper
used pinv) the plan's margins (:func:`rfp_sim.plan.margins.plan_margins`): the largest force from
any direction the arm can resist while it moves, at the node torques and along the motion
(both one-sided values at each node, the continuous minimum and time-mean). The **area under
the curve** is :math:`\int_0^T r(t)\,dt` [N s] of the continuous margin r(t) (the time-mean
times T); the paper judges robustness overall by it (§7.2.1, footnote 5).

The g_E − g_D improvement is the mean ± std over the M nodes of
:math:`r_{g_E}(t_k) - r_{g_D}(t_k)` (node torques), beside the paper's 53.2 ± 6.52 N without
payload and 40.55 ± 21.37 N with 2 kg (§7.2.2, text under Fig. 8).
"""

from __future__ import annotations

import numpy as np

from rfp_sim.model.robot import cached_robot
from rfp_sim.plan.margins import NodeMargins, motion_margins, plan_margins
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.plans import model_caveat, plan_label, report_plan, settings
from rfp_sim.reproduce.section import Cell, Context, SectionResult, Table, Verdict, outcome_of

METHODS = ("exact", "pinv")
#: The paper's g_E − g_D improvement [N] (mean, std) per payload [kg] (§7.2.2).
PAPER_IMPROVEMENT_N = {0.0: (53.2, 6.52), 2.0: (40.55, 21.37)}
#: Points of the plotted curve over the motion.
CURVE_POINTS = 201


def section(ctx: Context) -> SectionResult:
    cfg = settings(ctx.quick)
    margins: dict[tuple[float, str, str], NodeMargins] = {}
    curves: dict[str, list[float]] = {}
    t_curve = np.linspace(0.0, 1.0, CURVE_POINTS)
    for payload in cfg.payloads_kg:
        robot = cached_robot(ctx.robot, payload)
        for objective in cfg.objectives:
            ctx.progress(f"plan {objective}, {payload:g} kg")
            traj = report_plan(robot, objective, cfg.intervals, use_cache=ctx.use_cache,
                               cone=cfg.gf_direction)
            t = traj.t[0] + t_curve * traj.duration
            for method in METHODS:
                margins[payload, objective, method] = plan_margins(traj, robot, method)
                curves[f"{payload:g}/{objective}/{method}"] = \
                    motion_margins(traj, robot, t, method).tolist()
    rows = [(p, plan_label(o, cfg.gf_direction), m, r.min_n, r.mean_n, r.motion_min_n,
             r.motion_mean_n, r.area_n_s)
            for (p, o, m), r in margins.items()]
    table = Table("fig7_margins", "Margins of every plan [N] and area under the curve [N s]",
                  ("payload [kg]", "objective", "method", "node min [N]", "node mean [N]",
                   "motion min [N]", "motion mean [N]", "AUC [N s]"), tuple(rows),
                  ("{:g}", "{}", "{}", "{:.1f}", "{:.1f}", "{:.1f}", "{:.1f}", "{:.1f}"),
                  note="Node values at the node torques τ̄_k; motion min/mean over the "
                       "continuous motion incl. both sides of every node and the rest poses "
                       "before the start and after the end (the held final pose g(q_M), which "
                       "Fig. 7's curve over [0, T] does not show: a motion min below the "
                       "curve lies there).")
    improvement = _improvement(margins, cfg.payloads_kg)
    text = (f"Objectives {', '.join(cfg.objectives)} on N = {cfg.intervals} intervals. g_F "
            f"is planned for a push {cfg.gf_direction.label} and judged here against any "
            "direction like the others.")
    figures = (_fig7(ctx, curves, t_curve, cfg.payloads_kg, cfg.objectives),
               _fig8(ctx, curves, margins, t_curve, cfg.payloads_kg))
    return SectionResult(
        key="margins_along_motion", title="§7.2 Margins along the motion (Figs 7–8)",
        text=text, tables=(table, improvement), figures=figures,
        data={"t_curve_s": t_curve.tolist(), "curves_n": curves,
              "nodes": {f"{p:g}/{o}/{m}": {"t_s": r.t.tolist(), "margin_n": r.margin_n.tolist(),
                                           "before_n": r.margin_before_n.tolist(),
                                           "after_n": r.margin_after_n.tolist()}
                        for (p, o, m), r in margins.items()}},
        verdicts=(_most_robust(rows), _beats(improvement, ctx.robot)))


def _improvement(margins: dict, payloads: tuple[float, ...]) -> Table:
    rows: list[tuple[Cell, ...]] = []
    for payload in payloads:
        paper: tuple[float | None, float | None] = PAPER_IMPROVEMENT_N.get(payload, (None, None))
        for method in METHODS:
            d = margins[payload, "gE", method].margin_n - margins[payload, "gD", method].margin_n
            rows.append((payload, method, float(np.mean(d)), float(np.std(d)), *paper))
    return Table("fig8_improvement", "g_E − g_D margin improvement over the nodes [N]",
                 ("payload [kg]", "method", "mean [N]", "std [N]", "paper mean [N]",
                  "paper std [N]"), tuple(rows),
                 ("{:g}", "{}", "{:.2f}", "{:.2f}", "{:.2f}", "{:.2f}"),
                 note="Paper: Ferrolho et al. 2021, §7.2.2 (pinv margins, its own whiteboard "
                      "and LWR inertials).")


def _most_robust(rows: list[tuple]) -> Verdict:
    """g_E has the largest AUC among g_A–g_E in how many (payload, method) cases."""
    cases: dict[tuple, dict[str, float]] = {}
    for payload, label, method, *_, auc in rows:
        if not label.startswith("gF"):
            cases.setdefault((payload, method), {})[label] = auc
    wins = {case: max(v, key=v.__getitem__) for case, v in cases.items()}
    n_ge = sum(best == "gE" for best in wins.values())
    outcome = outcome_of(n_ge == len(wins), n_ge > 0)
    detail = "; ".join(f"{p:g} kg {m}: best {b} ({cases[p, m][b]:.1f} N s, gE "
                       f"{cases[p, m].get('gE', float('nan')):.1f})"
                       for (p, m), b in wins.items())
    return Verdict(CLAIMS["ge_most_robust"], outcome,
                   f"g_E has the largest area under the margin curve among "
                   f"{', '.join(sorted(next(iter(cases.values()))))} in {n_ge} of {len(wins)} "
                   f"cases — {detail}", key="ge_most_robust")


def _beats(table: Table, robot: str) -> Verdict:
    pinv = [r for r in table.rows if r[1] == "pinv" and r[4] is not None]
    inside = [abs(r[2] - r[4]) <= r[5] for r in pinv]  # type: ignore[operator]
    positive = all(r[2] > 0 for r in table.rows)  # type: ignore[operator]
    outcome = outcome_of(positive and bool(inside) and all(inside), positive)
    detail = "; ".join(f"{r[0]:g} kg: {r[2]:.1f} ± {r[3]:.1f} N (paper {r[4]} ± {r[5]})"
                       for r in pinv)
    return Verdict(CLAIMS["ge_beats_gd"], outcome,
                   f"pinv improvement {detail}; exact "
                   + "; ".join(f"{r[0]:g} kg {r[2]:.1f} ± {r[3]:.1f} N"
                               for r in table.rows if r[1] == "exact")
                   + f". The whiteboard is ours, and {model_caveat(robot)}.",
                   key="ge_beats_gd")


def _fig7(ctx: Context, curves: dict, t: np.ndarray, payloads: tuple[float, ...],
          objectives: tuple[str, ...]) -> str:
    from rfp_sim.reproduce.figures import save, subplots

    fig, axes = subplots(len(payloads), len(METHODS), sharex=True)
    for i, payload in enumerate(payloads):
        for j, method in enumerate(METHODS):
            ax = axes[i, j]
            for objective in objectives:
                ax.plot(t, curves[f"{payload:g}/{objective}/{method}"], label=objective)
            ax.set_title(f"{payload:g} kg payload, {method}")
            ax.set_ylabel("margin [N]")
            ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, -1].set_xlabel("t [s]")
    axes[0, -1].legend(fontsize=7)
    return save(fig, ctx.out_dir, "fig7_margins.png")


def _fig8(ctx: Context, curves: dict, margins: dict, t: np.ndarray,
          payloads: tuple[float, ...]) -> str:
    from rfp_sim.reproduce.figures import save, subplots

    fig, axes = subplots(1, len(payloads), sharey=True)
    for ax, payload in zip(axes[0], payloads, strict=True):
        for objective, color in (("gD", "tab:red"), ("gE", "tab:blue")):
            curve = curves[f"{payload:g}/{objective}/pinv"]
            ax.fill_between(t, 0.0, curve, color=color, alpha=0.2)
            ax.plot(t, curve, color=color, label=f"{objective} (pinv)")
            nodes = margins[payload, objective, "pinv"]
            ax.plot(nodes.t, nodes.margin_n, "o", color=color, ms=3)
        ax.set_title(f"{payload:g} kg payload")
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("admissible force from any direction [N]")
    axes[0, 0].legend(fontsize=8)
    return save(fig, ctx.out_dir, "fig8_gd_vs_ge.png")
