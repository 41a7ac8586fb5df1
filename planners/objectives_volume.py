r"""g_F (eq. 19): Σ volume of the residual force polytope ∩ the cone of expected forces.

The volume has no closed form, so it enters the NLP through a CasADi :class:`VolumeCallback`
of the H-rep rows (A, b) of one node. Its exact gradient comes from
:func:`rfp_sim.polytope.volume.volume_gradient` (each facet's area and centroid):

.. math::

    \frac{\partial V}{\partial b_i} = \frac{S_i}{\lVert a_i \rVert}, \qquad
    \frac{\partial V}{\partial a_i} = -\frac{S_i \bar f_i}{\lVert a_i \rVert}

and CasADi chains it through the symbolic rows of :mod:`rfp_sim.polytope.symbolic_rows`,
i.e. through :math:`A = [J^\top; -J^\top]`, :math:`b = [\tau - \tau_{min}; \tau_{max} - \tau]`
for ``exact`` (or the pinv zonotope rows). The cone rows (constant, b = 0) are stacked inside
the callback; their gradient is not needed. The interior point for qhull is taken on the cone axis
(:func:`~rfp_sim.polytope.halfspaces.ray_interior_points`, no LP) and passed to
:func:`~rfp_sim.polytope.volume.volume_gradient`, which falls back to its Chebyshev LP.

**Hessian.** The Lagrangian Hessian stays exact for the constraints (CasADi AD) and for the
symbolic rows; only the block :math:`\nabla^2_{(A,b)} V` is formed by forward differences of the
exact gradient (step :data:`FD_HESSIAN_STEP`). An L-BFGS Hessian of the whole Lagrangian (the
paper's setup, ``hessian="limited-memory"``) would also approximate the dynamics' curvature,
which the exact constraint Hessian gives.

The cone is :meth:`rfp_sim.polytope.Cone.from_angle` (a push *from* ``direction_deg``), inscribed,
with k planes. An empty or flat intersection has volume 0 and gradient 0.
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

#: Step of the forward differences of the exact gradient that give the Hessian block of V.
FD_HESSIAN_STEP = 1e-5


def _stacked(A: np.ndarray, b: np.ndarray, cone: tuple[np.ndarray, np.ndarray]
             ) -> tuple[np.ndarray, np.ndarray]:
    return np.vstack([A, cone[0]]), np.concatenate([b, cone[1]])


def _gradient(A: np.ndarray, b: np.ndarray, cone: tuple[np.ndarray, np.ndarray],
              axis: np.ndarray):
    """V, dV/dA, dV/db of the node rows (A, b) ∩ cone; the cone rows' own gradient dropped.

    The qhull interior point is taken on the cone axis (no LP); when the ray gives none (the
    apex is not interior), :func:`volume_gradient` finds it by its Chebyshev LP.
    """
    stacked_A, stacked_b = _stacked(A, b, cone)
    k = len(b)
    try:
        point, ok = ray_interior_points(stacked_A, stacked_b, axis)
        grad = volume_gradient(stacked_A, stacked_b, interior_point=point if ok else None)
    except PolytopeError:  # unbounded / qhull failure at a wild iterate: no information
        return 0.0, np.zeros(A.shape), np.zeros(b.shape)
    return grad.volume, grad.dV_dA[:k], grad.dV_db[:k]


class VolumeCallback(cs.Callback):
    """V(A, b) [N³] of {f : A f <= b} ∩ cone, one node; A (K, m), b (K,)."""

    def __init__(self, name: str, rows: int, dim: int, cone: Cone, counter: dict) -> None:
        cs.Callback.__init__(self)
        self.rows, self.dim = rows, dim
        self.cone_rows = cone.halfspaces()
        self.axis = cone.axis
        self.counter = counter
        self._jac: _VolumeJacobian | None = None
        self.construct(name, {})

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
        volume, _, _ = _gradient(np.asarray(arg[0]), np.asarray(arg[1]).ravel(), self.cone_rows,
                                 self.axis)
        return [cs.DM(volume)]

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
        # second derivatives (objective Hessian block) by forward differences of the exact
        # gradient; the constraint curvature stays exact
        self.construct(name, {"enable_fd": True, "fd_method": "forward",
                              "fd_options": {"h": FD_HESSIAN_STEP, "h_iter": 0}})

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
        _, dA, db = _gradient(np.asarray(arg[0]), np.asarray(arg[1]).ravel(), p.cone_rows,
                              p.axis)
        return [cs.DM(dA.ravel(order="F")).T, cs.DM(db).T]  # column-major vec(A)


def g_f(nlp: Transcription, var: TrajectoryVariables) -> ObjectiveTerm:
    """Σ_k vol(P'(q_k, τ̄_k) ∩ C) [N³] with exact first derivatives (L-BFGS Hessian)."""
    problem, robot = nlp.problem, nlp.robot
    tau_min, tau_max = torque_limits(problem, robot)
    columns = active_columns(robot)
    spec = problem.cone
    cone = Cone.from_angle(spec.direction_deg, spec.half_angle_deg, int(spec.planes))
    x = nlp.x
    rows = [residual_rows(problem.polytope, var.jacobians[k], var.node_tau[:, k], tau_min, tau_max,
                      columns) for k in range(problem.num_points)]
    row_fn = cs.Function("cone_rows", [x], [r for pair in rows for r in pair])
    counter: dict = {}
    K = rows[0].A.shape[0]
    callbacks = [VolumeCallback(f"volume_{k}", K, robot.task_dim, cone, counter)
                 for k in range(problem.num_points)]

    def mx_cost(x_mx: cs.MX) -> cs.MX:
        parts = row_fn(x_mx)
        total = sum((cb(parts[2 * k], parts[2 * k + 1]) for k, cb in enumerate(callbacks)),
                    cs.MX(0))
        return -total

    term = ObjectiveTerm(cost=None, value=None, sense="max", mx_cost=mx_cost,
                         limited_memory=False)
    term.counter = counter  # type: ignore[attr-defined]
    term.callbacks = callbacks  # type: ignore[attr-defined]  # keep alive while solving
    return term

