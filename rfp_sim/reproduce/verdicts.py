r"""The last two sections: the finding that shapes the side pushes on our whiteboard, and the
claims no section decided.

``lateral`` computes the finding below. ``verdicts`` lists every claim of
:data:`rfp_sim.reproduce.claims.CLAIMS` that no section before it decided
(:attr:`Verdict.key`), each as "not run" with the reason: the section that decides it did not
run, was not selected (``--sections``), or gave no verdict.

**Lateral push on the whiteboard.** A force f = −350 ŷ N (a push from the left, 90°) at the EE
point p needs at joint 1 (the vertical base axis, through the origin) the torque
:math:`(J^T f)_1 = (p \times f)_z = -350\,p_x` N m, whatever the posture; gravity adds nothing
about a vertical axis, and the motion's own τ_1 adds to it or takes from it node by node. On
our whiteboard the EE stays at the board's depth p_x, so every plan's push share |(J^T f)_1| is
the same at every node. If 350 |p_x| > τ_lim,1 the paper's impulse from the side is outside
the limits at the rest nodes (τ_1 = 0 there) and wherever the motion's τ_1 does not offset the
excess, for every objective (the table reports that share and the limit).
"""

from __future__ import annotations

import numpy as np

from rfp_sim.disturbance.directions import force_direction_from_angle
from rfp_sim.model.robot import cached_robot
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.plans import model_caveat, plan_label, report_plan, settings
from rfp_sim.reproduce.section import (
    Context,
    SectionResult,
    Table,
    Verdict,
    outcome_of,
    span,
)

#: Which section decides each claim (for the "not run" lines).
DECIDED_BY = {
    **dict.fromkeys(("ip_fewer_iterations", "ip_faster", "sqp_more_evaluations",
                     "payload_handled", "sqp_back_and_forth", "polytope_slower",
                     "residual_no_slower"), "solvers"),
    **dict.fromkeys(("ge_most_robust", "gc_best_first_node"), "margins_along_motion"),
    **dict.fromkeys(("ge_beats_gd", "ge_gd_size"), "improvement"),
    **dict.fromkeys(("gf_less_torque", "gf_opposite_exceeds", "ge_within_limits",
                     "ge_for_unknown"), "impulse"),
    **dict.fromkeys(("polytope_objectives_cost", "operations_explain_cost"), "timings"),
    **dict.fromkeys(("generalizes", "inertials"), "model_dependence"),
    "exact_margin": "validation", "demo_push": "demo", "lateral_push": "lateral",
}

#: The paper's peak force (§7.3) [N] and the side of the lateral push [deg].
PEAK_N, LATERAL_DEG = 350.0, 90.0


def lateral_section(ctx: Context) -> SectionResult:
    cfg = settings(ctx.quick)
    robot = cached_robot(ctx.robot, 0.0)
    f = PEAK_N * force_direction_from_angle(LATERAL_DEG)  # (3,) [N] world
    limit = float(robot.limits.tau_max[0])
    rows = []
    for objective in cfg.objectives:
        ctx.progress(f"lateral push on {objective}")
        traj = report_plan(robot, objective, cfg.intervals, use_cache=ctx.use_cache,
                           cone=cfg.gf_direction)
        tau1 = np.array([robot.ee_jacobian(q, full=True)[:, 0] @ f for q in traj.q])  # (M,)
        rows.append((plan_label(objective, cfg.gf_direction), float(np.abs(tau1).min()),
                     float(np.abs(tau1).max()), limit, int((np.abs(tau1) > limit).sum()),
                     traj.num_nodes))
    table = Table("lateral_push_joint1", f"|J_1ᵀ f| at joint 1 under a {PEAK_N:g} N push "
                  f"from the left ({LATERAL_DEG:g}°), no payload",
                  ("plan", "min over nodes [N m]", "max over nodes [N m]", "limit [N m]",
                   "nodes over", "nodes"), tuple(rows),
                  ("{}", "{:.1f}", "{:.1f}", "{:.0f}", "{:d}", "{:d}"))
    over_all = all(r[4] == r[5] for r in rows)
    lateral = Verdict(
        CLAIMS["lateral_push"], outcome_of(not any(r[4] for r in rows), not over_all),
        f"the push alone needs {span([r[1] for r in rows] + [r[2] for r in rows], '.1f')} "
        f"N m at joint 1 against its {limit:.0f} N m limit, at {sum(r[4] for r in rows)} of "
        f"{sum(r[5] for r in rows)} nodes of {len(rows)} plans: 350 N times the board's "
        "depth, fixed by the task, not by the objective (the paper does not give its "
        "whiteboard geometry)", key="lateral_push", pipeline="ours",
        here=f"{sum(r[4] for r in rows)}/{sum(r[5] for r in rows)} nodes over")
    text = (f"Why no plan resists the paper's impulse from the side here: "
            f"{model_caveat(ctx.robot)}, and the whiteboard is ours (module docstring of "
            "`rfp_sim.reproduce.verdicts`). Our pipeline's plans.")
    return SectionResult(key="lateral", title="A push from the side on our whiteboard "
                         "(beyond the paper)", text=text, tables=(table,), verdicts=(lateral,))


def section(ctx: Context) -> SectionResult:
    """The claims no earlier section decided, as "not run" with the reason."""
    decided = {v.key for res in ctx.earlier for v in res.verdicts if v.key}
    missing = tuple(Verdict(text, "not run", _why_not(ctx, DECIDED_BY.get(key, "?")), key=key)
                    for key, text in CLAIMS.items() if key not in decided)
    text = (f"{len(CLAIMS) - len(missing)} of {len(CLAIMS)} claims decided in this run"
            + (f"; not run: {', '.join(v.key for v in missing)}." if missing else "."))
    return SectionResult(key="verdicts", title="Claims not decided", text=text,
                         data={"claims": CLAIMS, "decided": sorted(decided)},
                         verdicts=missing)


def _why_not(ctx: Context, section_key: str) -> str:
    """Why the section that decides a claim gave no verdict on it."""
    ran = {res.key: res for res in ctx.earlier}
    res = ran.get(section_key)
    if res is None:
        return f"section {section_key!r} was not selected (--sections) or is not in the report"
    if res.data.get("status") == "not run":
        return f"section {section_key} did not run: {res.data.get('reason', '')}"
    return f"section {section_key} ran but gave no verdict with this claim's key"
