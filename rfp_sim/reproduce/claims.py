"""The claims the report tests: the paper's own words, where it says them, and the rule that
decides each, written here before any number is computed.

Every testable claim of the paper's §7–8 is a :class:`Claim` (footnote 5 and the table
conclusions included), plus the report's own findings (the margin validation, the demo's push,
the model dependence). A section that decides a claim returns a
:class:`~rfp_sim.reproduce.section.Verdict` whose ``key`` is the claim's key and whose
``pipeline`` names the pipeline it was tested on (:mod:`.pipelines`); the outcome comes from
the rule function named in :attr:`Claim.rule` (:mod:`.rules`). The verdicts section reports
every claim no section decided as "not run", with the reason.

``CLAIMS`` (key → the one-line claim) and ``DEMO_PUSH_VECTOR`` are plain constants that
lighter modules read without importing the report.
"""

from __future__ import annotations

from typing import NamedTuple


class Claim(NamedTuple):
    """One claim: ``quote`` is the paper's wording (or, for the report's own findings, ours),
    ``rule`` the one-sentence verdict rule, ``where`` the paper's section, table or figure."""

    short: str  # the claim in a few words (the summary table's first column)
    where: str
    quote: str
    rule: str
    brief: str = ""  # the rule in a few words (the summary table's "why" column)


_COUNT = ("holds in at least ⌈0.8 n⌉ of the n {cases}, fails in at most ⌊0.2 n⌋, partly "
          "otherwise")
#: A claim the paper states for every case it shows.
_EVERY = "holds in every one of the {cases}, fails in at most half, partly otherwise"

