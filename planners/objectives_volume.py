r"""g_F (eq. 19): Σ volume of the residual force polytope ∩ the cone of expected forces.

The volume has no closed form, so it enters the NLP through a CasADi :class:`VolumeCallback`
of the H-rep rows (A, b) of one node, chained by CasADi through the symbolic rows of
:mod:`rfp_sim.polytope.symbolic_rows` (:math:`A = [J^\top; -J^\top]`,
:math:`b = [\tau - \tau_{min}; \tau_{max} - \tau]` for ``exact``, the pinv zonotope rows
otherwise). The cone rows (constant, b = 0) are stacked inside the callback.

Derivatives come from :func:`rfp_sim.polytope.volume_cells.volume_derivatives`: one qhull
call per node and point gives V, its exact gradient

.. math::

    \frac{\partial V}{\partial b_i} = \frac{S_i}{\lVert a_i \rVert}, \qquad
    \frac{\partial V}{\partial a_i} = -\frac{S_i \bar f_i}{\lVert a_i \rVert}

and its Hessian in (A, b) (differences of that gradient with the polytope's incidence held
fixed, no further qhull call), so IPOPT runs with the exact Hessian of the Lagrangian. The
last point's result is cached, so f, ∇f and ∇²f at one iterate share one qhull call.
The qhull interior point is taken on the cone axis
(:func:`~rfp_sim.polytope.halfspaces.ray_interior_points`, no LP); where the ray gives none
(the apex is not interior: τ at a limit) :func:`~rfp_sim.polytope.volume.volume_gradient`
finds one by its Chebyshev LP and the Hessian block is left zero. An empty, flat or
unbounded intersection has volume 0 and zero derivatives.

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
from planners.term import ObjectiveTerm
from planners.transcription import TrajectoryVariables, Transcription, torque_limits
from rfp_sim.errors import PolytopeError
from rfp_sim.polytope.cone import Cone
from rfp_sim.polytope.halfspaces import ray_interior_points
from rfp_sim.polytope.symbolic_rows import residual_rows
from rfp_sim.polytope.volume import volume_gradient
from rfp_sim.polytope.volume_cells import VolumeCells, cell_gradient, cell_hessian, volume_cells


class NodeVolume:
    """V, dV/dA, dV/db of {A f <= b} ∩ cone at one point, A (K, 3), b (K,), and the (A, b)
    Hessian on demand (the line search needs values only). The cone rows' own derivatives
    are dropped (they are constants of the problem)."""

    def __init__(self, A: np.ndarray, b: np.ndarray, cone: Cone,
                 cone_rows: tuple[np.ndarray, np.ndarray]) -> None:
        cone_A, cone_b = cone_rows  # cone.halfspaces(), computed once by the caller
        self.A, self.b = np.vstack([A, cone_A]), np.concatenate([b, cone_b])
        self.rows = K = len(b)
        self.cells: VolumeCells | None = None
        self._hessian: np.ndarray | None = None
        self.volume: float = 0.0
        self.dV_dA, self.dV_db = np.zeros(A.shape), np.zeros(K)
        try:
            point, ok = ray_interior_points(self.A, self.b, cone.axis)
            if ok:
                self.cells = volume_cells(self.A, self.b, point)
                v, dV_dA, dV_db = cell_gradient(self.A, self.b, self.cells)
                volume = float(v)
            else:  # apex not interior: the Chebyshev LP finds a point; no Hessian
                grad = volume_gradient(self.A, self.b)
                volume, dV_dA, dV_db = grad.volume, grad.dV_dA, grad.dV_db
        except PolytopeError:  # unbounded / qhull failure at a wild iterate: no information
            return
        self.volume, self.dV_dA, self.dV_db = volume, dV_dA[:K], dV_db[:K]

    def hessian(self) -> np.ndarray:
        """(P, P) in x = (vec(A) column-major, b) of the node rows, P = 4K."""
        if self._hessian is None:
            P = 4 * self.rows
            self._hessian = (np.zeros((P, P)) if self.cells is None else
                             cell_hessian(self.A, self.b, self.cells, self.rows))
        return self._hessian


class VolumeCallback(cs.Callback):
    """V(A, b) [N³] of {f : A f <= b} ∩ cone, one node; A (K, m), b (K,)."""

    def __init__(self, name: str, rows: int, dim: int, cone: Cone, counter: dict) -> None:
        cs.Callback.__init__(self)
        self.rows, self.dim, self.cone, self.counter = rows, dim, cone, counter
        self.cone_rows = cone.halfspaces()
        self._last: tuple[bytes, NodeVolume] | None = None
        self._jac: cs.Callback | None = None
        self.construct(name, {})

    def derivatives(self, A: object, b: object) -> NodeVolume:
        """The node's volume at (A, b), computed once per point."""
        A_np, b_np = np.asarray(A, dtype=float), np.asarray(b, dtype=float).ravel()
        key = A_np.tobytes() + b_np.tobytes()
        if self._last is None or self._last[0] != key:
            self.counter["volume_qhull"] = self.counter.get("volume_qhull", 0) + 1
            self._last = (key, NodeVolume(A_np, b_np, self.cone, self.cone_rows))
        return self._last[1]

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> cs.Sparsity:
        return cs.Sparsity.dense(self.rows, self.dim) if i == 0 else cs.Sparsity.dense(self.rows)

    def get_sparsity_out(self, i: int) -> cs.Sparsity:
        return cs.Sparsity.dense(1)

    def eval(self, arg: Sequence[cs.DM]) -> list:
        self.counter["volume_f"] = self.counter.get("volume_f", 0) + 1
        return [cs.DM(self.derivatives(arg[0], arg[1]).volume)]

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name: str, inames: Sequence[str], onames: Sequence[str],
                     opts: Mapping[str, object]) -> cs.Function:
        jac = _VolumeJacobian(name, self, dict(opts))
        self._jac = jac  # CasADi keeps no reference; the callback must outlive its use
        return jac


