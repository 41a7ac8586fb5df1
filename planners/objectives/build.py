r"""The objectives g_A … g_F of the paper (eqs. 14–19), as minimised CasADi costs.

Each builder adds what it needs to the :class:`~rfp_sim.planners.transcription.Transcription` (extra
variables, epigraph rows) and returns an :class:`ObjectiveTerm`: the ``cost`` that the solver
*minimises* and the paper's ``value`` (a maximised quantity is reported with its own sign).
Node torques :math:`\bar\tau_k` are τ_k for k < M and the holding torque g(q_M) at k = M
(:mod:`rfp_sim.plan.margins`).

.. math::

    g_A &= \min \textstyle\sum_{k=1}^{M-1} \tau_k^\top \tau_k \\
    g_B &= \max \textstyle\sum_{k=1}^{M} (\tau_{lim} - \bar\tau_k)^\top (\tau_{lim} - \bar\tau_k)
        \quad \text{(eq. 15 as written)} \\
    g_{B,sym} &= \max \textstyle\sum_k \sum_i
        \frac{(\tau_{max,i} - \bar\tau_{k,i})(\bar\tau_{k,i} - \tau_{min,i})}{\rho_i^2},
        \quad \rho_i = \tfrac12 (\tau_{max,i} - \tau_{min,i}) \\
    g_C &= \max \textstyle\sum_{k=1}^{M} \sqrt{\det(J_k W^2 J_k^\top)},
        \quad W = \mathrm{diag}(1/\tau_{lim})

**On eq. (15).** With symmetric limits :math:`\tau_{min} = -\tau_{lim}` each term
:math:`(\tau_{lim,i} - \tau_i)^2` is a convex parabola whose *maximum* over the box sits at
:math:`\tau_i = -\tau_{lim,i}` (value :math:`4\tau_{lim,i}^2`) and whose minimum, zero, at
:math:`+\tau_{lim,i}`. Maximising it therefore drives torques toward their *negative* limits —
the opposite of "avoid saturation" — and it is only kept bounded by the torque bounds. g_B
implements it faithfully; ``gB_sym`` is the corrected variant: the product of the distances to
both limits, normalised per joint, is 1 at the box centre and 0 at either limit, symmetric
in the sign of τ and concave (for symmetric limits it equals
:math:`\sum (1 - (\tau_i/\tau_{lim,i})^2)`, a torque minimisation normalised by the limits).

g_C uses Chiacchio's scaled manipulability in its m×m form (the paper's n×n
:math:`\det(J'_e J'^\top_e)` is singular for n > m); τ_lim = max(|τ_min|, |τ_max|).
g_D/g_E are in :mod:`rfp_sim.planners.objectives.ball`, g_F in :mod:`rfp_sim.planners.objectives.volume`.
"""

from __future__ import annotations

import casadi as cs
import numpy as np

from rfp_sim.planners.objectives.ball import g_d, g_e
from rfp_sim.planners.objectives.term import ObjectiveTerm
from rfp_sim.planners.objectives.volume import g_f
from rfp_sim.planners.transcription import TrajectoryVariables, Transcription, torque_limits


def _max(value: cs.SX) -> ObjectiveTerm:
    return ObjectiveTerm(cost=-value, value=value, sense="max")


def g_a(nlp: Transcription, var: TrajectoryVariables) -> ObjectiveTerm:
    """Σ τ_kᵀ τ_k over the M−1 torques [N² m²] (eq. 14)."""
    total = cs.sumsqr(var.tau)
    return ObjectiveTerm(cost=total, value=total, sense="min")


def g_b(nlp: Transcription, var: TrajectoryVariables) -> ObjectiveTerm:
    """Eq. (15) as written, τ_lim = τ_max [N² m²] (see the module docstring)."""
    _, tau_max = torque_limits(nlp.problem, nlp.robot)
    return _max(cs.sumsqr(var.node_tau - tau_max[:, None]))


def g_b_sym(nlp: Transcription, var: TrajectoryVariables) -> ObjectiveTerm:
    """Σ_k Σ_i (τ_max − τ̄)(τ̄ − τ_min)/ρ² [-]: the corrected, symmetric eq. (15)."""
    tau_min, tau_max = torque_limits(nlp.problem, nlp.robot)
    rho2 = (0.5 * (tau_max - tau_min))[:, None] ** 2
    residual = (tau_max[:, None] - var.node_tau) * (var.node_tau - tau_min[:, None]) / rho2
    return _max(cs.sum1(cs.sum2(residual)))


def g_c(nlp: Transcription, var: TrajectoryVariables) -> ObjectiveTerm:
    """Σ_k √det(J_k W² J_kᵀ) [N⁻ᵐ] (eq. 16, Chiacchio's scaled manipulability, m×m)."""
    tau_min, tau_max = torque_limits(nlp.problem, nlp.robot)
    w2 = 1.0 / np.maximum(np.abs(tau_min), np.abs(tau_max)) ** 2  # diag(W²) (n,)
    W2 = cs.diag(cs.DM(w2))
    terms = [cs.sqrt(cs.det(cs.mtimes([J, W2, J.T]))) for J in var.jacobians]
    return _max(sum(terms, cs.SX(0)))


def build_objective(nlp: Transcription, var: TrajectoryVariables) -> ObjectiveTerm:
    """The term for ``nlp.problem.objective`` (fast, exact-derivative formulations)."""
    builders = {"gA": g_a, "gB": g_b, "gB_sym": g_b_sym, "gC": g_c, "gD": g_d, "gE": g_e,
                "gF": g_f}
    return builders[nlp.problem.objective](nlp, var)