#: key -> claim, in the order of the paper; the report's own findings last.
CLAIM_SPECS: dict[str, Claim] = {
    "ip_fewer_iterations": Claim(
        "interior point needs fewer iterations than active set", "§7.1, Fig. 6",
        "In Figure 6, we can see that the interior-point method required very few iterations "
        "to converge when compared with the active-set method.",
        "Per (objective, payload) pair where both solvers converged: interior point took "
        "fewer iterations; " + _COUNT.format(cases="pairs") + "."),
    "ip_faster": Claim(
        "interior point converges faster than active set", "§7.1, Table 1",
        "As shown in Table 1, the total amount of time taken to find a locally optimal "
        "solution by the interior-point method was significantly less than the active-set "
        "method.",
        "Per (objective, payload) pair where interior point converged: its slowest CPU time "
        "is below active set's fastest (or active set did not converge); "
        + _COUNT.format(cases="pairs") + "."),
    "sqp_more_evaluations": Claim(
        "active set needs more evaluations (Table 2)", "§7.1, Table 2",
        "In Table 2, we can see that the active-set method required significant more function "
        "and gradient evaluations than the interior-point method for the majority of the "
        "objective functions",
        "Per (objective, payload) pair where both ran: active set made more objective "
        "evaluations AND more gradient evaluations; holds in more than half the pairs, fails "
        "in ≤ a quarter, partly otherwise."),
    "payload_handled": Claim(
        "every objective converges with the payload", "§7.1, Fig. 6 caption",
        "We can see that all metrics were able to handle the payload.",
        "Per (objective, solver) with the 2 kg payload: the solve converged; holds if all "
        "did, fails if at most half did, partly otherwise."),
    "sqp_back_and_forth": Claim(
        "active set's infeasibility goes back and forth", "§7.1, Fig. 6 caption",
        "We can also see the back-and-forth progression of feasibility error for the SQP "
        "method due to excessive pivoting.",
        "Per (objective, payload) pair where both ran: active set's infeasibility rose by "
        "more than a factor 2 from one iterate to the next more often than interior point's; "
        + _COUNT.format(cases="pairs") + "."),
    "ge_most_robust": Claim(
        "g_E is the most robust objective (area under the curve)", "§7.2.1, Fig. 7, fn. 5",
        "The trajectory computed with the residual force polytope resulted in greater "
        "robustness than any other objective function considered. [...] we are interested in "
        "the robustness overall during the trajectory (area under the curve) and, for that, "
        "the objective function g_E [...] performed best.",
        "Per (payload, solver) case: g_E has the largest area under the margin curve among "
        "g_A–g_E, margins by the pipeline's polytope; " + _COUNT.format(cases="cases")
        + "."),
    "gc_best_first_node": Claim(
        "g_C has the most robust first node with the payload (fn. 5)", "§7.2.1, footnote 5",
        "The trajectory computed with g_C for the scenario with the payload and using the "
        "interior-point method resulted in an initial configuration with greater robustness "
        "than the other objective functions.",
        "With 2 kg and interior point: g_C's margin at the first node is the largest among "
        "g_A–g_E (holds), or not (fails)."),
    "ge_beats_gd": Claim(
        "g_E improves on g_D", "§7.2.2, Fig. 8",
        "We can see that the objective using the residual force polytope provided a "
        "significant improvement over the traditional force polytope",
        "Per payload: the node mean of r(g_E) − r(g_D) is positive for the pipeline's plans "
        "and for every perturbed initial guess; holds at both payloads, fails if at neither, "
        "partly otherwise."),
    "ge_gd_size": Claim(
        "the improvement is 53.2 ± 6.52 N (0 kg) and 40.55 ± 21.37 N (2 kg)", "§7.2.2",
        "more specifically, for the 1-second long trajectories we computed, an improvement of "
        "53.2 ± 6.52 N without payload, and 40.55 ± 21.37 N with the 2 kg payload.",
        "Per payload: the node mean of r(g_E) − r(g_D) here lies within the paper's mean ± "
        "its ±; holds at both payloads, fails at neither, partly otherwise."),
    "gf_less_torque": Claim(
        "g_F needs less torque than g_E along its direction, more opposite", "§7.3, Fig. 10, §8",
        "On the top right, the trajectory resisted the impulse with less torque than g_E "
        "(this impulse was applied in the same direction as the estimation during "
        "optimization). [...] specialized trajectories are less robust if the direction "
        "taken into account during optimization does not match the actual disturbance",
        "Per planned direction: g_F's peak static |τ|/τ_lim is below g_E's under the push "
        "along it AND above g_E's under the opposite push; "
        + _COUNT.format(cases="directions") + "."),
    "gf_opposite_exceeds": Claim(
        "g_F exceeds the limits under the opposite push", "§7.3, Fig. 10",
        "On the bottom right, when we applied the impulse in the opposite direction to what "
        "the specialized trajectory expected, the torques required exceeded the actuation "
        "limits of the robot.",
        "Per planned direction: g_F's peak static |τ|/τ_lim under the opposite push exceeds "
        "1; " + _EVERY.format(cases="directions") + "."),
    "ge_within_limits": Claim(
        "g_E stays within the limits under the impulse", "§7.3, Fig. 10",
        "On the left, we can see that the limits were not exceeded.",
        "Per (direction, sense) push: g_E's peak static |τ|/τ_lim is at most 1; "
        + _EVERY.format(cases="pushes") + "."),
    "ge_for_unknown": Claim(
        "g_E, not g_F, for unexpected directions", "§8",
        "if a disturbance originating from a completely unexpected direction is not out of "
        "question, the objective considering any given direction (g_E) should be preferred "
        "over the optimization of a specific direction (g_F).",
        "Per planned direction of g_F (no payload): g_E's area under the margin curve (any "
        "direction) exceeds g_F's; " + _COUNT.format(cases="directions") + "."),
    "polytope_objectives_cost": Claim(
        "polytope objectives are much slower to evaluate (Table 3)", "§7.4, Table 3",
        "It is clear that the objectives defined as functions of polytopes take significantly "
        "longer to evaluate than the other objective functions tested.",
        "The fastest of g_D–g_F against the slowest of g_A–g_C, median evaluation time: holds "
        "if ≥ 10× and their ranges do not overlap, fails below 2× or if they overlap, partly "
        "otherwise."),
    "operations_explain_cost": Claim(
        "the polytope operations are why g_D–g_F are slow (Table 4)", "§7.4, Table 4",
        "These methods are considerably expensive and are the reason why objectives g_D – g_F "
        "take so much time to evaluate.",
        "Per polytope objective: the Table 4 operations one evaluation performs, timed at the "
        "nodes of the plan its evaluation is timed at (median CPU time per node × nodes), make "
        "up ≥ 50 % of its median CPU evaluation time by the paper's route (holds for all "
        "three), < 20 % (fails for all three), partly otherwise."),
    "polytope_slower": Claim(
        "polytope objectives take ≥ 3 orders of magnitude longer to converge", "§8, Table 1",
        "all the objectives defined as functions of polytopes took at least 3 "
        "orders-of-magnitude longer to converge than the simpler objective functions g_A – "
        "g_C.",
        "Per payload, interior point: the fastest of g_D–g_F over the slowest of g_A–g_C "
        "(median CPU time) is ≥ 1000×; holds at both payloads, fails at neither, partly "
        "otherwise."),
    "residual_no_slower": Claim(
        "g_E and g_F converge about as fast as g_D", "§8, Table 1",
        "the objectives g_E and g_F utilizing the residual force polytope did not incur "
        "significant convergence time differences compared to objective g_D using the "
        "traditional force polytope.",
        "Per (objective ∈ {g_E, g_F}, payload), interior point: its median CPU time is within "
        "a factor 3 of g_D's (the paper's own ratios span 0.34–2.55); "
        + _COUNT.format(cases="cases (n = 4)") + ". A ratio that rests on a solve timed once (the "
        "finite-difference baseline) counts as measured and is named so, beside the largest "
        "spread of this run's repeated solves."),
    "generalizes": Claim(
        "the relative differences generalise to another arm", "§8.1",
        "While the absolute values shown in our results will vary across different "
        "manipulators, we speculate that the relative differences observed should generalize "
        "to manipulators of different sizes and with more or less joints.",
        "On kuka_iiwa14 (our pipeline, exact margins): per payload g_E has the largest area "
        "under the curve and beats g_D on average; " + _COUNT.format(cases="findings")
        + "."),
    # the report's own findings
    "exact_margin": Claim(
        "the residual polytope gives the margin before saturation", "beyond the paper",
        "the new representation we propose allows determining the exact margins remaining "
        "before torque saturation occurs (§2)",
        "Quasi-static regime: the exact set's largest error against the bisected onset in "
        "the closed loop is ≤ 2 % (holds), ≤ 10 % (partly), more (fails)."),
    "prediction_flags": Claim(
        "every optimistic prediction carries a flag", "beyond the paper",
        "a prediction that promises more than the closed loop resists is flagged, with the "
        "reason (a joint at its range limit, a large deflection, the deflected plant's torque, "
        "the zonotope promising more than the exact set)",
        "Over every method, plan, controller and push of the validation: every prediction more "
        "than 2 % above the bisected onset carries a flag; holds if none is unflagged, fails "
        "otherwise."),
    "demo_push": Claim(
        "the demo's push: g_A cannot resist it, g_E can", "beyond the paper",
        "rfp-sim demo pushes g_A and g_E with the paper's impulse along the direction of "
        "rfp_sim.plan.demo_push: g_A cannot resist it, g_E can.",
        "Two findings: the exact margins over the push put g_A below the 350 N peak and g_E "
        "at or above it; the closed loop saturates g_A on some step and g_E on none; holds "
        "if both, fails if neither, partly if one."),
    "lateral_push": Claim(
        "a 350 N push from the side is admissible", "beyond the paper",
        "the paper's 350 N impulse from the left (90°) stays within joint 1's limit at every "
        "node of every plan on our whiteboard",
        "Per node of every plan: the push alone needs |J_1ᵀ f| within joint 1's limit; holds "
        "at every node, fails at none, partly otherwise."),
    "inertials": Claim(
        "the findings do not depend on the LWR4+ inertials", "beyond the paper",
        "the report's findings are the same with our estimated LWR4+ link inertials and with "
        "the CAD inertials of the ISIR description",
        "Per finding of the per-arm verdict the outcome is the same on both inertial sets, "
        "and every g_E − g_D mean moves by < 10 % of the larger; holds if both, fails if a "
        "finding flips, partly if only the numbers move."),
}

