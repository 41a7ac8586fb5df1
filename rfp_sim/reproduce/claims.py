"""The paper's claims the report checks, one verdict line each (issue list, §7 and §8).

A section that decides a claim returns a :class:`~rfp_sim.reproduce.section.Verdict` with
``key`` set to the claim's key here; the verdicts section lists the claims no section decided.
"""

from __future__ import annotations

#: key -> the claim as the report prints it (paper sections in brackets)
CLAIMS: dict[str, str] = {
    "ge_most_robust": "g_E is the most robust objective overall (area under the margin "
                      "curve, §7.2.1, Fig. 7)",
    "ge_beats_gd": "g_E beats g_D by 53.2 ± 6.52 N without payload and 40.55 ± 21.37 N "
                   "with 2 kg (§7.2.2, Fig. 8)",
    "gf_direction": "g_F needs less torque than g_E under a push along its planned direction "
                    "and exceeds the limits under the opposite one (§7.3, Fig. 10)",
    "ip_faster": "interior point converges faster than active set (§7.1, Table 1)",
    "polytope_slower": "the polytope objectives g_D–g_F are orders of magnitude slower than "
                       "g_A–g_C (§7.4, §8, Tables 1 and 3)",
    "exact_margin": "the residual polytope gives the margin before saturation (beyond the "
                    "paper: bisected onset in the closed loop)",
}
