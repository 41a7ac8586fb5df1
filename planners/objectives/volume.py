r"""g_F (eq. 19): Σ volume of the residual force polytope ∩ the cone of expected forces.

The volume has no closed form, so it enters the NLP through one CasADi
:class:`VolumeCallback` for all nodes, a function of the nodes' z_k = (q_k, τ̄_k): inside, the
symbolic rows of :mod:`rfp_sim.polytope.symbolic_rows` (:math:`A = [J^\top; -J^\top]`,
:math:`b = [\tau - \tau_{min}; \tau_{max} - \tau]` for ``exact``, the pinv zonotope rows
otherwise) are evaluated, the cone rows (constant, b = 0) stacked below, and the gradient
chained through the rows' Jacobian in reverse mode.
:class:`~rfp_sim.planners.objectives.node_volume.NodeVolumes` gives, from one qhull call per node and point
and
batched linear algebra over the nodes, V, its exact gradient

.. math::

    \frac{\partial V}{\partial b_i} = \frac{S_i}{\lVert a_i \rVert}, \qquad
    \frac{\partial V}{\partial a_i} = -\frac{S_i \bar f_i}{\lVert a_i \rVert}

and its Hessian in z, block diagonal over the nodes (differences of that gradient in z with
the polytopes' incidence held fixed, no further qhull call), so IPOPT runs with the exact
Hessian of the Lagrangian. The last point's result is cached, so f, ∇f and ∇²f at one
iterate share one qhull call per node. One callback rather than one per node: CasADi's
construction of the solver and each evaluation cross into Python once, not once per node.
The plan's ``n_evals`` count the callback's evaluations (``volume_f``, ``volume_grad``,
``volume_hess``; each covers all nodes) and the nodes' volume computations (``volume_qhull``,
one per node and point: a qhull call, or the Chebyshev LP and qhull where the apex is not
interior).

**Cone.** :class:`~rfp_sim.planners.cone_spec.ConeSpec`: one direction (an angle or a 3-D force vector)
or one per node, C(t_k). **One-sided.** With ``one_sided=True`` (explicitly: it doubles the
qhull work, so it is not g_F's default) each node counts the mean of the volumes at the
motion's torques just before and just after it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import casadi as cs
import numpy as np

from rfp_sim.planners.objectives.ball_rows import active_columns
from rfp_sim.planners.objectives.node_volume import NodeMaps, NodeRows, NodeVolumes
from rfp_sim.planners.objectives.term import ObjectiveTerm
from rfp_sim.planners.transcription import TrajectoryVariables, Transcription, torque_limits
from rfp_sim.polytope.cone import Cone
from rfp_sim.polytope.symbolic_rows import residual_rows


class VolumeCallback(cs.Callback):
    """Σ_k V(z_k) [N³] of P'(q_k, τ_k) ∩ C_k over the nodes, input vec(Z), Z = (z_1 …
    z_nodes) (P, nodes), z = (q, τ)."""

    def __init__(self, name: str, rows: NodeRows, cones: Sequence[Cone], counter: dict) -> None:
        cs.Callback.__init__(self)
        self.rows, self.cones, self.counter = rows, list(cones), counter
        self.nodes = len(self.cones)
        self.size = rows.size * self.nodes  # P · nodes
        halfspaces = [cone.halfspaces() for cone in self.cones]
        self.cone_rows = (np.stack([h[0] for h in halfspaces]),  # (nodes, C, m), (nodes, C)
                          np.stack([h[1] for h in halfspaces]))
        self.maps = NodeMaps.build(rows, self.nodes)
        mask = np.zeros((rows.size, rows.size))
        mask[np.ix_(rows.active, rows.active)] = 1.0
        #: block-diagonal Hessian sparsity: each node's active entries of z
        self.hessian_sparsity = cs.diagcat(*[cs.sparsify(cs.DM(mask))] * self.nodes).sparsity()
        self._last: tuple[bytes, NodeVolumes] | None = None
        self._jac: cs.Callback | None = None
        self.construct(name, {})

    def derivatives(self, z: object) -> NodeVolumes:
        """The nodes' volumes at vec(Z) = z, computed once per point."""
        z_np = np.asarray(z, dtype=float).ravel()
        key = z_np.tobytes()
        if self._last is None or self._last[0] != key:
            Z = z_np.reshape(self.nodes, self.rows.size).T  # (P, nodes)
            self._last = (key, NodeVolumes(Z, self.rows, self.maps, self.cone_rows, self.cones))
            self.counter["volume_qhull"] = self.counter.get("volume_qhull", 0) + self.nodes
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
    """Jacobian of :class:`VolumeCallback`: inputs (z, V), output ∇_z V (1, P · nodes)."""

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

    def has_jac_sparsity(self, oind: int, iind: int) -> bool:
        return True

    def get_jac_sparsity(self, oind: int, iind: int, symmetric: bool) -> cs.Sparsity:
        """Block diagonal in z (nodes are independent), nothing in V: without it CasADi
        takes ∇²V dense and colours the Hessian with P · nodes directions."""
        p = self.parent
        return p.hessian_sparsity if iind == 0 else cs.Sparsity(p.size, 1)

    def eval(self, arg: Sequence[cs.DM]) -> list:
        p = self.parent
        p.counter["volume_grad"] = p.counter.get("volume_grad", 0) + 1
        return [cs.DM(p.derivatives(arg[0]).gradient.ravel(order="F")[None, :])]

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name: str, inames: Sequence[str], onames: Sequence[str],
                     opts: Mapping[str, object]) -> cs.Function:
        self._hess = _VolumeHessian(name, self.parent, dict(opts))
        return self._hess


class _VolumeHessian(cs.Callback):
    """Jacobian of :class:`_VolumeJacobian`: inputs (z, V, ∇V), outputs ∇²_z V (block
    diagonal, one (P, P) block per node) and its (zero) dependence on the V input."""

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
        return self.parent.hessian_sparsity if i == 0 else cs.Sparsity(P, 1)

    def eval(self, arg: Sequence[cs.DM]) -> list:
        p = self.parent
        p.counter["volume_hess"] = p.counter.get("volume_hess", 0) + 1
        blocks = p.derivatives(arg[0]).hessians()  # (nodes, P, P)
        active = p.rows.active
        # nonzeros column by column: node by node, then its active columns and rows
        values = blocks[:, active][:, :, active].transpose(0, 2, 1).ravel()
        return [cs.DM(p.hessian_sparsity, values), cs.DM(cs.Sparsity(p.size, 1))]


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
    volumes = VolumeCallback("volumes", node_rows,
                             [cones[k % M] for k in range(M * len(sides))], counter)
    weight = 1.0 / len(sides)

    def mx_cost(x_mx: cs.MX) -> cs.MX:
        q, torques = q_fn(x_mx), torques_fn(x_mx)  # (n, M), (n, M·sides)
        Z = cs.vertcat(cs.repmat(q, 1, len(sides)), torques)  # (P, M·sides)
        return -weight * volumes(cs.vec(Z))

    term = ObjectiveTerm(cost=None, value=None, sense="max", mx_cost=mx_cost,
                         limited_memory=False)
    term.counter = counter  # type: ignore[attr-defined]
    term.callbacks = [volumes]  # type: ignore[attr-defined]  # keep alive while solving
    return term
