r"""Fig. 7 and footnote 5: the margin along the motion of every objective, in both pipelines.

For every pipeline (:mod:`.pipelines`), payload (none, 2 kg) and objective g_A–g_F (g_F planned
for a push from the front) the interior-point plan's margins
(:func:`rfp_sim.plan.margins.plan_margins`) by both polytope methods: the largest force from
any direction the arm can resist at the node torques, at each node, and along the motion the
plan describes. Each pipeline is judged by its own method (paper: ``pinv``, eq. 2; ours:
``exact``) and its own curve:

* the **paper pipeline** by its points, as the paper evaluated (§7.2: "for each point"): the
  area under the curve :math:`\sum_k \tfrac{h}{2}(r_k + r_{k+1})` [N s] through the node
  margins (trapezoid);
* **our pipeline** by the motion it tracks: :math:`\int_0^T r(t)\,dt` [N s] of the continuous
  margin (the time-mean times T), which counts both sides of every node.

The paper judges robustness overall by the area (§7.2.1, footnote 5), and the footnote says
that with the payload and interior point g_C has the most robust first node.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import cached_robot
from rfp_sim.plan.margins import motion_margins, plan_margins
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.figures import save, style_legend, subplots
from rfp_sim.reproduce.joint_range import RangeExcursion, range_excursion
from rfp_sim.reproduce.pipelines import Pipeline
from rfp_sim.reproduce.plans import PAYLOAD_KG, plan_label, plan_of, settings
from rfp_sim.reproduce.rules import count_rule
from rfp_sim.reproduce.section import Context, Outcome, SectionResult, Table, Verdict

METHODS = ("exact", "pinv")
#: Objectives Fig. 7 compares (g_F is planned for one direction and shown apart).
COMPARED = ("gA", "gB", "gC", "gD", "gE")


class Margins(NamedTuple):
    """One plan's margins by one method."""

    t_s: np.ndarray  # (M,) node times [s]
    node_n: np.ndarray  # (M,) node margins [N]
    node_auc_n_s: float  # trapezoid through the nodes [N s]
    motion_min_n: float
    motion_auc_n_s: float  # continuous [N s]
    curve_t_s: np.ndarray  # (CURVE_POINTS,) times of the continuous margin [s]
    curve_n: np.ndarray  # (CURVE_POINTS,) the continuous margin along the motion [N]


#: Points of the drawn continuous margin over the motion.
CURVE_POINTS = 201


def margins_of(traj: object, robot: object, method: str) -> Margins:
    m = plan_margins(traj, robot, method)  # type: ignore[arg-type]
    auc = float(np.sum(0.5 * np.diff(m.t) * (m.margin_n[1:] + m.margin_n[:-1])))
    t = np.linspace(float(m.t[0]), float(m.t[-1]), CURVE_POINTS)
    curve = motion_margins(traj, robot, t, method)  # type: ignore[arg-type]
    return Margins(m.t, np.asarray(m.margin_n), auc, m.motion_min_n, m.area_n_s, t,
                   np.asarray(curve))


def own_auc(pipeline: Pipeline, m: Margins) -> float:
    """The area the pipeline is judged by (module docstring)."""
    return m.node_auc_n_s if pipeline.name == "paper" else m.motion_auc_n_s


def best_of(values: dict[str, float]) -> str:
    """The key with the largest value."""
    return max(values, key=values.__getitem__)


def collect(ctx: Context) -> tuple[dict[tuple[str, float, str, str], Margins],
                                   dict[tuple[str, float, str], RangeExcursion], list[str]]:
    """(pipeline, payload, objective, method) -> margins of the interior-point plans;
    (pipeline, payload, objective) -> their joint-range excursion; and the plans that failed
    (left out, each with the reason)."""
    cfg = settings(ctx.quick)
    out, ranges, failed = {}, {}, []
    for pipeline in cfg.pipelines():
        for kg in cfg.payloads_kg:
            robot = cached_robot(ctx.robot, kg)
            for objective in cfg.objectives:
                ctx.progress(f"Fig. 7: {objective} ({pipeline.name}), {kg:g} kg")
                try:
                    traj = plan_of(robot, objective, pipeline, cfg.intervals,
                                   use_cache=ctx.use_cache, cone=cfg.gf_direction)
                except RfpSimError as e:
                    failed.append(str(e))
                    continue
                for method in METHODS:
                    out[pipeline.name, kg, objective, method] = margins_of(traj, robot, method)
                ranges[pipeline.name, kg, objective] = range_excursion(traj, robot)
    return out, ranges, failed


