r"""Figs 9 and 10: the paper's impulse along g_F's planned direction and opposite, in both
pipelines.

The test force of §7.3 (Fig. 9) is :math:`f(t) = 350\exp(-(t - 0.5)^2/0.02)` N along a unit
direction û (87.73 N s). For each cone direction of the run, g_F is planned for a push along
û, and both g_E and that g_F are checked under f along +û ("planned") and −û ("opposite"),
without payload, in each pipeline (:mod:`.pipelines`). The directions are the four sides of
the paper's Fig. 5 (0°, 90°, 180°, 270°) and a downward and an upward push:

* **statically**, as the paper did: :math:`\tau_k - J_k^T f(t_k)` at the nodes normalised by
  the limits (eq. 2, :func:`rfp_sim.plan.static_torques.static_torques`); the torque a plan
  needs is the peak |ρ| over joints and nodes, and it *exceeds* the limits when that peak
  is above 1 — the verdicts use these;
* **in the closed loop** (beyond the paper): the plan tracked in MuJoCo by the scenarios'
  default computed-torque controller with torque saturation (:func:`rfp_sim.sim.simulate`),
  the peak of the commanded |τ_cmd|/τ_lim and the share of steps with a saturated joint.

§8 also recommends g_E over g_F when the direction is unknown; that is checked on the area
under each plan's margin curve (any direction), as in Fig. 7
(:func:`rfp_sim.reproduce.margins_motion.own_auc`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.profiles import Impulse
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import cached_robot
from rfp_sim.plan.margins import node_torques
from rfp_sim.plan.static_torques import static_torques, torque_ratio
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.figures import limit_line, save, style_legend, subplots
from rfp_sim.reproduce.margins_motion import margins_of, own_auc
from rfp_sim.reproduce.pipelines import Pipeline
from rfp_sim.reproduce.plans import ConeDirection, plan_of, settings
from rfp_sim.reproduce.rules import all_rule, count_rule
from rfp_sim.reproduce.section import Context, SectionResult, Table, Verdict
from rfp_sim.sim import SimConfig, simulate, summarize

#: The paper's test impulse (§7.3, Fig. 9): peak [N], centre [s], width [s²].
PEAK_N, CENTER_S, WIDTH_S2 = 350.0, 0.5, 0.02
SENSES = (("planned", 1.0), ("opposite", -1.0))
OBJECTIVES = ("gE", "gF")
#: Vertical extent of the Fig. 10 panels [τ/τ_lim].
Y_LIMIT = 1.6


def less_torque(peak: dict, direction: str) -> bool:
    """g_F below g_E along its direction AND above g_E opposite (static peaks)."""
    return (peak[direction, "planned", "gF"] < peak[direction, "planned", "gE"]
            and peak[direction, "opposite", "gF"] > peak[direction, "opposite", "gE"])


def section(ctx: Context) -> SectionResult:
    cfg = settings(ctx.quick)
    robot = cached_robot(ctx.robot, 0.0)
    controller = default_controller(robot)
    rows: list[tuple] = []
    auc_rows: list[tuple] = []
    series: dict[str, Any] = {}
    runs: dict[tuple[str, str], dict[tuple[str, str], dict]] = {}
    failed: list[str] = []
    pipelines = cfg.pipelines()
    for pipeline in pipelines:
        try:
            ge = plan_of(robot, "gE", pipeline, cfg.intervals, use_cache=ctx.use_cache)
        except RfpSimError as e:
            failed.append(f"{pipeline.label}: {e}")
            continue
        ge_auc = own_auc(pipeline, margins_of(ge, robot, pipeline.polytope))
        for cone in cfg.impulse_directions:
            ctx.progress(f"Fig. 10: g_F {cone.label} ({pipeline.name})")
            try:
                gf = plan_of(robot, "gF", pipeline, cfg.intervals, use_cache=ctx.use_cache,
                             cone=cone)
            except RfpSimError as e:
                failed.append(f"{pipeline.label}, g_F {cone.label}: {e}")
                continue
            auc_rows.append((pipeline.name, cone.label, ge_auc,
                             own_auc(pipeline, margins_of(gf, robot, pipeline.polytope))))
            here = runs.setdefault((pipeline.name, cone.label), {})
            for sense, sign in SENSES:
                push = Impulse(sign * cone.force_unit(), PEAK_N, CENTER_S, WIDTH_S2)
                for name, traj in (("gE", ge), ("gF", gf)):
                    row, run = _one(robot, traj, controller, push)
                    rows.append((pipeline.name, cone.label, sense, name, *row))
                    here[sense, name] = run
            series[f"{pipeline.name}/{cone.label}"] = {
                f"{s}/{n}": {k: np.asarray(v).tolist() for k, v in r.items()}
                for (s, n), r in here.items()}
    if not rows:
        raise RfpSimError("no g_F plan converged: " + "; ".join(failed))
    table = Table("fig10_impulse", f"Fig. 10: the {PEAK_N:g} N impulse along g_F's direction "
                  "and opposite, peak |τ|/τ_lim",
                  ("pipeline", "g_F planned for", "push", "plan", "static peak", "joint",
                   "static nodes over", "closed-loop peak τ_cmd", "% steps saturated",
                   "run"), tuple(rows),
                  ("{}", "{}", "{}", "{}", "{:.3f}", "{:d}", "{:d}", "{:.3f}", "{:.1f}", "{}"),
                  note="Paper (Fig. 10): plots only — g_E within the limits both ways; g_F "
                       "below g_E along its direction and beyond the limits opposite. Static: "
                       "eq. 2 at the nodes, no feedback. Closed loop: default computed-torque "
                       "controller (ω = 50 rad/s), saturated at the limits; τ_cmd is the "
                       "command before saturation. No payload.")
    auc_table = Table("gf_any_direction", "g_E and g_F against a force from any direction: "
                      "area under the margin curve [N s]",
                      ("pipeline", "g_F planned for", "g_E AUC [N s]", "g_F AUC [N s]"),
                      tuple(auc_rows), ("{}", "{}", "{:.1f}", "{:.1f}"),
                      note="Each pipeline's polytope and area (Fig. 7's section). No payload.")
    figures = [_fig9(ctx)]
    for i, cone in enumerate(cfg.impulse_directions):
        panels = {p.name: runs[p.name, cone.label] for p in pipelines
                  if (p.name, cone.label) in runs}
        if panels:
            figures.append(_fig10(ctx, cone, pipelines, panels, i + 1))
    verdicts = []
    for pipeline in pipelines:
        if any(r[0] == pipeline.name for r in rows):
            verdicts += _verdicts(pipeline, rows, auc_rows)
    text = (f"Directions: {'; '.join(c.label for c in cfg.impulse_directions)}; N = "
            f"{cfg.intervals}. Fig. 9 is the force profile (impulse "
            f"{Impulse(0.0, PEAK_N, CENTER_S, WIDTH_S2).impulse_ns:.2f} N s); each Fig. 10 "
            "shows, per pipeline, g_E and g_F under the push along g_F's direction (top) and "
            "opposite (bottom). " + " ".join(f"**{p.label}**: {p.describe()}."
                                             for p in pipelines)
            + "".join(f" Left out: {reason}." for reason in failed))
    return SectionResult(key="impulse", title="§7.3 Expected vs unexpected forces (Figs 9–10)",
                         text=text, tables=(table, auc_table), figures=tuple(figures),
                         data={"series": series, "not_planned": failed},
                         verdicts=tuple(verdicts))


def _one(robot: Any, traj: Any, controller: Any, push: Impulse) -> tuple[tuple, dict]:
    """One plan under one push: the table cells and the curves of Fig. 10."""

    static = static_torques(traj, robot, push)
    log = simulate(robot, traj, controller, push, SimConfig(compute_margins=False))
    summary = summarize(log, robot.limits)
    lim = robot.limits
    cmd = torque_ratio(log.tau_cmd, lim.tau_min, lim.tau_max)
    cells = (float(np.abs(static.ratio).max()), int(static.peak_ratio.argmax()) + 1,
             int(static.exceeds.any(1).sum()), max(summary.peak_tau_cmd_ratio or [np.nan]),
             summary.saturated_pct, summary.ending())
    return cells, {"t_nodes_s": static.t, "static_ratio": static.ratio,
                   "nominal_ratio": torque_ratio(node_torques(traj, robot), lim.tau_min,
                                                 lim.tau_max),
                   "t_sim_s": log.t[::10], "cmd_ratio": cmd[::10]}


def _verdicts(pipeline: Pipeline, rows: list[tuple], auc_rows: list[tuple]) -> list[Verdict]:
    mine = [r for r in rows if r[0] == pipeline.name]
    peak = {(r[1], r[2], r[3]): r[4] for r in mine}
    directions = list(dict.fromkeys(r[1] for r in mine))
    both = [d for d in directions if less_torque(peak, d)]
    detail = "; ".join(f"{d}: along gF {peak[d, 'planned', 'gF']:.2f} vs gE "
                       f"{peak[d, 'planned', 'gE']:.2f}, opposite gF "
                       f"{peak[d, 'opposite', 'gF']:.2f} vs gE {peak[d, 'opposite', 'gE']:.2f}"
                       for d in directions)
    over = [d for d in directions if peak[d, "opposite", "gF"] > 1.0]
    ge_cases = [(d, s) for d in directions for s, _ in SENSES]
    ge_inside = [c for c in ge_cases if peak[c[0], c[1], "gE"] <= 1.0]
    auc = [r for r in auc_rows if r[0] == pipeline.name]
    prefer = [r for r in auc if r[2] > r[3]]
    n = len(directions)
    return [
        Verdict(CLAIMS["gf_less_torque"], count_rule(len(both), n),
                f"static peak |τ|/τ_lim — {detail}; both halves in {len(both)} of {n}",
                key="gf_less_torque", pipeline=pipeline.name,
                here=f"{len(both)}/{n} directions", paper="holds in its Fig. 10"),
        Verdict(CLAIMS["gf_opposite_exceeds"], all_rule(len(over), n),
                f"g_F over the limits under the opposite push in {len(over)} of {n} "
                "directions (" + ", ".join(f"{d} {peak[d, 'opposite', 'gF']:.2f}"
                                           for d in directions) + ")",
                key="gf_opposite_exceeds", pipeline=pipeline.name,
                here=f"{len(over)}/{n} directions", paper="exceeds in its Fig. 10"),
        Verdict(CLAIMS["ge_within_limits"], all_rule(len(ge_inside), len(ge_cases)),
                f"g_E within the limits in {len(ge_inside)} of {len(ge_cases)} pushes ("
                + ", ".join(f"{d} {s} {peak[d, s, 'gE']:.2f}" for d, s in ge_cases) + ")",
                key="ge_within_limits", pipeline=pipeline.name,
                here=f"{len(ge_inside)}/{len(ge_cases)} pushes", paper="within, both ways"),
        Verdict(CLAIMS["ge_for_unknown"], count_rule(len(prefer), len(auc)),
                f"g_E's area under the margin curve exceeds g_F's in {len(prefer)} of "
                f"{len(auc)} directions (" + "; ".join(f"{r[1]}: g_E {r[2]:.1f} vs g_F "
                                                       f"{r[3]:.1f} N s" for r in auc) + ")",
                key="ge_for_unknown", pipeline=pipeline.name,
                here=f"{len(prefer)}/{len(auc)} directions", paper="recommendation (§8)"),
    ]


def _fig9(ctx: Context) -> str:
    fig, axes = subplots(1, 1, width_in=5.0)
    t = np.linspace(0.0, 1.0, 401)
    ax = axes[0, 0]
    ax.plot(t, PEAK_N * np.exp(-((t - CENTER_S) ** 2) / WIDTH_S2), label="f(t)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|f| [N]")
    ax.set_title("Test force f(t) = 350 exp(−(t − 0.5)²/0.02) N")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save(fig, ctx.out_dir, "fig9_impulse_profile.png")


def _fig10(ctx: Context, cone: ConeDirection, pipelines: tuple[Pipeline, ...],
           panels: dict[str, dict], index: int) -> str:
    columns = [(p, name) for p in pipelines if p.name in panels for name in OBJECTIVES]
    fig, axes = subplots(len(SENSES), len(columns), sharex=True, sharey=True, width_in=3.4)
    joints = 0
    for i, (sense, _) in enumerate(SENSES):
        for j, (pipeline, name) in enumerate(columns):
            ax, run = axes[i, j], panels[pipeline.name][sense, name]
            joints = run["static_ratio"].shape[1]
            for k in range(joints):
                color = f"C{k}"
                ax.plot(run["t_nodes_s"], run["static_ratio"][:, k], "o-", color=color, ms=3,
                        lw=1.2)
                ax.plot(run["t_nodes_s"], run["nominal_ratio"][:, k], ":", color=color, lw=1)
                ax.plot(run["t_sim_s"], run["cmd_ratio"][:, k], "-", color=color, lw=0.5,
                        alpha=0.6)
            for y in (-1.0, 1.0):
                limit_line(ax, y)
            ax.set_ylim(-Y_LIMIT, Y_LIMIT)  # a diverged run's commands leave the plot
            ax.set_title(f"{pipeline.name}: {name}, push {sense}", fontsize=9)
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    for ax in axes[:, 0]:
        ax.set_ylabel("τ / τ_lim [–]")
    style_legend(axes[0, 0], [
        ("eq. 2 at the nodes (static)", {"marker": "o", "ms": 3}),
        ("planned torque", {"linestyle": ":"}),
        ("closed-loop command", {"linewidth": 0.5}),
        ("torque limit", {"color": "0.4", "linestyle": "--"}),
    ], fontsize=6)
    style_legend(axes[0, -1], [(f"joint {k + 1}", {"color": f"C{k}"}) for k in range(joints)],
                 fontsize=6, ncol=2)
    fig.suptitle(f"g_F planned for a push {cone.label}", fontsize=10)
    return save(fig, ctx.out_dir, f"fig10_torques_{index}.png")