#: key -> the rule in a few words.
_BRIEF = {
    "ip_fewer_iterations": "IP fewer iterations per pair; holds ≥ 80 %, fails ≤ 20 %",
    "ip_faster": "IP's slowest < SQP's fastest per pair; ≥ 80 % / ≤ 20 %",
    "sqp_more_evaluations": "SQP more f and ∇f evals; holds > ½, fails ≤ ¼ of pairs",
    "payload_handled": "every 2 kg solve converges; fails if ≤ ½",
    "sqp_back_and_forth": "SQP infeasibility rises > 2× more often; ≥ 80 % / ≤ 20 %",
    "ge_most_robust": "g_E largest AUC per payload; ≥ 80 % / ≤ 20 %",
    "gc_best_first_node": "g_C largest first-node margin with 2 kg",
    "ge_beats_gd": "mean > 0 for every start; both payloads / neither",
    "ge_gd_size": "|here − paper| ≤ paper's ±; both payloads / neither",
    "gf_less_torque": "both halves per direction; ≥ 80 % / ≤ 20 %",
    "gf_opposite_exceeds": "peak > 1 opposite in every direction; fails if ≤ ½",
    "ge_within_limits": "peak ≤ 1 for every push; fails if ≤ ½",
    "ge_for_unknown": "AUC g_E > g_F per direction; ≥ 80 % / ≤ 20 %",
    "polytope_objectives_cost": "ratio ≥ 10× and disjoint ranges; fails < 2× or overlap",
    "operations_explain_cost": "operations ≥ 50 % of the evaluation; fails < 20 %",
    "polytope_slower": "ratio ≥ 1000× per payload; both / neither",
    "residual_no_slower": "within 3× of g_D; ≥ 80 % / ≤ 20 % of 4",
    "generalizes": "§7.2 findings on iiwa14; ≥ 80 % / ≤ 20 %",
    "exact_margin": "max error ≤ 2 % holds, ≤ 10 % partly",
    "prediction_flags": "no prediction > 2 % optimistic without a flag",
    "demo_push": "prediction and closed loop separate; both / neither",
    "lateral_push": "within joint 1's limit at every node / at none",
    "inertials": "no finding flips and gains move < 10 %",
}
CLAIM_SPECS = {key: c._replace(brief=_BRIEF[key]) for key, c in CLAIM_SPECS.items()}
#: The per-arm verdicts of the model-dependence section (keys ``model:<robot>``).
MODEL_CLAIM = Claim(
    "the report's key findings hold on this arm", "beyond the paper",
    "on each bundled 7-DoF arm: g_E has the largest area and beats g_D at every payload "
    "(exact margins), the demo's push separates g_A and g_E, the exact set predicts the onset",
    "Each finding yes or no on the arm; " + _COUNT.format(cases="findings") + ".",
    "per finding; ≥ 80 % / ≤ 20 %")

#: key -> the claim as a verdict line prints it.
CLAIMS: dict[str, str] = {key: f"{c.short} ({c.where})" for key, c in CLAIM_SPECS.items()}

#: The force direction ``rfp-sim demo`` pushes along by default until it takes it from
#: :func:`rfp_sim.plan.demo_push.demo_push` (the report tests that rule's direction, not this
#: vector).
DEMO_PUSH_VECTOR = (3.0, 1.0, 3.0)
