r"""``jac_g`` for the NLP solvers: the constraint Jacobian assembled call by call.

For the rows :math:`g_R(x) = W \operatorname{vec} f(T x + z_0) + c(x)` of
:mod:`rfp_sim.planners.derivatives.call_groups`,

.. math::

    \frac{\partial g_R}{\partial x} = W \, \frac{\partial \operatorname{vec} f}{\partial z}(z)
    \, T + \frac{\partial c}{\partial x}

with :math:`\partial f / \partial z` built once per node function and evaluated for all its
calls together (``map``); the other rows are differentiated as usual. It is the Jacobian
CasADi would generate from the whole graph, with the same sparsity up to structural zeros,
built in a fraction of the time: differentiating the whole graph repeats the symbolic
work of the inverse dynamics at every node, which dominates building the solver.
"""

from __future__ import annotations

import casadi as cs
import numpy as np

from rfp_sim.planners.derivatives.call_groups import Call, CallGroups, group_calls, stacked_inputs
from rfp_sim.planners.derivatives.lagrangian_hessian import Symbolic
from rfp_sim.planners.transcription import Transcription


def _node_jacobian(fn: cs.Function) -> cs.Function:
    """z → ∂ vec fn(z) / ∂z (outputs, nz), z the stacked vec'd inputs of ``fn``."""
    _, z, out = stacked_inputs(fn)
    return cs.Function(f"jac_{fn.name()}", [z], [cs.jacobian(out, z)])


def _group_jacobian(group: tuple[Call, ...], x_sx: cs.SX, x: cs.MX, ng: int) -> cs.MX:
    """The group's rows of ∂g/∂x (ng, nx), zero outside them."""
    fn = group[0].rows.fn
    Z = cs.Function("stage_args", [x_sx], [cs.horzcat(*[c.z for c in group])])(x)  # (nz, m)
    nz = int(Z.shape[0])
    inner = _node_jacobian(fn).map(len(group))(Z)  # (outputs, nz·m)
    blocks = cs.diagcat(*cs.horzsplit(inner, nz))  # (outputs·m, nz·m)
    outputs = int(inner.shape[0])
    place = np.zeros((ng, outputs * len(group)))  # E W: vec f of each call → its rows of g
    affine = cs.DM(ng, x_sx.shape[0])
    for i, c in enumerate(group):
        rows = slice(c.rows.start, c.rows.start + c.rows.size)
        cols = slice(i * outputs, (i + 1) * outputs)
        place[rows, cols] = np.eye(outputs) if c.rows.weights is None else c.rows.weights
        if c.affine_jacobian is not None:
            affine[rows, :] = c.affine_jacobian
    T_all = cs.sparsify(cs.vertcat(*[c.T for c in group]))  # (nz·m, nx), constant
    return cs.mtimes(cs.sparsify(cs.DM(place)), cs.mtimes(blocks, T_all)) + cs.sparsify(affine)


def constraint_jacobian(nlp: Transcription, calls: CallGroups | None = None) -> cs.Function:
    """``jac_g`` (x, p) → (g, ∂g/∂x) for the NLP (nlp.x, ·, nlp.g), an MX function; ``calls``
    are :func:`~rfp_sim.planners.derivatives.call_groups.group_calls` of ``nlp`` (found here if not
    given)."""
    x_sx, g = nlp.x, nlp.g
    nx, ng = x_sx.shape[0], g.shape[0]
    x, p = cs.MX.sym("x", nx), cs.MX.sym("p", 0, 1)
    calls = group_calls(nlp) if calls is None else calls
    jac = cs.MX(ng, nx)
    for group in calls.groups:
        jac = jac + _group_jacobian(group, x_sx, x, ng)
    if calls.rest:
        place = np.zeros((ng, len(calls.rest)))
        place[calls.rest, np.arange(len(calls.rest))] = 1.0
        rest = cs.Function("jac_rest", [x_sx], [cs.jacobian(g[calls.rest], x_sx)])(x)
        jac = jac + cs.mtimes(cs.sparsify(cs.DM(place)), rest)
    g_mx = cs.Function("g", [x_sx], [g])(x)
    return cs.Function("jac_g", [x, p], [g_mx, jac], ["x", "p"], ["g", "jac_g_x"])


def objective_constraint_jacobian(nlp: Transcription, x: Symbolic, f: Symbolic,
                                  calls: CallGroups | None = None) -> cs.Function:
    """``jac_fg`` (x, p) → (f, ∇f, g, ∂g/∂x) for ``sqpmethod``: the objective's gradient from
    its own graph (SX, or MX through g_F's callbacks), the constraints' as above."""
    grad_f = cs.Function("grad_f", [x], [f, cs.gradient(f, x)])
    jac_g = constraint_jacobian(nlp, calls)
    x_mx, p = cs.MX.sym("x", x.shape[0]), cs.MX.sym("p", 0, 1)
    f_val, grad = grad_f(x_mx)
    g_val, jac = jac_g(x_mx, p)
    return cs.Function("jac_fg", [x_mx, p], [f_val, grad, g_val, jac],
                       ["x", "p"], ["f", "grad_f_x", "g", "jac_g_x"])
