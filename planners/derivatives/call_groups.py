r"""The transcription's rows grouped by node function, for derivatives taken once per function.

Most rows of the transcription are a node function of a few affine arguments — inverse
dynamics of :math:`(q_k, v_k, a_k)`, forward kinematics of :math:`q_k` — recorded by
:meth:`~rfp_sim.planners.transcription.Transcription.add_call` as :class:`~rfp_sim.planners.transcription.CallRows`:

.. math::

    g_R(x) = W \operatorname{vec} f(z(x)) + c(x), \qquad z(x) = T x + z_0

with T and ∂c/∂x constant. :func:`group_calls` finds those calls, grouped by f, so that
:mod:`rfp_sim.planners.derivatives.stage_jacobian` and :mod:`rfp_sim.planners.derivatives.stage_hessian`
differentiate f once (not once
per node) and map the result over its calls; the other rows are the ``rest``.
"""

from __future__ import annotations

from typing import NamedTuple

import casadi as cs
import numpy as np

from rfp_sim.planners.transcription import CallRows, Transcription


class Call(NamedTuple):
    """One call of a group: its rows, its stacked argument z (nz,), T = ∂z/∂x (nz, nx) and
    ∂c/∂x (size, nx) of its affine part c (None without one)."""

    rows: CallRows
    z: cs.SX
    T: cs.DM
    affine_jacobian: cs.DM | None


class CallGroups(NamedTuple):
    """The calls of each node function (in row order), and the rows no group covers."""

    groups: tuple[tuple[Call, ...], ...]
    rest: list[int]


def affine_map(z: cs.SX, x: cs.SX) -> cs.DM | None:
    """T = ∂z/∂x if z is affine in x (T constant), else None."""
    jac = cs.jacobian(z, x)
    if cs.depends_on(jac, x):
        return None
    return cs.evalf(jac)


def group_calls(nlp: Transcription) -> CallGroups:
    """The calls whose arguments and affine part are affine in x, by node function (built
    once per solver and shared by :mod:`rfp_sim.planners.derivatives.stage_jacobian` and
    :mod:`rfp_sim.planners.derivatives.stage_hessian`: the affinity checks differentiate every call)."""
    x_sx = nlp.x
    covered = np.zeros(nlp.g.shape[0], dtype=bool)
    groups: dict[int, list[Call]] = {}
    for call in nlp.calls:
        z = cs.vertcat(*[cs.vec(a) for a in call.args])
        T = affine_map(z, x_sx)
        C = None if call.affine is None else affine_map(call.affine, x_sx)
        if T is None or (call.affine is not None and C is None):
            continue  # not of the form: left to the generic derivatives of the rest
        groups.setdefault(id(call.fn), []).append(Call(call, z, T, C))
        covered[call.start:call.start + call.size] = True
    return CallGroups(tuple(tuple(g) for g in groups.values()),
                      np.flatnonzero(~covered).tolist())


def call_multipliers(group: tuple[Call, ...], lam: cs.SX) -> list[cs.SX]:
    """μ_c = W_cᵀ λ_R of each call: the weights of vec f(z_c) in λᵀ g."""
    return [lam[c.rows.start:c.rows.start + c.rows.size] if c.rows.weights is None
            else cs.mtimes(cs.DM(c.rows.weights).T, lam[c.rows.start:c.rows.start + c.rows.size])
            for c in group]


def stacked_inputs(fn: cs.Function) -> tuple[list[cs.SX], cs.SX, cs.SX]:
    """Symbols of fn's inputs, their stack z and vec of fn's outputs at them."""
    inputs = [cs.SX.sym(f"z{i}", fn.size_in(i)) for i in range(fn.n_in())]
    z = cs.vertcat(*[cs.vec(a) for a in inputs])
    return inputs, z, cs.vertcat(*[cs.vec(o) for o in fn.call(inputs)])
