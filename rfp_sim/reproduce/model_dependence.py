r"""Section — how much the verdicts depend on the robot model.

The report's key findings are re-run on every bundled 7-DoF arm: ``kuka_lwr4`` (our estimated
LWR4+ link inertials), ``kuka_lwr4_isir`` (the same arm with the CAD-derived inertials of the
ISIR LWR4+ description, ``mjcf/kuka_lwr4_isir.toml``) and ``kuka_iiwa14``, plus the report's
own robot if it is another. Per arm:

* **Figs 7–8** — which objective has the largest area under its margin curve
  (:func:`rfp_sim.plan.margins.plan_margins`) per payload and polytope method, and the g_E − g_D
  improvement over the nodes (mean ± std [N], §7.2.2); the exact margin along the motion of
  g_A, g_D and g_E drawn per arm;
* **the demo's push** — the paper's 350 N impulse on g_A and g_E along the direction the
  demo's rule (:func:`rfp_sim.plan.demo_push.demo_push`) picks from that arm's plans
  (:func:`rfp_sim.reproduce.demo_check.demo_rows`): the margins over the push put g_A below
  the peak and g_E above it, and the closed loop saturates g_A and not g_E;
* **the margin claim** — the quasi-static saturation onset of g_E along the worst exact
  direction, bisected in the closed loop, against the exact and pinv predictions
  (:func:`rfp_sim.reproduce.onset_validation.run_probe`).

Every finding is a yes or no per arm, the margins judged by our pipeline's exact set (the
pinv rows of the table are for information); the arm's verdict counts them
(:func:`~rfp_sim.reproduce.rules.count_rule`: holds in ≥ 80 % of them, fails in ≤ 20 %).
On ``kuka_iiwa14`` the §7.2 findings test the paper's §8.1 ("the relative differences
observed should generalize"). Between ``kuka_lwr4`` and ``kuka_lwr4_isir`` every finding must
keep its outcome, and every g_E − g_D mean move by less than :data:`INERTIAL_SHIFT` of the
larger, for the inertials not to matter. The plans are our pipeline's. The whiteboard was
chosen on ``kuka_lwr4``; on another arm it is simply the same task. The quick run checks the
arms without payload, at one instant.
"""

from __future__ import annotations

import numpy as np

from rfp_sim.model.robot import cached_robot
from rfp_sim.plan.margins import motion_margins, plan_margins
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.prediction.instants import reference_at, worst_direction
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.demo_check import PEAK_N, demo_rows
from rfp_sim.reproduce.figures import save, subplots
from rfp_sim.reproduce.onset_validation import QUASI_STATIC_RTOL, Probe, run_probe, spread_instants
from rfp_sim.reproduce.plans import PAYLOAD_KG, report_plan, settings
from rfp_sim.reproduce.rules import count_rule
from rfp_sim.reproduce.section import Context, Outcome, SectionResult, Table, Verdict

ROBOTS = ("kuka_lwr4", "kuka_lwr4_isir", "kuka_iiwa14")
METHODS = ("exact", "pinv")
QUICK_OBJECTIVES = ("gA", "gD", "gE")
FIGURE_OBJECTIVES = ("gA", "gD", "gE")
#: Instants of the onset check per arm (quick, full).
ONSET_INSTANTS = (1, 3)
CURVE_POINTS = 101
#: The polytope the findings are judged by: our pipeline's (the pinv rows are information).
OWN_METHOD = "exact"
#: A g_E − g_D mean that moves by this share of the larger between the inertial sets counts
#: as moved (claim "inertials").
INERTIAL_SHIFT = 0.10


