r"""Section 3 — Figs 9 and 10: the paper's impulse along g_F's planned direction and opposite.

The test force of §7.3 (Fig. 9) is :math:`f(t) = 350\exp(-(t - 0.5)^2/0.02)` N along a unit
direction û (87.73 N s). For each cone direction of the run, g_F is planned for a push along
û (:mod:`.plans`), and both g_E and that g_F are checked under f along +û ("planned") and −û
("opposite"), without payload:

* **statically**, as the paper did: :math:`\tau_k - J_k^T f(t_k)` at the nodes normalised by
  the limits (eq. 2, :func:`rfp_sim.plan.static_torques.static_torques`); a trajectory *exceeds*
  when some |ρ| > 1;
* **in the closed loop**: the plan tracked in MuJoCo by the scenarios' default computed-torque
  controller with torque saturation (:func:`rfp_sim.sim.simulate`), the peak of the commanded
  |τ_cmd|/τ_lim per run and the share of steps with a saturated joint.

The same impulse along ``rfp-sim demo``'s direction
(:data:`~rfp_sim.reproduce.claims.DEMO_PUSH_VECTOR`) is run on g_A and g_E with their exact and
pinv directional margins over the push (the minimum of s*(t)/p(t), the ``static`` and
``pinv`` predictions of :func:`rfp_sim.prediction.predict_onset`): the demo's push must
saturate g_A and not g_E.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from rfp_sim.disturbance.profiles import Impulse
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import cached_robot
from rfp_sim.plan.margins import node_torques
from rfp_sim.plan.static_torques import static_torques, torque_ratio
from rfp_sim.reproduce.claims import CLAIMS, DEMO_PUSH_VECTOR
from rfp_sim.reproduce.plans import ConeDirection, report_plan, settings
from rfp_sim.reproduce.section import Context, SectionResult, Table, Verdict, outcome_of

#: The paper's test impulse (§7.3, Fig. 9): peak [N], centre [s], width [s²].
PEAK_N, CENTER_S, WIDTH_S2 = 350.0, 0.5, 0.02
SENSES = (("planned", 1.0), ("opposite", -1.0))
OBJECTIVES = ("gE", "gF")
#: Vertical extent of the Fig. 10 panels [τ/τ_lim].
Y_LIMIT = 1.6


def section(ctx: Context) -> SectionResult:
    from controllers import default_controller
    from rfp_sim.sim import SimConfig, simulate, summarize

    cfg = settings(ctx.quick)
    robot = cached_robot(ctx.robot, 0.0)
    controller = default_controller(robot)
    ge = report_plan(robot, "gE", cfg.intervals, use_cache=ctx.use_cache)
    rows: list[tuple] = []
    series: dict[str, Any] = {}
    figures = [_fig9(ctx)]
    failed: list[str] = []  # directions whose g_F did not converge, with the reason
    for cone in cfg.impulse_directions:
        ctx.progress(f"plan gF {cone.label}")
        try:
            gf = report_plan(robot, "gF", cfg.intervals, use_cache=ctx.use_cache, cone=cone)
        except RfpSimError as e:
            failed.append(f"g_F {cone.label}: {e}")
            continue
        plans = {"gE": ge, "gF": gf}
        runs: dict[tuple[str, str], dict[str, Any]] = {}
        for sense, sign in SENSES:
            push = Impulse(sign * cone.force_unit(), PEAK_N, CENTER_S, WIDTH_S2)
            for name, traj in plans.items():
                ctx.progress(f"{name} {cone.label} {sense}")
                static = static_torques(traj, robot, push)
                log = simulate(robot, traj, controller, push, SimConfig(compute_margins=False))
                summary = summarize(log, robot.limits)
                cmd = torque_ratio(log.tau_cmd, robot.limits.tau_min, robot.limits.tau_max)
                rows.append((cone.label, sense, name, float(static.peak_ratio.max()),
                             int(static.peak_ratio.argmax()) + 1, int(static.exceeds.any(1).sum()),
                             max(summary.peak_tau_cmd_ratio or [np.nan]),
                             summary.saturated_any_pct, summary.diverged))
                runs[sense, name] = {"t_nodes_s": static.t, "static_ratio": static.ratio,
                                     "nominal_ratio": torque_ratio(
                                         node_torques(traj, robot), robot.limits.tau_min,
                                         robot.limits.tau_max),
                                     "t_sim_s": log.t[::10], "cmd_ratio": cmd[::10]}
        series[cone.label] = {f"{s}/{n}": v for (s, n), v in runs.items()}
        figures.append(_fig10(ctx, cone, runs, len(figures)))
    if not rows:
        raise RfpSimError("no g_F plan converged: " + "; ".join(failed))
    table = Table("fig10_impulse", f"The {PEAK_N:g} N impulse along g_F's direction and "
                  "opposite: peak |τ|/τ_lim", ("g_F planned for", "push", "plan",
                                               "static peak", "joint", "static nodes over",
                                               "closed-loop peak τ_cmd", "% steps saturated",
                                               "diverged"), tuple(rows),
                  ("{}", "{}", "{}", "{:.3f}", "{:d}", "{:d}", "{:.3f}", "{:.1f}", "{}"),
                  note="Static: eq. 2 at the nodes, no feedback. Closed loop: default "
                       "computed-torque controller (ω = 50 rad/s), saturated at the limits; "
                       "τ_cmd is the command before saturation. No payload.")
    demo_table, demo_verdict = _demo_push(ctx, robot, controller, ge, cfg.intervals)
    text = (f"Directions: {'; '.join(c.label for c in cfg.impulse_directions)}. Fig. 9 is the "
            f"force profile (impulse {Impulse(0.0, PEAK_N, CENTER_S, WIDTH_S2).impulse_ns:.2f}"
            " N s); each Fig. 10 panel shows g_E (left) and g_F (right) under the push along "
            "g_F's direction (top) and opposite (bottom): eq. 2 at the nodes (markers), the "
            "closed-loop command (thin) and the planned torques (dotted)."
            + "".join(f" Left out: {reason}." for reason in failed))
    return SectionResult(key="impulse", title="§7.3 Expected vs unexpected forces (Figs 9–10)",
                         text=text, tables=(table, demo_table), figures=tuple(figures),
                         data={"series": series, "not_planned": failed},
                         verdicts=(_verdict(rows, failed), demo_verdict))


def _closed_loop(robot: Any, traj: Any, controller: Any, push: Impulse) -> Any:
    from rfp_sim.sim import SimConfig, simulate, summarize

    log = simulate(robot, traj, controller, push, SimConfig(compute_margins=False))
    return summarize(log, robot.limits)


class DemoPushRun(NamedTuple):
    """One plan under the demo's impulse: margins over the push and what the loop did."""

    exact_n: float  # [N] min over the push of the exact directional margin / profile
    pinv_n: float  # [N] the same for the pinv zonotope
    static_peak: float  # eq. 2 peak |τ|/τ_lim at the nodes
    closed_loop_peak: float  # peak |τ_cmd|/τ_lim in the closed loop
    saturated_pct: float  # % of steps with a saturated joint
    diverged: bool


