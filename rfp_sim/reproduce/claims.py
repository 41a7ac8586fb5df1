"""The paper's claims the report checks, one verdict line each (issue list, §7 and §8), and
the push of ``rfp-sim demo`` the report checks (plain constants: the command line reads them
without importing the report).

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
                    "and more under the opposite one, where it exceeds the limits in the "
                    "paper (§7.3, Fig. 10)",
    "ip_faster": "interior point converges faster than active set (§7.1, Table 1)",
    "polytope_slower": "the polytope objectives g_D–g_F are orders of magnitude slower than "
                       "g_A–g_C (§7.4, §8, Tables 1 and 3)",
    "exact_margin": "the residual polytope gives the margin before saturation (beyond the "
                    "paper: bisected onset in the closed loop)",
}

#: The force direction of ``rfp-sim demo``'s impulse (a push from behind and below: the force
#: points forward, up and a little to the left). The report's impulse section checks that g_A
#: cannot resist the paper's 350 N impulse along it and g_E can: their exact directional
#: margins over the push lie on either side of 350 N, and the closed loop saturates g_A (and
#: throws its EE off the path) without diverging, so the demo's runs both finish. Directions
#: with a wider gap make g_A diverge; a side push separates nothing (the verdicts section).
DEMO_PUSH_VECTOR = (3.0, 1.0, 3.0)
