r"""IPOPT's ``hess_lag``: the exact Lagrangian Hessian, with the constraints' part by calls.

.. math::

    \nabla^2_{xx} L = \lambda_f \nabla^2 f(x) + \nabla^2_{xx} (\lambda_g^\top g(x))

The constraints' part comes from :func:`rfp_sim.planners.derivatives.stage_hessian.constraint_hessian`
(each node
function differentiated once), the objective's from its own graph — SX, or MX when the
objective goes through callbacks (g_F's volumes, the paper-faithful baseline). Left to
itself, CasADi would differentiate the whole constraint graph at once, which takes longer
than the solve. Upper triangle, as IPOPT's interface expects.
"""

from __future__ import annotations

from typing import Any

import casadi as cs

from rfp_sim.planners.derivatives.call_groups import CallGroups
from rfp_sim.planners.derivatives.stage_hessian import constraint_hessian
from rfp_sim.planners.transcription import Transcription

#: A CasADi SX or MX expression (the stubs type the two apart; g_F's cost is MX).
Symbolic = Any


def objective_hessian(x: Symbolic, f: Symbolic) -> cs.Function:
    """x → ∇²f(x), in the graph's own type."""
    return cs.Function("hess_f", [x], [cs.hessian(f, x)[0]])


def lagrangian_hessian(nlp: Transcription, x: Symbolic, f: Symbolic,
                       calls: CallGroups | None = None) -> cs.Function:
    """``hess_lag`` (x, p, lam_f, lam_g) → triu ∇²L for the NLP (x, f, nlp.g); ``calls`` as
    for :func:`~rfp_sim.planners.derivatives.stage_hessian.constraint_hessian`."""
    hess_f, hess_g = objective_hessian(x, f), constraint_hessian(nlp, calls)
    x_mx, p = cs.MX.sym("x", x.shape[0]), cs.MX.sym("p", 0, 1)
    lam_f, lam_g = cs.MX.sym("lam_f"), cs.MX.sym("lam_g", nlp.g.shape[0])
    hess = lam_f * hess_f(x_mx) + hess_g(x_mx, lam_g)
    return cs.Function("hess_lag", [x_mx, p, lam_f, lam_g], [cs.triu(hess)],
                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
