r"""g_F (eq. 19): Σ volume of the residual force polytope ∩ the cone of expected forces.

The volume has no closed form, so it enters the NLP through one CasADi
:class:`VolumeCallback` per node, a function of the node's z = (q_k, τ̄_k): inside, the
symbolic rows of :mod:`rfp_sim.polytope.symbolic_rows` (:math:`A = [J^\top; -J^\top]`,
:math:`b = [\tau - \tau_{min}; \tau_{max} - \tau]` for ``exact``, the pinv zonotope rows
otherwise) are evaluated with their Jacobian and the cone rows (constant, b = 0) stacked
below. :class:`~planners.node_volume.NodeVolume` gives, from one qhull call per node and
point, V, its exact gradient (through the rows' Jacobian)

.. math::

    \frac{\partial V}{\partial b_i} = \frac{S_i}{\lVert a_i \rVert}, \qquad
    \frac{\partial V}{\partial a_i} = -\frac{S_i \bar f_i}{\lVert a_i \rVert}

and its Hessian in z (differences of that gradient in z with the polytope's incidence held
fixed, no further qhull call), so IPOPT runs with the exact Hessian of the Lagrangian. The
last point's result is cached, so f, ∇f and ∇²f at one iterate share one qhull call.

**Cone.** :class:`~planners.cone_spec.ConeSpec`: one direction (an angle or a 3-D force vector)
or one per node, C(t_k). **One-sided.** With ``one_sided=True`` (explicitly: it doubles the
qhull work, so it is not g_F's default) each node counts the mean of the volumes at the
motion's torques just before and just after it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import casadi as cs
import numpy as np

from planners.ball_rows import active_columns
from planners.node_volume import NodeRows, NodeVolume
from planners.term import ObjectiveTerm
from planners.transcription import TrajectoryVariables, Transcription, torque_limits
from rfp_sim.polytope.cone import Cone
from rfp_sim.polytope.symbolic_rows import residual_rows


class VolumeCallback(cs.Callback):
    """V(z) [N³] of P'(q, τ) ∩ cone at one node, z = (q, τ) (P,)."""

    def __init__(self, name: str, rows: NodeRows, cone: Cone, counter: dict) -> None:
        cs.Callback.__init__(self)
        self.rows, self.cone, self.counter = rows, cone, counter
        self.size = int(rows.rows_fn.size1_in(0))  # P
        self.cone_rows = cone.halfspaces()
        self._last: tuple[bytes, NodeVolume] | None = None
        self._jac: cs.Callback | None = None
        self.construct(name, {})

    def derivatives(self, z: object) -> NodeVolume:
        """The node's volume at z, computed once per point."""
        z_np = np.asarray(z, dtype=float).ravel()
        key = z_np.tobytes()
        if self._last is None or self._last[0] != key:
            self.counter["volume_qhull"] = self.counter.get("volume_qhull", 0) + 1
            self._last = (key, NodeVolume(z_np, self.rows, self.cone_rows, self.cone))
        return self._last[1]

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> cs.Sparsity:
        return cs.Sparsity.dense(self.size)

    def get_sparsity_out(self, i: int) -> cs.Sparsity:
        return cs.Sparsity.dense(1)

    def eval(self, arg: Sequence[cs.DM]) -> list:
        self.counter["volume_f"] = self.counter.get("volume_f", 0) + 1
        return [cs.DM(self.derivatives(arg[0]).volume)]

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name: str, inames: Sequence[str], onames: Sequence[str],
                     opts: Mapping[str, object]) -> cs.Function:
        jac = _VolumeJacobian(name, self, dict(opts))
        self._jac = jac  # CasADi keeps no reference; the callback must outlive its use
        return jac