class _VolumeJacobian(cs.Callback):
    """Jacobian of :class:`VolumeCallback`: inputs (A, b, V), outputs dV/dA (1, K·m), dV/db."""

    def __init__(self, name: str, parent: VolumeCallback, opts: dict) -> None:
        cs.Callback.__init__(self)
        self.parent = parent
        self._hess: cs.Callback | None = None
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 3

    def get_n_out(self) -> int:
        return 2

    def get_sparsity_in(self, i: int) -> cs.Sparsity:
        p = self.parent
        return [cs.Sparsity.dense(p.rows, p.dim), cs.Sparsity.dense(p.rows),
                cs.Sparsity.dense(1)][i]

    def get_sparsity_out(self, i: int) -> cs.Sparsity:
        p = self.parent
        return cs.Sparsity.dense(1, p.rows * p.dim) if i == 0 else cs.Sparsity.dense(1, p.rows)

    def eval(self, arg: Sequence[cs.DM]) -> list:
        p = self.parent
        p.counter["volume_grad"] = p.counter.get("volume_grad", 0) + 1
        d = p.derivatives(arg[0], arg[1])
        return [cs.DM(d.dV_dA.ravel(order="F")).T, cs.DM(d.dV_db).T]  # column-major vec(A)

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name: str, inames: Sequence[str], onames: Sequence[str],
                     opts: Mapping[str, object]) -> cs.Function:
        self._hess = _VolumeHessian(name, self.parent, dict(opts))
        return self._hess


class _VolumeHessian(cs.Callback):
    """Jacobian of :class:`_VolumeJacobian`: inputs (A, b, V, dV/dA, dV/db), outputs the six
    blocks ∂(dV/dA, dV/db)/∂(A, b, V) — the (A, b) Hessian of V, zero in V."""

    def __init__(self, name: str, parent: VolumeCallback, opts: dict) -> None:
        cs.Callback.__init__(self)
        self.parent = parent
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 5

    def get_n_out(self) -> int:
        return 6

    def get_sparsity_in(self, i: int) -> cs.Sparsity:
        p = self.parent
        return [cs.Sparsity.dense(p.rows, p.dim), cs.Sparsity.dense(p.rows),
                cs.Sparsity.dense(1), cs.Sparsity.dense(1, p.rows * p.dim),
                cs.Sparsity.dense(1, p.rows)][i]

    def get_sparsity_out(self, i: int) -> cs.Sparsity:
        p = self.parent
        sizes = (p.rows * p.dim, p.rows)
        out, inp = divmod(i, 3)
        if inp == 2:  # nothing depends on the V input
            return cs.Sparsity(sizes[out], 1)
        return cs.Sparsity.dense(sizes[out], sizes[inp])

    def eval(self, arg: Sequence[cs.DM]) -> list:
        p = self.parent
        p.counter["volume_hess"] = p.counter.get("volume_hess", 0) + 1
        H = p.derivatives(arg[0], arg[1]).hessian()  # (P, P), x = (vec(A), b)
        n_a = p.rows * p.dim
        blocks = (H[:n_a, :n_a], H[:n_a, n_a:], H[n_a:, :n_a], H[n_a:, n_a:])
        zero_a, zero_b = cs.DM(cs.Sparsity(n_a, 1)), cs.DM(cs.Sparsity(p.rows, 1))
        return [cs.DM(blocks[0]), cs.DM(blocks[1]), zero_a,
                cs.DM(blocks[2]), cs.DM(blocks[3]), zero_b]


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
    # one small SX function of (q, τ) for the rows of every node and side, so that CasADi
    # differentiates it once; q_k and the node torques come from two functions of x
    q_sym, tau_sym = cs.SX.sym("q", robot.nq), cs.SX.sym("tau", robot.nq)
    rows = residual_rows(problem.polytope, robot.casadi.ee_jacobian(q_sym), tau_sym, tau_min,
                         tau_max, columns)
    rows_fn = cs.Function("volume_rows", [q_sym, tau_sym], [rows.A, rows.b])
    q_fn = cs.Function("node_q", [nlp.x], [var.q])
    torques_fn = cs.Function("node_torques", [nlp.x], [cs.horzcat(*sides)])  # (n, M·sides)
    counter: dict = {}
    K = rows.A.shape[0]
    callbacks = [VolumeCallback(f"volume_{s}_{k}", K, robot.task_dim, cones[k], counter)
                 for s in range(len(sides)) for k in range(M)]
    weight = 1.0 / len(sides)

    q_mx, tau_mx = cs.MX.sym("q", robot.nq), cs.MX.sym("tau", robot.nq)
    node_fns = [cs.Function(f"node_volume_{i}", [q_mx, tau_mx], [cb(*rows_fn(q_mx, tau_mx))])
                for i, cb in enumerate(callbacks)]  # small inputs: cheap Hessians to build

    def mx_cost(x_mx: cs.MX) -> cs.MX:
        q, torques = q_fn(x_mx), torques_fn(x_mx)
        total = cs.MX(0)
        for i, fn in enumerate(node_fns):
            total += fn(q[:, i % M], torques[:, i])
        return -weight * total

    term = ObjectiveTerm(cost=None, value=None, sense="max", mx_cost=mx_cost,
                         limited_memory=False)
    term.counter = counter  # type: ignore[attr-defined]
    term.callbacks = callbacks  # type: ignore[attr-defined]  # keep alive while solving
    return term
