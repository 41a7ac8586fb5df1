r"""Section — how much the verdicts depend on the robot model.

The report's key findings are re-run on every bundled 7-DoF arm: ``kuka_lwr4`` (our estimated
LWR4+ link inertials), ``kuka_lwr4_isir`` (the same arm with the CAD-derived inertials of the
ISIR LWR4+ description, ``mjcf/kuka_lwr4_isir.toml``) and ``kuka_iiwa14``, plus the report's
own robot if it is another. Per arm:

* **Figs 7–8** — which objective has the largest area under its margin curve
  (:func:`rfp_sim.plan.margins.plan_margins`) per payload and polytope method, and the g_E − g_D
  improvement over the nodes (mean ± std [N], §7.2.2); the exact margin along the motion of
  g_A, g_D and g_E drawn per arm;
* **the demo's push** — the paper's 350 N impulse along ``rfp-sim demo``'s direction on g_A
  and g_E (:func:`rfp_sim.reproduce.impulse.demo_push_run`): does g_A saturate and g_E not;
* **the margin claim** — the quasi-static saturation onset of g_E along the worst exact
  direction, bisected in the closed loop, against the exact and pinv predictions
  (:func:`rfp_sim.reproduce.onset_validation.run_probe`).

The demo's push direction and the whiteboard were chosen on ``kuka_lwr4``; on another arm they
are simply the same task. The quick run checks the arms without payload, at one instant.
"""

from __future__ import annotations

import numpy as np

from rfp_sim.model.robot import cached_robot
from rfp_sim.plan.margins import motion_margins, plan_margins
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.reproduce.plans import PAYLOAD_KG, report_plan, settings
from rfp_sim.reproduce.section import Context, SectionResult, Table, Verdict, outcome_of

ROBOTS = ("kuka_lwr4", "kuka_lwr4_isir", "kuka_iiwa14")
METHODS = ("exact", "pinv")
QUICK_OBJECTIVES = ("gA", "gD", "gE")
FIGURE_OBJECTIVES = ("gA", "gD", "gE")
#: Instants of the onset check per arm (quick, full).
ONSET_INSTANTS = (1, 3)
CURVE_POINTS = 101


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
                demo_rows += _demo_rows(ctx, name, plans)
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
               "closed-loop peak τ_cmd", "diverged"), tuple(demo_rows),
              ("{}", "{}", "{:.1f}", "{:.1f}", "{:.3f}", "{}"),
              note="The 350 N impulse along the demo's direction; the push is admissible "
                   "when the margin over the push exceeds 350 N."),
        Table("model_onsets", "Quasi-static saturation onset of g_E per robot model [N]",
              ("robot", "t* [s]", "side", "measured [N]", "exact [N]", "pinv [N]",
               "exact error [%]", "pinv error [%]"), tuple(onset_rows),
              ("{}", "{:.3f}", "{}", "{:.1f}", "{:.1f}", "{:.1f}", "{:+.2f}", "{:+.2f}"),
              note="Stiff computed torque (ω = 200 rad/s), 150 ms ramp along the worst exact "
                   "direction; predictions over the push window, errors relative to the "
                   "measured onset (the validation section's method)."),
    )
    per_robot = {name: _verdict(name, margin_rows, demo_rows, onset_rows) for name in robots}
    verdicts = (*per_robot.values(), _inertials_verdict(per_robot, margin_rows))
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


def _demo_rows(ctx: Context, name: str, plans: dict) -> list[tuple]:
    from controllers import default_controller
    from rfp_sim.reproduce.impulse import demo_push_run

    robot = cached_robot(name, 0.0)
    rows = []
    for objective in ("gA", "gE"):
        ctx.progress(f"{name}: demo push on {objective}")
        run = demo_push_run(robot, plans[objective], default_controller(robot))
        rows.append((name, objective, run.exact_n, run.saturated_pct, run.closed_loop_peak,
                     run.diverged))
    return rows


def _onset_rows(ctx: Context, name: str, traj: Trajectory) -> list[tuple]:
    from rfp_sim.prediction.instants import reference_at, worst_direction
    from rfp_sim.reproduce.onset_validation import Probe, run_probe, spread_instants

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


def _verdict(robot: str, margin_rows: list, demo_rows: list, onset_rows: list) -> Verdict:
    from rfp_sim.reproduce.onset_validation import QUASI_STATIC_RTOL

    mine = [r for r in margin_rows if r[0] == robot]
    wins = sum(r[3] == "gE" for r in mine)
    ahead = sum(r[6] > 0 for r in mine)
    demo = {r[1]: r for r in demo_rows if r[0] == robot}
    demo_ok = demo["gA"][3] > 0 and demo["gE"][3] == 0
    errors = [abs(r[6]) for r in onset_rows if r[0] == robot]
    onset_ok = max(errors) <= 100 * QUASI_STATIC_RTOL
    held = wins == len(mine) and ahead == len(mine) and demo_ok and onset_ok
    partly = wins > 0 or ahead > 0 or demo_ok or onset_ok
    return Verdict(
        f"on {robot}: g_E most robust and ahead of g_D; the demo's push separates g_A from "
        "g_E; the exact set predicts the onset", outcome_of(held, partly),
        f"g_E has the largest AUC in {wins} of {len(mine)} (payload, method) cases and beats "
        f"g_D on average in {ahead} (" + "; ".join(
            f"{r[1]:g} kg {r[2]} {r[6]:.1f} ± {r[7]:.1f} N" for r in mine)
        + f"); demo push saturates g_A on {demo['gA'][3]:.1f} % and g_E on "
        f"{demo['gE'][3]:.1f} % of the steps (exact margins over the push "
        f"{demo['gA'][2]:.0f} and {demo['gE'][2]:.0f} N against 350 N); quasi-static onset "
        f"error of the exact set at most {max(errors):.2f} % over {len(errors)} "
        f"instant{'s' if len(errors) != 1 else ''}", key=f"model:{robot}")


def _inertials_verdict(per_robot: dict[str, Verdict], margin_rows: list) -> Verdict:
    """Do the findings change between our estimated and the CAD LWR4+ inertials?"""
    estimate, cad = "kuka_lwr4", "kuka_lwr4_isir"
    outcome = {name: v.outcome for name, v in per_robot.items()}
    gain = {(r[0], r[1], r[2]): r[6] for r in margin_rows}
    shifts = "; ".join(f"{p:g} kg {m} {gain[estimate, p, m]:.1f} → {gain[cad, p, m]:.1f} N"
                       for (name, p, m) in gain if name == estimate)
    same = outcome[estimate] == outcome[cad]
    return Verdict(
        "the verdicts above do not depend on the LWR4+ link inertials (estimate vs CAD)",
        outcome_of(same, False),
        f"compares the outcomes of the per-arm verdicts, not the numbers: {estimate} "
        f"(estimate) {outcome[estimate]}, {cad} (CAD inertials) {outcome[cad]}; the numbers "
        f"move — g_E − g_D improvement from the estimate to the CAD inertials: {shifts}",
        key="model:inertials")


def _figure(ctx: Context, robots: tuple[str, ...], curves: dict, t: np.ndarray) -> str:
    from rfp_sim.reproduce.figures import save, subplots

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
