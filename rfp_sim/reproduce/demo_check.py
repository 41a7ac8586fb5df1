r"""Section — ``rfp-sim demo``'s claim, tested on the push its rule picks.

The demo pushes our pipeline's g_A and g_E plans (the tracked plans, no payload) with the
paper's impulse along the direction :func:`rfp_sim.plan.demo_push.demo_push` picks from those
very plans — the largest gap between their static directional margins at the push's peak,
a rule that uses neither the peak magnitude nor a simulation. The claim is that g_A cannot
resist that push and g_E can; it is tested at the N of this report on two findings:

* **prediction** — the exact margin over the push,
  :math:`\min_t s^*(t)/p(t)` over the times where the unit-peak profile p(t) > 0.02 (s* the
  exact directional margin along the push of the motion at t, the smaller side at a node,
  the final rest after the plan's end), is below the 350 N peak for g_A and at or above it
  for g_E;
* **closed loop** — tracked in MuJoCo by the scenarios' default controller with torque
  saturation, g_A saturates on some step and g_E on none.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.profiles import Impulse
from rfp_sim.model.robot import cached_robot
from rfp_sim.plan.demo_push import demo_push, static_directional_margins
from rfp_sim.plan.static_torques import static_torques
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.impulse import CENTER_S, PEAK_N, WIDTH_S2
from rfp_sim.reproduce.plans import report_plan, settings
from rfp_sim.reproduce.rules import pair_rule
from rfp_sim.reproduce.section import Context, SectionResult, Table, Verdict
from rfp_sim.sim import SimConfig, simulate, summarize

#: The profile's share of its peak below which a time is outside the push.
WINDOW_SHARE = 0.02
#: Times the margin over the push is evaluated at.
WINDOW_POINTS = 121


class DemoPushRun(NamedTuple):
    """One plan under the demo's impulse: its margin over the push and what the loop did."""

    margin_over_push_n: float  # [N] min over the push of s*(t)/p(t), exact set
    static_peak: float  # eq. 2 peak |τ|/τ_lim at the nodes
    closed_loop_peak: float  # peak |τ_cmd|/τ_lim in the closed loop
    saturated_pct: float  # % of the steps run with a saturated joint
    ended: str  # how the run ended (RunSummary.ending)


def margin_over_push(robot: Any, traj: Any, u: np.ndarray, center_s: float = CENTER_S,
                     width_s2: float = WIDTH_S2) -> float:
    """min_t s*(t)/p(t) [N] over the push window (module docstring)."""
    half = float(np.sqrt(-width_s2 * np.log(WINDOW_SHARE)))
    t = np.linspace(center_s - half, center_s + half, WINDOW_POINTS)
    t = np.unique(np.append(t[t >= 0.0], center_s))
    profile = np.exp(-((t - center_s) ** 2) / width_s2)
    best = np.inf
    for tk, pk in zip(t, profile, strict=True):
        if pk >= WINDOW_SHARE:
            s = float(static_directional_margins(robot, traj, float(tk), u[None])[0])
            best = min(best, s / pk)
    return best


def demo_push_run(robot: Any, traj: Any, controller: Any, u: np.ndarray) -> DemoPushRun:
    """The paper's impulse along ``u`` on one plan (no payload)."""

    push = Impulse(u, PEAK_N, CENTER_S, WIDTH_S2)
    log = simulate(robot, traj, controller, push, SimConfig(compute_margins=False))
    summary = summarize(log, robot.limits)
    return DemoPushRun(margin_over_push(robot, traj, u),
                       float(static_torques(traj, robot, push).peak_ratio.max()),
                       max(summary.peak_tau_cmd_ratio or [np.nan]), summary.saturated_pct,
                       summary.ending())


def separates(a: DemoPushRun, e: DemoPushRun) -> tuple[bool, bool]:
    """(prediction, closed loop): does each say g_A cannot resist the push and g_E can."""
    return (a.margin_over_push_n < PEAK_N <= e.margin_over_push_n,
            a.saturated_pct > 0.0 and e.saturated_pct == 0.0)


def demo_rows(ctx: Context, robot_name: str, intervals: int) -> tuple[np.ndarray, list[tuple]]:
    """The rule's direction and the rows (plan, run) of g_A and g_E on one robot."""

    robot = cached_robot(robot_name, 0.0)
    plans = {o: report_plan(robot, o, intervals, use_cache=ctx.use_cache) for o in ("gA", "gE")}
    push = demo_push(robot, plans["gA"], plans["gE"], peak_time_s=CENTER_S)
    controller = default_controller(robot)
    rows = []
    for name, traj in plans.items():
        ctx.progress(f"demo push on {name} ({robot_name})")
        rows.append((name, demo_push_run(robot, traj, controller, push.direction_world)))
    return push.direction_world, rows


def section(ctx: Context) -> SectionResult:
    cfg = settings(ctx.quick)
    u, rows = demo_rows(ctx, ctx.robot, cfg.intervals)
    (_, a), (_, e) = rows
    predicted, closed = separates(a, e)
    table = Table("demo_push", f"rfp-sim demo's push: {PEAK_N:g} N impulse along "
                  f"{tuple(round(float(x), 3) for x in u)} (rfp_sim.plan.demo_push)",
                  ("plan", "exact margin over the push [N]", "static peak",
                   "closed-loop peak τ_cmd", "% steps saturated", "run"),
                  tuple((name, *run) for name, run in rows),
                  ("{}", "{:.1f}", "{:.3f}", "{:.3f}", "{:.1f}", "{}"),
                  note="Our pipeline's plans, interior point, no payload. The push is "
                       "admissible (predicted) when the margin over the push is at least the "
                       f"{PEAK_N:g} N peak. % steps saturated counts the steps the run made "
                       "(a run thrown off its path stops early).")
    verdict = Verdict(
        CLAIMS["demo_push"], pair_rule(predicted, closed),
        f"push along ({', '.join(f'{x:.3f}' for x in u)}) by the rule; exact margin over the "
        f"push g_A {a.margin_over_push_n:.0f} N, g_E {e.margin_over_push_n:.0f} N against "
        f"the {PEAK_N:g} N peak ({'separates' if predicted else 'does not separate'}); closed "
        f"loop saturated on {a.saturated_pct:.1f} % (g_A) and {e.saturated_pct:.1f} % (g_E) "
        f"of the steps ({'separates' if closed else 'does not separate'})",
        key="demo_push", pipeline="ours",
        here=f"margins {a.margin_over_push_n:.0f} / {e.margin_over_push_n:.0f} N; saturated "
             f"{a.saturated_pct:.1f} / {e.saturated_pct:.1f} %")
    text = (f"N = {cfg.intervals}. The rule (docstring of `rfp_sim.plan.demo_push`): the unit "
            "force direction with the largest gap between g_E's and g_A's exact directional "
            f"margins at t = {CENTER_S:g} s; it is applied to this run's plans, and the claim "
            "is tested on its direction (module docstring of `rfp_sim.reproduce.demo_check`).")
    return SectionResult(key="demo", title="rfp-sim demo's push (beyond the paper)", text=text,
                         tables=(table,), data={"direction_world": u.tolist()},
                         verdicts=(verdict,))
