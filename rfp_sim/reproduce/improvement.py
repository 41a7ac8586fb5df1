r"""Fig. 8: g_E against g_D, the paper's "53.2 ± 6.52 N" and "40.55 ± 21.37 N", in both
pipelines and from perturbed initial guesses.

The improvement of a pair of plans is :math:`d_k = r_{g_E}(t_k) - r_{g_D}(t_k)` [N] at the M
nodes, r the largest-ball margin of the pipeline's own polytope (paper: pinv, ours: exact) at
the node torques. The paper's "±" is not defined in its text; we read it as the spread of
d_k over the nodes and print both the population standard deviation (ddof = 0) and the
sample one (ddof = 1). That spread is not an uncertainty of the mean: the plans also depend on
where the solver starts, so each objective is planned again from
:attr:`~rfp_sim.reproduce.plans.Settings.perturbed_starts` perturbed initial guesses
(:mod:`.perturbed_starts`; the g_D and g_E of start k share its guess), and the median and
range of the node mean over those starts is the uncertainty of "g_E beats g_D by X".
The paper pipeline's perturbed starts are solved with exact derivatives (its
finite-difference solves take minutes); its default start is shown both ways.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import cached_robot
from rfp_sim.plan.margins import node_margins
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.figures import save, style_legend, subplots
from rfp_sim.reproduce.perturbed_starts import SEED_STD_RAD, perturbed_plan
from rfp_sim.reproduce.pipelines import Pipeline
from rfp_sim.reproduce.plans import plan_of, settings
from rfp_sim.reproduce.rules import pair_rule
from rfp_sim.reproduce.section import Cell, Context, SectionResult, Table, Verdict

#: The paper's g_E − g_D improvement [N] (mean, ±) per payload [kg] (§7.2.2).
PAPER_IMPROVEMENT_N = {0.0: (53.2, 6.52), 2.0: (40.55, 21.37)}


class Improvement(NamedTuple):
    """g_E − g_D of one pipeline and payload."""

    t_s: np.ndarray  # (M,)
    g_d_n: np.ndarray  # (M,) node margins of the default-start plans [N]
    g_e_n: np.ndarray
    mean_n: float  # node mean of g_E − g_D, default start
    std0_n: float  # over the nodes, ddof = 0
    std1_n: float  # ddof = 1
    exact_derivatives_mean_n: float | None  # paper pipeline: default start, exact derivatives
    start_means_n: tuple[float, ...]  # per converged perturbed start
    starts: int  # perturbed starts tried
    start_curves: tuple[tuple[np.ndarray, np.ndarray], ...]  # (g_D, g_E) per converged start


def _nodes(traj: object, robot: object, method: str) -> np.ndarray:
    return np.asarray(node_margins(traj, robot, method).radius_n)  # type: ignore[arg-type]


def improvement(ctx: Context, pipeline: Pipeline, kg: float) -> Improvement:
    """The default-start and perturbed-start improvements of one pipeline and payload."""

    cfg = settings(ctx.quick)
    robot = cached_robot(ctx.robot, kg)
    method = pipeline.polytope
    plans = {o: plan_of(robot, o, pipeline, cfg.intervals, use_cache=ctx.use_cache)
             for o in ("gD", "gE")}
    g_d, g_e = (_nodes(plans[o], robot, method) for o in ("gD", "gE"))
    d = g_e - g_d
    exact_mean = None
    if pipeline.finite_differences:
        exact = replace(pipeline, finite_differences=False)
        e_d, e_e = (_nodes(plan_of(robot, o, exact, cfg.intervals, use_cache=ctx.use_cache),
                           robot, method) for o in ("gD", "gE"))
        exact_mean = float(np.mean(e_e - e_d))
    means, curves = [], []
    for start in range(1, cfg.perturbed_starts + 1):
        ctx.progress(f"Fig. 8: start {start} ({pipeline.name}), {kg:g} kg")
        pair = [perturbed_plan(robot, o, pipeline, cfg.intervals, start,
                               use_cache=ctx.use_cache) for o in ("gD", "gE")]
        if pair[0] is None or pair[1] is None:
            continue
        s_d, s_e = (_nodes(p, robot, method) for p in pair)
        means.append(float(np.mean(s_e - s_d)))
        curves.append((s_d, s_e))
    return Improvement(plans["gD"].t.copy(), g_d, g_e, float(np.mean(d)),
                       float(np.std(d, ddof=0)), float(np.std(d, ddof=1)), exact_mean,
                       tuple(means), cfg.perturbed_starts, tuple(curves))


def positive(imp: Improvement) -> bool:
    """g_E ahead of g_D on average for the default start and every converged start."""
    return imp.mean_n > 0 and all(m > 0 for m in imp.start_means_n)


def matches_paper(imp: Improvement, kg: float) -> bool | None:
    """|mean − paper mean| ≤ the paper's ± (None without a paper value)."""
    paper = PAPER_IMPROVEMENT_N.get(kg)
    return None if paper is None else abs(imp.mean_n - paper[0]) <= paper[1]


