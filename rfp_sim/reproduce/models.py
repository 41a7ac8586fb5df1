r"""Section — how much the robustness verdicts depend on the robot model.

Our LWR4+ link inertials are an estimate (KUKA publishes none per link), so the two margin
claims of §7.2 are re-checked on the bundled arms (``kuka_lwr4`` and ``kuka_iiwa14``, plus the
report's own robot if it is another): per arm, payload and polytope method, which objective
has the largest area under its margin curve (:func:`rfp_sim.margins.plan_margins`, the
time-mean times T), and the g_E − g_D improvement over the nodes (mean ± std [N]) as in
§7.2.2. The quick run checks the arms without payload on g_A, g_D and g_E only.
"""

from __future__ import annotations

import numpy as np

from rfp_sim.margins import plan_margins
from rfp_sim.reproduce.plans import PAYLOAD_KG, load_robot, report_plan, settings
from rfp_sim.reproduce.section import Context, SectionResult, Table, Verdict, outcome_of

ROBOTS = ("kuka_lwr4", "kuka_iiwa14")
METHODS = ("exact", "pinv")
QUICK_OBJECTIVES = ("gA", "gD", "gE")


def section(ctx: Context) -> SectionResult:
    cfg = settings(ctx.quick)
    robots = tuple(dict.fromkeys((ctx.robot, *ROBOTS)))
    objectives = QUICK_OBJECTIVES if ctx.quick else tuple(o for o in cfg.objectives
                                                          if o != "gF")
    payloads = (0.0,) if ctx.quick else (0.0, PAYLOAD_KG)
    rows = []
    for name in robots:
        for payload in payloads:
            robot = load_robot(name, payload)
            nodes: dict[tuple[str, str], np.ndarray] = {}
            auc: dict[tuple[str, str], float] = {}
            for objective in objectives:
                ctx.progress(f"{name} {objective} {payload:g} kg")
                traj = report_plan(robot, objective, cfg.intervals, use_cache=ctx.use_cache)
                for method in METHODS:
                    m = plan_margins(traj, robot, method)
                    nodes[objective, method] = m.margin_n
                    auc[objective, method] = m.area_n_s
            for method in METHODS:
                of_method = {o: auc[o, method] for o in objectives}
                best = max(of_method, key=of_method.__getitem__)
                d = nodes["gE", method] - nodes["gD", method]
                rows.append((name, payload, method, best, auc[best, method],
                             auc["gE", method], float(np.mean(d)), float(np.std(d))))
    table = Table("model_dependence", "The §7.2 margin claims per robot model",
                  ("robot", "payload [kg]", "method", "largest AUC", "its AUC [N s]",
                   "gE AUC [N s]", "gE − gD mean [N]", "gE − gD std [N]"), tuple(rows),
                  ("{}", "{:g}", "{}", "{}", "{:.1f}", "{:.1f}", "{:.2f}", "{:.2f}"),
                  note="The paper's improvement: 53.2 ± 6.52 N (no payload), 40.55 ± 21.37 N "
                       "(2 kg), Ferrolho et al. 2021, §7.2.2.")
    verdicts = tuple(_verdict(name, [r for r in rows if r[0] == name]) for name in robots)
    text = (f"Objectives {', '.join(objectives)} on N = {cfg.intervals} intervals, payloads "
            f"{', '.join(f'{p:g} kg' for p in payloads)}, robots {', '.join(robots)}.")
    return SectionResult(key="model_dependence", title="Dependence on the robot model",
                         text=text, tables=(table,), verdicts=verdicts)


def _verdict(robot: str, rows: list[tuple]) -> Verdict:
    wins = sum(r[3] == "gE" for r in rows)
    ahead = sum(r[6] > 0 for r in rows)
    return Verdict(
        f"on {robot}: g_E most robust and ahead of g_D", outcome_of(
            wins == len(rows) and ahead == len(rows), wins > 0 or ahead > 0),
        f"g_E has the largest AUC in {wins} of {len(rows)} (payload, method) cases and beats "
        f"g_D at the nodes on average in {ahead}; improvement "
        + "; ".join(f"{r[1]:g} kg {r[2]} {r[6]:.1f} ± {r[7]:.1f} N" for r in rows))