def section(ctx: Context) -> SectionResult:
    cfg = settings(ctx.quick)
    pipelines = cfg.pipelines()
    found, ranges, failed = collect(ctx)
    rows = tuple((p, kg, plan_label(o, cfg.gf_direction), method,
                  method == next(x for x in pipelines if x.name == p).polytope,
                  float(m.node_n[0]), float(m.node_n.min()), float(m.node_n.mean()),
                  m.node_auc_n_s, m.motion_min_n, m.motion_auc_n_s)
                 for (p, kg, o, method), m in found.items())
    table = Table("fig7_margins", "Fig. 7: margins of every interior-point plan [N] and the "
                  "area under the curve [N s]",
                  ("pipeline", "payload [kg]", "objective", "method", "pipeline's method",
                   "first node [N]", "node min [N]", "node mean [N]", "node AUC [N s]",
                   "motion min [N]", "motion AUC [N s]"), rows,
                  ("{}", "{:g}", "{}", "{}", "{}", "{:.1f}", "{:.1f}", "{:.1f}", "{:.1f}",
                   "{:.1f}", "{:.1f}"),
                  note="Paper (Fig. 7): curves only, no numbers; g_E above every other "
                       "objective. Node values at the node torques τ̄_k (the last node's is "
                       "the holding torque g(q_M)); node AUC by the trapezoid through them; "
                       "motion min and AUC over the continuous motion of the plan (both "
                       "sides of every node, the rest poses at both ends).")
    range_table = Table(
        "joint_range_between_nodes", "Joint range along the motion: the largest excursion "
        "beyond a limit [rad] (negative: inside, by that much)",
        ("pipeline", "payload [kg]", "objective", "at the nodes [rad]",
         "along the motion [rad]", "joint", "at t [s]"),
        tuple((p, kg, plan_label(o, cfg.gf_direction), r.node_rad, r.motion_rad, r.joint,
               r.t_s) for (p, kg, o), r in ranges.items()),
        ("{}", "{:g}", "{}", "{:.3f}", "{:.3f}", "{}", "{:.3f}"),
        note="Both pipelines constrain the range at the nodes only (the paper's eq. 13; ours "
             "with its headroom); the motion between nodes is sampled every 1 ms. Where it "
             "passes a limit, the simulated arm meets MuJoCo's joint limit there "
             "(`rfp_sim.reproduce.joint_range`).")
    verdicts = []
    for pipeline in pipelines:
        verdicts += [most_robust(found, pipeline, cfg.payloads_kg),
                     first_node(found, pipeline)]
    text = (f"Objectives {', '.join(cfg.objectives)} on N = {cfg.intervals} intervals, "
            "interior point. " + " ".join(f"**{p.label}**: {p.describe()}." for p in pipelines)
            + f" g_F is planned for a push {cfg.gf_direction.label} and judged against any "
            "direction like the others (Fig. 7 of the paper shows g_A–g_E). Active-set plans "
            "are not drawn: the paper pipeline has none for g_D–g_F (§7.1) and ours are "
            "planned without the tie-break there."
            + "".join(f" Left out: {reason}." for reason in failed))
    figure = _fig7(ctx, found, pipelines, cfg.payloads_kg, cfg.objectives)
    return SectionResult(
        key="margins_along_motion", title="§7.2.1 Margins along the motion (Fig. 7, footnote 5)",
        text=text, tables=(table, range_table), figures=(figure,),
        data={"nodes": {f"{p}/{kg:g}/{o}/{m}": {"t_s": v.t_s.tolist(),
                                                 "margin_n": v.node_n.tolist()}
                        for (p, kg, o, m), v in found.items()}},
        verdicts=tuple(verdicts))