def _span(values: tuple[float, ...]) -> tuple[Cell, Cell, Cell]:
    if not values:
        return None, None, None
    return float(np.median(values)), float(min(values)), float(max(values))


def section(ctx: Context) -> SectionResult:
    cfg = settings(ctx.quick)
    pipelines = cfg.pipelines()
    found, failed = {}, []
    for p in pipelines:
        for kg in cfg.payloads_kg:
            try:
                found[p.name, kg] = improvement(ctx, p, kg)
            except RfpSimError as e:
                failed.append(str(e))
    if not found:
        raise RfpSimError("no pair of g_D and g_E plans converged: " + "; ".join(failed))
    rows = []
    for (name, kg), imp in found.items():
        paper = PAPER_IMPROVEMENT_N.get(kg, (None, None))
        rows.append((name, kg, *paper, imp.mean_n, imp.std0_n, imp.std1_n,
                     imp.exact_derivatives_mean_n, len(imp.start_means_n), imp.starts,
                     *_span(imp.start_means_n)))
    table = Table("fig8_improvement", "Fig. 8: g_E − g_D margin improvement [N]",
                  ("pipeline", "payload [kg]", "paper mean [N]", "paper ± [N]",
                   "mean over nodes [N]", "std over nodes, ddof 0 [N]",
                   "std over nodes, ddof 1 [N]", "mean, exact derivatives [N]",
                   "starts converged", "starts tried", "starts: median [N]", "starts: min [N]",
                   "starts: max [N]"), tuple(rows),
                  ("{}", "{:g}", "{:.2f}", "{:.2f}", "{:.2f}", "{:.2f}", "{:.2f}", "{:.2f}",
                   "{:d}", "{:d}", "{:.2f}", "{:.2f}", "{:.2f}"),
                  note="Each pipeline's own polytope (paper pinv, ours exact), node torques. "
                       "Mean and std over the M nodes of the default-start plans; 'starts': "
                       "the node mean of each perturbed start's pair of plans (IK seed + "
                       f"N(0, {SEED_STD_RAD:g} rad) per joint). Paper: §7.2.2, its ± "
                       "undefined there.")
    verdicts = []
    for p in pipelines:
        mine = {kg: found[p.name, kg] for kg in cfg.payloads_kg if (p.name, kg) in found}
        if not mine:
            continue
        ahead = {kg: positive(imp) for kg, imp in mine.items()}
        size = {kg: matches_paper(imp, kg) for kg, imp in mine.items()}
        detail = "; ".join(
            f"{kg:g} kg: {imp.mean_n:.1f} ± {imp.std0_n:.1f} N over nodes, starts "
            + (f"{min(imp.start_means_n):.1f}–{max(imp.start_means_n):.1f} N "
               f"({len(imp.start_means_n)}/{imp.starts})" if imp.start_means_n else
               f"none converged (0/{imp.starts})")
            for kg, imp in mine.items())
        here = "; ".join(f"{kg:g} kg {imp.mean_n:.1f} ± {imp.std0_n:.1f}"
                         for kg, imp in mine.items())
        first, last = (ahead.get(kg) for kg in (cfg.payloads_kg[0], cfg.payloads_kg[-1]))
        size_first, size_last = (size.get(kg) for kg in (cfg.payloads_kg[0],
                                                          cfg.payloads_kg[-1]))
        verdicts.append(Verdict(
            CLAIMS["ge_beats_gd"], pair_rule(first, last),
            f"g_E − g_D positive for the default start and every perturbed start at "
            f"{sum(ahead.values())} of {len(ahead)} payloads — {detail}",
            key="ge_beats_gd", pipeline=p.name, here=here, paper="53.2 ± 6.52; 40.55 ± 21.37"))
        verdicts.append(Verdict(
            CLAIMS["ge_gd_size"], pair_rule(size_first, size_last),
            "within the paper's mean ± its ± at "
            f"{sum(bool(v) for v in size.values())} of {len(size)} payloads — {detail}",
            key="ge_gd_size", pipeline=p.name, here=here,
            paper="53.2 ± 6.52 N; 40.55 ± 21.37 N"))
    text = ("The improvement's ± as the paper prints it is read as the spread over the "
            "nodes (both ddof given); the spread over perturbed initial guesses is the "
            "uncertainty of the mean. " + " ".join(f"**{p.label}**: {p.describe()}."
                                                   for p in pipelines)
            + f" N = {cfg.intervals}, interior point."
            + "".join(f" Left out: {reason}." for reason in failed))
    return SectionResult(key="improvement", title="§7.2.2 g_E against g_D (Fig. 8)", text=text,
                         tables=(table,), figures=(_fig8(ctx, found, pipelines,
                                                         cfg.payloads_kg),),
                         data={f"{n}/{kg:g}": {"t_s": imp.t_s.tolist(),
                                               "gD_n": imp.g_d_n.tolist(),
                                               "gE_n": imp.g_e_n.tolist(),
                                               "start_means_n": list(imp.start_means_n)}
                               for (n, kg), imp in found.items()},
                         verdicts=tuple(verdicts))