def section(ctx: Context) -> SectionResult:
    cfg = settings(ctx.quick)
    robots = tuple(dict.fromkeys((ctx.robot, *ROBOTS)))
    objectives = QUICK_OBJECTIVES if ctx.quick else tuple(o for o in cfg.objectives
                                                          if o != "gF")
    payloads = (0.0,) if ctx.quick else (0.0, PAYLOAD_KG)
    margin_rows, demo_rows, onset_rows = [], [], []
    curves: dict[str, list[float]] = {}
    t_curve = np.linspace(0.0, 1.0, CURVE_POINTS)
    for name in robots:
        for payload in payloads:
            plans = {}
            for objective in objectives:
                ctx.progress(f"{name} {objective} {payload:g} kg")
                plans[objective] = report_plan(cached_robot(name, payload), objective,
                                               cfg.intervals, use_cache=ctx.use_cache)
            margin_rows += _margin_rows(name, payload, plans)
            if payload == 0.0:
                robot = cached_robot(name, 0.0)
                for objective in FIGURE_OBJECTIVES:
                    traj = plans[objective]
                    curves[f"{name}/{objective}"] = motion_margins(
                        traj, robot, traj.t[0] + t_curve * traj.duration, "exact").tolist()
                demo_rows += _demo_rows(ctx, name, cfg.intervals)
                onset_rows += _onset_rows(ctx, name, plans["gE"])
    tables = (
        Table("model_dependence", "The §7.2 margin claims per robot model",
              ("robot", "payload [kg]", "method", "largest AUC", "its AUC [N s]",
               "gE AUC [N s]", "gE − gD mean [N]", "gE − gD std [N]"), tuple(margin_rows),
              ("{}", "{:g}", "{}", "{}", "{:.1f}", "{:.1f}", "{:.2f}", "{:.2f}"),
              note="The paper's improvement: 53.2 ± 6.52 N (no payload), 40.55 ± 21.37 N "
                   "(2 kg), Ferrolho et al. 2021, §7.2.2."),
        Table("model_demo_push", "rfp-sim demo's push per robot model (no payload)",
              ("robot", "plan", "exact margin over the push [N]", "% steps saturated",
               "closed-loop peak τ_cmd", "run"), tuple(demo_rows),
              ("{}", "{}", "{:.1f}", "{:.1f}", "{:.3f}", "{}"),
              note="The 350 N impulse along the direction the demo's rule picks on each "
                   "arm's own plans; the push is admissible when the margin over the push "
                   "exceeds 350 N."),
        Table("model_onsets", "Quasi-static saturation onset of g_E per robot model [N]",
              ("robot", "t* [s]", "side", "measured [N]", "exact [N]", "pinv [N]",
               "exact error [%]", "pinv error [%]"), tuple(onset_rows),
              ("{}", "{:.3f}", "{}", "{:.1f}", "{:.1f}", "{:.1f}", "{:+.2f}", "{:+.2f}"),
              note="Stiff computed torque (ω = 200 rad/s), 150 ms ramp along the worst exact "
                   "direction; predictions over the push window, errors relative to the "
                   "measured onset (the validation section's method)."),
    )
    per_robot = {name: findings(name, margin_rows, demo_rows, onset_rows) for name in robots}
    verdicts: tuple[Verdict, ...] = tuple(_verdict(n, f) for n, f in per_robot.items())
    if "kuka_iiwa14" in per_robot:
        verdicts += (_generalizes("kuka_iiwa14", per_robot["kuka_iiwa14"]),)
    if {"kuka_lwr4", "kuka_lwr4_isir"} <= set(per_robot):
        verdicts += (_inertials_verdict(per_robot, margin_rows),)
    text = (f"Objectives {', '.join(objectives)} on N = {cfg.intervals} intervals, payloads "
            f"{', '.join(f'{p:g} kg' for p in payloads)}, robots {', '.join(robots)}. "
            "`kuka_lwr4` carries our estimated LWR4+ inertials, `kuka_lwr4_isir` the CAD "
            "inertials of the ISIR LWR4+ description (same kinematics and limits); the "
            "verdicts below say, per arm, which findings hold.")
    return SectionResult(key="model_dependence", title="Dependence on the robot model",
                         text=text, tables=tables,
                         figures=(_figure(ctx, robots, curves, t_curve),),
                         data={"t_curve_s": t_curve.tolist(), "curves_exact_n": curves},
                         verdicts=verdicts)


def _margin_rows(name: str, payload: float, plans: dict) -> list[tuple]:
    robot = cached_robot(name, payload)
    nodes, auc = {}, {}
    for objective, traj in plans.items():
        for method in METHODS:
            m = plan_margins(traj, robot, method)
            nodes[objective, method], auc[objective, method] = m.margin_n, m.area_n_s
    rows = []
    for method in METHODS:
        of_method = {o: auc[o, method] for o in plans}
        best = max(of_method, key=of_method.__getitem__)
        d = nodes["gE", method] - nodes["gD", method]
        rows.append((name, payload, method, best, auc[best, method], auc["gE", method],
                     float(np.mean(d)), float(np.std(d))))
    return rows


def _demo_rows(ctx: Context, name: str, intervals: int) -> list[tuple]:
    _, rows = demo_rows(ctx, name, intervals)
    return [(name, objective, run.margin_over_push_n, run.saturated_pct, run.closed_loop_peak,
             run.ended) for objective, run in rows]