def demo_push_run(robot: Any, traj: Any, controller: Any) -> DemoPushRun:
    """The paper's impulse along ``rfp-sim demo``'s direction on one plan (no payload)."""
    from rfp_sim.disturbance.profiles import resolve_direction
    from rfp_sim.prediction import ImpulsePush, OnsetPredictor

    u = resolve_direction(DEMO_PUSH_VECTOR)
    push = Impulse(u, PEAK_N, CENTER_S, WIDTH_S2)
    predictor = OnsetPredictor(robot, traj, controller, float(traj.t[0]) + CENTER_S,
                               push=ImpulsePush(WIDTH_S2))
    exact, pinv = (predictor.predict(u, method).onset_n for method in ("static", "pinv"))
    summary = _closed_loop(robot, traj, controller, push)
    return DemoPushRun(exact, pinv, float(static_torques(traj, robot, push).peak_ratio.max()),
                       max(summary.peak_tau_cmd_ratio or [np.nan]), summary.saturated_any_pct,
                       summary.diverged)


def _demo_push(ctx: Context, robot: Any, controller: Any, ge: Any,
               intervals: int) -> tuple[Table, Verdict]:
    """The demo's impulse on g_A and g_E: margins over the push, static and closed loop."""
    from rfp_sim.disturbance.profiles import resolve_direction

    u = resolve_direction(DEMO_PUSH_VECTOR)
    rows = []
    for name, traj in (("gA", report_plan(robot, "gA", intervals, use_cache=ctx.use_cache)),
                       ("gE", ge)):
        ctx.progress(f"demo push on {name}")
        rows.append((name, *demo_push_run(robot, traj, controller)))
    table = Table("demo_push", f"rfp-sim demo's push: {PEAK_N:g} N impulse along "
                  f"{tuple(round(float(x), 3) for x in u)}",
                  ("plan", "exact margin over the push [N]", "pinv margin over the push [N]",
                   "static peak", "closed-loop peak τ_cmd", "% steps saturated", "diverged"),
                  tuple(rows), ("{}", "{:.1f}", "{:.1f}", "{:.3f}", "{:.3f}", "{:.1f}", "{}"),
                  note="Margin over the push: min over the impulse of the directional margin "
                       "along the push divided by the profile p(t); the push is admissible "
                       "when it exceeds the peak.")
    (_, a_exact, _, _, _, a_sat, _), (_, e_exact, _, _, _, e_sat, _) = rows
    verdict = Verdict(
        "rfp-sim demo's push: g_A cannot resist it, g_E can", outcome_of(
            a_sat > 0 and e_sat == 0, a_sat > e_sat),
        f"exact margin over the push g_A {a_exact:.0f} N, g_E {e_exact:.0f} N against the "
        f"{PEAK_N:g} N peak; closed loop saturated on {a_sat:.1f} % (g_A) and {e_sat:.1f} % "
        "(g_E) of the steps", key="demo_push")
    return table, verdict


