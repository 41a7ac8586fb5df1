r"""The constraints' Hessian :math:`\nabla^2_{xx} (\lambda^\top g)`, assembled call by call.

Most rows of the transcription are a node function of a few affine arguments — inverse
dynamics of :math:`(q_k, v_k, a_k)`, forward kinematics of :math:`q_k` — recorded by
:meth:`~planners.transcription.Transcription.add_call` as :class:`~planners.transcription.CallRows`:

.. math::

    g_R(x) = W \operatorname{vec} f(z(x)) + c(x), \qquad z(x) = T x + z_0

with T constant. Their Hessian contribution is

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
import numpy as np

from planners.transcription import CallRows, Transcription


def _node_hessian(fn: cs.Function) -> cs.Function:
    """(z, μ) → ∇²_zz (μᵀ vec fn(z)), z the stacked vec'd inputs of ``fn``."""
    inputs = [cs.SX.sym(f"z{i}", fn.size_in(i)) for i in range(fn.n_in())]
    z = cs.vertcat(*[cs.vec(a) for a in inputs])
    out = cs.vertcat(*[cs.vec(o) for o in fn.call(inputs)])
    mu = cs.SX.sym("mu", out.shape[0])
    return cs.Function(f"hess_{fn.name()}", [z, mu], [cs.hessian(cs.dot(mu, out), z)[0]])


def _affine_map(z: cs.SX, x: cs.SX) -> cs.DM | None:
    """T = ∂z/∂x if z is affine in x (T constant), else None."""
    jac = cs.jacobian(z, x)
    if cs.depends_on(jac, x):
        return None
    return cs.evalf(jac)


def constraint_hessian(nlp: Transcription) -> cs.Function:
    """``hess_g`` (x, lam_g) → ∇²_xx (λᵀ g(x)) (nx, nx), full symmetric.

    The calls of one node function are evaluated together (``map``); the result is an MX
    function of SX pieces.
    """
    x_sx, g = nlp.x, nlp.g
    nx, ng = x_sx.shape[0], g.shape[0]
    lam_sx = cs.SX.sym("lam_g", ng)
    x, lam = cs.MX.sym("x", nx), cs.MX.sym("lam_g", ng)
    covered = np.zeros(ng, dtype=bool)
    groups: dict[int, list[tuple[CallRows, cs.SX, cs.DM]]] = {}
    for call in nlp.calls:
        z = cs.vertcat(*[cs.vec(a) for a in call.args])
        T = _affine_map(z, x_sx)
        if T is None or (call.affine is not None and _affine_map(call.affine, x_sx) is None):
            continue  # not of the form: left to the generic Hessian of the rest
        groups.setdefault(id(call.fn), []).append((call, z, T))
        covered[call.start:call.start + call.size] = True
    hessian = cs.MX(nx, nx)
    for members in groups.values():
        hessian = hessian + _group_hessian(members, x_sx, lam_sx, x, lam)
    rest = np.flatnonzero(~covered).tolist()
    if rest:
        rest_fn = cs.Function("hess_rest", [x_sx, lam_sx], [
            cs.hessian(cs.dot(lam_sx[rest], g[rest]), x_sx)[0]])
        hessian = hessian + rest_fn(x, lam)
    return cs.Function("hess_g", [x, lam], [hessian], ["x", "lam_g"], ["hess_g"])


def _group_hessian(members: list[tuple[CallRows, cs.SX, cs.DM]], x_sx: cs.SX, lam_sx: cs.SX,
                   x: cs.MX, lam: cs.MX) -> cs.MX:
    """Σ_c T_cᵀ ∇²_zz(μ_cᵀ f)(z_c) T_c over the calls of one node function f."""
    fn = members[0][0].fn
    mus = [lam_sx[c.start:c.start + c.size] if c.weights is None
           else cs.mtimes(cs.DM(c.weights).T, lam_sx[c.start:c.start + c.size])
           for c, _, _ in members]
    args = cs.Function("stage_args", [x_sx, lam_sx],
                       [cs.horzcat(*[z for _, z, _ in members]), cs.horzcat(*mus)])
    Z, MU = args(x, lam)  # (nz, m), (outputs, m)
    nz = Z.shape[0]
    inner = _node_hessian(fn).map(len(members))(Z, MU)  # (nz, nz·m)
    T_all = cs.vertcat(*[T for _, _, T in members])  # (nz·m, nx), constant
    blocks = cs.diagcat(*cs.horzsplit(inner, nz))
    return cs.mtimes(T_all.T, cs.mtimes(blocks, T_all))