class _VolumeJacobian(cs.Callback):
    """Jacobian of :class:`VolumeCallback`: inputs (z, V), output ∇_z V (1, P)."""

    def __init__(self, name: str, parent: VolumeCallback, opts: dict) -> None:
        cs.Callback.__init__(self)
        self.parent = parent
        self._hess: cs.Callback | None = None
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> cs.Sparsity:
        return cs.Sparsity.dense(self.parent.size) if i == 0 else cs.Sparsity.dense(1)

    def get_sparsity_out(self, i: int) -> cs.Sparsity:
        return cs.Sparsity.dense(1, self.parent.size)

    def eval(self, arg: Sequence[cs.DM]) -> list:
        p = self.parent
        p.counter["volume_grad"] = p.counter.get("volume_grad", 0) + 1
        return [cs.DM(p.derivatives(arg[0]).gradient).T]

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name: str, inames: Sequence[str], onames: Sequence[str],
                     opts: Mapping[str, object]) -> cs.Function:
        self._hess = _VolumeHessian(name, self.parent, dict(opts))
        return self._hess


class _VolumeHessian(cs.Callback):
    """Jacobian of :class:`_VolumeJacobian`: inputs (z, V, ∇V), outputs ∇²_z V (P, P) and
    its (zero) dependence on the V input."""

    def __init__(self, name: str, parent: VolumeCallback, opts: dict) -> None:
        cs.Callback.__init__(self)
        self.parent = parent
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 3

    def get_n_out(self) -> int:
        return 2

    def get_sparsity_in(self, i: int) -> cs.Sparsity:
        P = self.parent.size
        return [cs.Sparsity.dense(P), cs.Sparsity.dense(1), cs.Sparsity.dense(1, P)][i]

    def get_sparsity_out(self, i: int) -> cs.Sparsity:
        P = self.parent.size
        return cs.Sparsity.dense(P, P) if i == 0 else cs.Sparsity(P, 1)

    def eval(self, arg: Sequence[cs.DM]) -> list:
        p = self.parent
        p.counter["volume_hess"] = p.counter.get("volume_hess", 0) + 1
        return [cs.DM(p.derivatives(arg[0]).hessian()), cs.DM(cs.Sparsity(p.size, 1))]


def g_f(nlp: Transcription, var: TrajectoryVariables) -> ObjectiveTerm:
    """Σ_k vol(P'(q_k, τ̄_k) ∩ C(t_k)) [N³], exact first and second derivatives."""
    problem, robot = nlp.problem, nlp.robot
    tau_min, tau_max = torque_limits(problem, robot)
    columns = active_columns(robot)
    M = problem.num_points
    cones = problem.cone.cones(M)
    # both sides only when asked for (one_sided=True): they double the qhull work
    sides = [var.node_tau]
    if problem.one_sided is True and var.before_tau is not None:
        sides.append(var.before_tau)
    # one SX function of z = (q, τ) for the rows of every node and side (and their Jacobian);
    # q_k and the node torques come from two functions of x
    q_sym, tau_sym = cs.SX.sym("q", robot.nq), cs.SX.sym("tau", robot.nq)
    rows = residual_rows(problem.polytope, robot.casadi.ee_jacobian(q_sym), tau_sym, tau_min,
                         tau_max, columns)
    node_rows = NodeRows.from_expressions(cs.vertcat(q_sym, tau_sym), rows.A, rows.b)
    q_fn = cs.Function("node_q", [nlp.x], [var.q])
    torques_fn = cs.Function("node_torques", [nlp.x], [cs.horzcat(*sides)])  # (n, M·sides)
    counter: dict = {}
    callbacks = [VolumeCallback(f"volume_{s}_{k}", node_rows, cones[k], counter)
                 for s in range(len(sides)) for k in range(M)]
    weight = 1.0 / len(sides)

    def mx_cost(x_mx: cs.MX) -> cs.MX:
        q, torques = q_fn(x_mx), torques_fn(x_mx)
        total = cs.MX(0)
        for i, cb in enumerate(callbacks):
            total += cb(cs.vertcat(q[:, i % M], torques[:, i]))
        return -weight * total

    term = ObjectiveTerm(cost=None, value=None, sense="max", mx_cost=mx_cost,
                         limited_memory=False)
    term.counter = counter  # type: ignore[attr-defined]
    term.callbacks = callbacks  # type: ignore[attr-defined]  # keep alive while solving
    return term