def _verdict(rows: list[tuple], failed: list[str]) -> Verdict:
    """Per direction: g_F needs less static torque than g_E along its direction, and exceeds
    the limits opposite."""
    peak = {(r[0], r[1], r[2]): r[3] for r in rows}
    directions = list(dict.fromkeys(r[0] for r in rows))
    lower = [d for d in directions if peak[d, "planned", "gF"] < peak[d, "planned", "gE"]]
    worse = [d for d in directions if peak[d, "opposite", "gF"] > peak[d, "opposite", "gE"]]
    exceeds = [d for d in directions if peak[d, "opposite", "gF"] > 1.0]
    both = [d for d in lower if d in worse]
    detail = "; ".join(f"{d}: planned gF {peak[d, 'planned', 'gF']:.2f} vs gE "
                       f"{peak[d, 'planned', 'gE']:.2f}, opposite gF "
                       f"{peak[d, 'opposite', 'gF']:.2f} vs gE {peak[d, 'opposite', 'gE']:.2f}"
                       for d in directions)
    return Verdict(CLAIMS["gf_direction"],
                   outcome_of(len(both) == len(directions), bool(lower or worse)),
                   f"static peak |τ|/τ_lim — {detail}; g_F below g_E along its direction in "
                   f"{len(lower)}/{len(directions)} directions, above g_E opposite in "
                   f"{len(worse)}/{len(directions)}, over the limits opposite in "
                   f"{len(exceeds)}/{len(directions)}"
                   + (f"; {len(failed)} more directions left out (g_F did not converge)"
                      if failed else ""), key="gf_direction")


def _fig9(ctx: Context) -> str:
    from rfp_sim.reproduce.figures import save, subplots

    fig, axes = subplots(1, 1, width_in=5.0)
    t = np.linspace(0.0, 1.0, 401)
    ax = axes[0, 0]
    ax.plot(t, PEAK_N * np.exp(-((t - CENTER_S) ** 2) / WIDTH_S2))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|f| [N]")
    ax.set_title("Test force f(t) = 350 exp(−(t − 0.5)²/0.02) N")
    ax.grid(alpha=0.3)
    return save(fig, ctx.out_dir, "fig9_impulse_profile.png")


def _fig10(ctx: Context, cone: ConeDirection, runs: dict, index: int) -> str:
    from rfp_sim.reproduce.figures import save, subplots

    fig, axes = subplots(len(SENSES), len(OBJECTIVES), sharex=True, sharey=True)
    for i, (sense, _) in enumerate(SENSES):
        for j, name in enumerate(OBJECTIVES):
            ax, run = axes[i, j], runs[sense, name]
            colors = [f"C{k}" for k in range(run["static_ratio"].shape[1])]
            for k, color in enumerate(colors):
                ax.plot(run["t_nodes_s"], run["static_ratio"][:, k], "o-", color=color, ms=3,
                        lw=1.2, label=f"joint {k + 1}")
                ax.plot(run["t_nodes_s"], run["nominal_ratio"][:, k], ":", color=color, lw=1)
                ax.plot(run["t_sim_s"], run["cmd_ratio"][:, k], "-", color=color, lw=0.5,
                        alpha=0.6)
            for y in (-1.0, 1.0):
                ax.axhline(y, color="red", lw=1.2)
            ax.set_ylim(-Y_LIMIT, Y_LIMIT)  # a diverged run's commands leave the plot
            ax.set_title(f"{name}, push {sense}", fontsize=9)
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    for ax in axes[:, 0]:
        ax.set_ylabel("τ / τ_lim")
    axes[0, -1].legend(fontsize=6, ncol=2)
    fig.suptitle(f"g_F planned for a push {cone.label}", fontsize=10)
    return save(fig, ctx.out_dir, f"fig10_torques_{index}.png")