def most_robust(found: dict, pipeline: Pipeline, payloads: tuple[float, ...]) -> Verdict:
    """ge_most_robust on one pipeline: per payload, is g_E's own AUC the largest of g_A–g_E."""
    wins, parts = 0, []
    for kg in payloads:
        auc = {o: own_auc(pipeline, found[pipeline.name, kg, o, pipeline.polytope])
               for o in COMPARED if (pipeline.name, kg, o, pipeline.polytope) in found}
        if "gE" not in auc:
            continue
        best = best_of(auc)
        wins += best == "gE"
        parts.append(f"{kg:g} kg: best {best} {auc[best]:.1f} N s, g_E {auc['gE']:.1f}")
    outcome: Outcome = count_rule(wins, len(parts))
    return Verdict(CLAIMS["ge_most_robust"], outcome,
                   f"g_E has the largest area ({pipeline.polytope} margins, "
                   f"{'node trapezoid' if pipeline.name == 'paper' else 'continuous motion'}) "
                   f"among {', '.join(COMPARED)} in {wins} of {len(parts)} cases — "
                   + "; ".join(parts), key="ge_most_robust", pipeline=pipeline.name,
                   here="; ".join(parts), paper="g_E largest (IP and SQP)")


def first_node(found: dict, pipeline: Pipeline) -> Verdict:
    """Footnote 5 on one pipeline: with 2 kg, is g_C's first-node margin the largest."""
    first = {o: float(found[pipeline.name, PAYLOAD_KG, o, pipeline.polytope].node_n[0])
             for o in COMPARED if (pipeline.name, PAYLOAD_KG, o, pipeline.polytope) in found}
    if "gC" not in first:
        return Verdict(CLAIMS["gc_best_first_node"], "not run",
                       "g_C with the payload is not in this run", key="gc_best_first_node",
                       pipeline=pipeline.name)
    best = best_of(first)
    outcome: Outcome = "holds" if best == "gC" else "fails"
    detail = ", ".join(f"{o} {v:.1f}" for o, v in first.items())
    return Verdict(CLAIMS["gc_best_first_node"], outcome,
                   f"first-node margins with {PAYLOAD_KG:g} kg ({pipeline.polytope}) [N]: "
                   f"{detail}; the largest is {best}'s", key="gc_best_first_node",
                   pipeline=pipeline.name, here=f"best {best} ({first[best]:.1f} N; g_C "
                   f"{first['gC']:.1f})", paper="g_C best first node")


def _fig7(ctx: Context, found: dict, pipelines: tuple[Pipeline, ...],
          payloads: tuple[float, ...], objectives: tuple[str, ...]) -> str:
    fig, axes = subplots(len(payloads), len(pipelines), sharex=True)
    for i, kg in enumerate(payloads):
        for j, pipeline in enumerate(pipelines):
            ax = axes[i, j]
            for k, objective in enumerate(objectives):
                m = found.get((pipeline.name, kg, objective, pipeline.polytope))
                if m is None:
                    continue
                label = plan_label(objective) + (" (front)" if objective == "gF" else "")
                if pipeline.name == "paper":  # judged by its points: drawn through them
                    ax.plot(m.t_s, m.node_n, "o-", color=f"C{k}", ms=3, lw=1.2, label=label)
                else:  # judged by the motion: the continuous margin, the nodes marked
                    ax.plot(m.curve_t_s, m.curve_n, "-", color=f"C{k}", lw=1.2, label=label)
                    ax.plot(m.t_s, m.node_n, "o", color=f"C{k}", ms=3)
            ax.set_title(f"{pipeline.label}, {kg:g} kg, {pipeline.polytope} margins",
                         fontsize=9)
            ax.set_ylabel("margin, any direction [N]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    style_legend(axes[-1, -1], [("node margin", {"marker": "o", "linestyle": "", "ms": 3}),
                                ("through the nodes (paper pipeline)",
                                 {"marker": "o", "ms": 3}),
                                ("along the motion (ours)", {})], fontsize=7,
                 loc="lower right")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return save(fig, ctx.out_dir, "fig7_margins.png")
