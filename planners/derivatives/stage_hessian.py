r"""The constraints' Hessian :math:`\nabla^2_{xx} (\lambda^\top g)`, assembled call by call.

For the rows :math:`g_R(x) = W \operatorname{vec} f(z(x)) + c(x)`, :math:`z(x) = T x + z_0`,
of :mod:`rfp_sim.planners.derivatives.call_groups` the Hessian contribution is

.. math::

    \nabla^2_{xx} (\lambda_R^\top g_R) = T^\top \, \nabla^2_{zz} \big( (W^\top \lambda_R)^\top
    \operatorname{vec} f \big)(z) \; T

where the inner Hessian is differentiated once per node function (not once per node), and
the rest of the rows are differentiated as usual. The result is the same exact Hessian that
CasADi would generate from the whole graph, with fewer operations to build and to evaluate
(its colouring of the whole graph repeats the node function's work in every direction).
"""

from __future__ import annotations

import casadi as cs

from rfp_sim.planners.derivatives.call_groups import (
    Call,
    CallGroups,
    call_multipliers,
    group_calls,
    stacked_inputs,
)
from rfp_sim.planners.transcription import Transcription


def _node_hessian(fn: cs.Function) -> cs.Function:
    """(z, μ) → ∇²_zz (μᵀ vec fn(z)), z the stacked vec'd inputs of ``fn``."""
    _, z, out = stacked_inputs(fn)
    mu = cs.SX.sym("mu", out.shape[0])
    return cs.Function(f"hess_{fn.name()}", [z, mu], [cs.hessian(cs.dot(mu, out), z)[0]])


def constraint_hessian(nlp: Transcription, calls: CallGroups | None = None) -> cs.Function:
    """``hess_g`` (x, lam_g) → ∇²_xx (λᵀ g(x)) (nx, nx), full symmetric; ``calls`` are
    :func:`~rfp_sim.planners.derivatives.call_groups.group_calls` of ``nlp`` (found here if not given).

    The calls of one node function are evaluated together (``map``); the result is an MX
    function of SX pieces.
    """
    x_sx, g = nlp.x, nlp.g
    nx, ng = x_sx.shape[0], g.shape[0]
    lam_sx = cs.SX.sym("lam_g", ng)
    x, lam = cs.MX.sym("x", nx), cs.MX.sym("lam_g", ng)
    calls = group_calls(nlp) if calls is None else calls
    hessian = cs.MX(nx, nx)
    for group in calls.groups:
        hessian = hessian + _group_hessian(group, x_sx, lam_sx, x, lam)
    if calls.rest:
        rest_fn = cs.Function("hess_rest", [x_sx, lam_sx], [
            cs.hessian(cs.dot(lam_sx[calls.rest], g[calls.rest]), x_sx)[0]])
        hessian = hessian + rest_fn(x, lam)
    return cs.Function("hess_g", [x, lam], [hessian], ["x", "lam_g"], ["hess_g"])


def _group_hessian(group: tuple[Call, ...], x_sx: cs.SX, lam_sx: cs.SX, x: cs.MX,
                   lam: cs.MX) -> cs.MX:
    """Σ_c T_cᵀ ∇²_zz(μ_cᵀ f)(z_c) T_c over the calls of one node function f."""
    fn = group[0].rows.fn
    args = cs.Function("stage_args", [x_sx, lam_sx],
                       [cs.horzcat(*[c.z for c in group]),
                        cs.horzcat(*call_multipliers(group, lam_sx))])
    Z, MU = args(x, lam)  # (nz, m), (outputs, m)
    nz = Z.shape[0]
    inner = _node_hessian(fn).map(len(group))(Z, MU)  # (nz, nz·m)
    T_all = cs.vertcat(*[c.T for c in group])  # (nz·m, nx), constant
    blocks = cs.diagcat(*cs.horzsplit(inner, nz))
    return cs.mtimes(T_all.T, cs.mtimes(blocks, T_all))