def _onset_rows(ctx: Context, name: str, traj: Trajectory) -> list[tuple]:
    robot = cached_robot(name, 0.0)
    count = ONSET_INSTANTS[0 if ctx.quick else 1]
    rows = []
    for t_s, side in spread_instants(traj, count, interior=True):
        ctx.progress(f"{name}: onset at t = {t_s:.2f} s")
        u = worst_direction(robot, reference_at(traj, t_s, side))
        out = run_probe(Probe(name, "gE", traj, t_s, side, u, "worst", "quasi-static"))
        measured = out.onset.onset_n
        rows.append((name, t_s, side, measured, out.window_exact_n, out.window_pinv_n,
                     100.0 * (out.window_exact_n / measured - 1.0),
                     100.0 * (out.window_pinv_n / measured - 1.0)))
    return rows


def findings(robot: str, margin_rows: list, demo_rows: list,
             onset_rows: list) -> dict[str, bool]:
    """The per-arm findings (module docstring), each True where it holds on ``robot``."""

    out = {}
    for r in (r for r in margin_rows if r[0] == robot and r[2] == OWN_METHOD):
        out[f"{r[1]:g} kg: g_E largest AUC"] = r[3] == "gE"
        out[f"{r[1]:g} kg: g_E ahead of g_D"] = r[6] > 0
    demo = {r[1]: r for r in demo_rows if r[0] == robot}
    if demo:
        out["demo push separates g_A and g_E"] = (
            demo["gA"][2] < PEAK_N <= demo["gE"][2] and demo["gA"][3] > 0 and demo["gE"][3] == 0)
    errors = [abs(r[6]) for r in onset_rows if r[0] == robot]
    if errors:
        out["exact set within 2 % of the onset"] = max(errors) <= 100 * QUASI_STATIC_RTOL
    return out


def _verdict(robot: str, found: dict[str, bool]) -> Verdict:
    held = [k for k, v in found.items() if v]
    failed = [k for k, v in found.items() if not v]
    return Verdict(
        f"on {robot}: the report's key findings hold", count_rule(len(held), len(found)),
        f"{len(held)} of {len(found)} findings hold" + (f"; not: {'; '.join(failed)}"
                                                        if failed else ""),
        key=f"model:{robot}", pipeline="ours", here=f"{len(held)}/{len(found)} findings")


def _generalizes(robot: str, found: dict[str, bool]) -> Verdict:
    margins = {k: v for k, v in found.items() if "g_E" in k and "kg" in k}
    held = sum(margins.values())
    return Verdict(CLAIMS["generalizes"], count_rule(held, len(margins)),
                   f"on {robot}: {held} of {len(margins)} §7.2 findings hold"
                   + "".join(f"; not: {k}" for k, v in margins.items() if not v),
                   key="generalizes", pipeline="ours", here=f"{held}/{len(margins)} findings",
                   paper="speculated")


def inertials_outcome(flips: int, largest_shift: float) -> Outcome:
    """fails if a finding flips, partly if only a g_E − g_D mean moves by ≥ 10 % of the
    larger, holds otherwise."""
    return "fails" if flips else "partly" if largest_shift >= INERTIAL_SHIFT else "holds"


def _inertials_verdict(per_robot: dict[str, dict[str, bool]], margin_rows: list) -> Verdict:
    """Do the findings, and the numbers, change between our estimated and the CAD LWR4+
    inertials?"""
    estimate, cad = "kuka_lwr4", "kuka_lwr4_isir"
    a, b = per_robot[estimate], per_robot[cad]
    flipped = [k for k in a if k in b and a[k] != b[k]]
    gain = {(r[0], r[1], r[2]): r[6] for r in margin_rows}
    shifts = []
    for (name, p, m), value in gain.items():
        if name == estimate and (cad, p, m) in gain:
            other = gain[cad, p, m]
            shifts.append((p, m, value, other,
                           abs(other - value) / max(abs(value), abs(other), 1e-9)))
    largest = max((s[4] for s in shifts), default=0.0)
    return Verdict(
        CLAIMS["inertials"], inertials_outcome(len(flipped), largest),
        (f"findings that flip: {'; '.join(flipped)}" if flipped else "no finding flips")
        + "; g_E − g_D from the estimated to the CAD inertials: " + "; ".join(
            f"{p:g} kg {m} {v:.1f} → {o:.1f} N ({100 * s:.0f} %)" for p, m, v, o, s in shifts),
        key="inertials", pipeline="ours",
        here=f"{len(flipped)} flips, largest shift {100 * largest:.0f} %")


def _figure(ctx: Context, robots: tuple[str, ...], curves: dict, t: np.ndarray) -> str:
    fig, axes = subplots(1, len(robots), sharey=True, width_in=3.6)
    for ax, name in zip(axes[0], robots, strict=True):
        for objective in FIGURE_OBJECTIVES:
            ax.plot(t, curves[f"{name}/{objective}"], label=objective)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("exact margin along the motion [N]")
    axes[0, 0].legend(fontsize=7)
    return save(fig, ctx.out_dir, "model_dependence.png")