def _fig8(ctx: Context, found: dict, pipelines: tuple[Pipeline, ...],
          payloads: tuple[float, ...]) -> str:
    fig, axes = subplots(len(pipelines), len(payloads), sharey=True)
    colours = {"gD": "tab:red", "gE": "tab:blue"}
    for i, pipeline in enumerate(pipelines):
        for j, kg in enumerate(payloads):
            ax, imp = axes[i, j], found.get((pipeline.name, kg))
            if imp is None:
                ax.set_title(f"{pipeline.label}, {kg:g} kg: not planned", fontsize=9)
                continue
            for objective, curve in (("gD", imp.g_d_n), ("gE", imp.g_e_n)):
                ax.fill_between(imp.t_s, 0.0, curve, color=colours[objective], alpha=0.15)
                ax.plot(imp.t_s, curve, "o-", color=colours[objective], ms=3, lw=1.4)
                for pair in imp.start_curves:
                    ax.plot(imp.t_s, pair[0 if objective == "gD" else 1], "-",
                            color=colours[objective], lw=0.5, alpha=0.6)
            ax.set_title(f"{pipeline.label}, {kg:g} kg ({pipeline.polytope})", fontsize=9)
            ax.set_xlabel("t [s]")
            ax.grid(alpha=0.3)
        axes[i, 0].set_ylabel("admissible force, any direction [N]")
    style_legend(axes[0, 0], [
        ("g_D, default start", {"color": colours["gD"], "marker": "o", "ms": 3}),
        ("g_E, default start", {"color": colours["gE"], "marker": "o", "ms": 3}),
        ("perturbed starts (thin)", {"color": "0.3", "linewidth": 0.5}),
    ])
    return save(fig, ctx.out_dir, "fig8_gd_vs_ge.png")
