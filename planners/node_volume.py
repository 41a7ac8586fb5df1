r"""One node's g_F volume V(z) of P'(q, τ) ∩ C as a function of z = (q, τ), with its gradient
and Hessian from one qhull call.

The node's H-rep rows x(z) = (vec(A) column-major, b) come from one CasADi function of z
(:mod:`rfp_sim.polytope.symbolic_rows`), evaluated numerically with their Jacobian
:math:`\partial x/\partial z`. One ``HalfspaceIntersection`` fixes the incidence (the **cells**
of :mod:`rfp_sim.polytope.volume_cells`); then

.. math::

    \nabla_z V = \Big(\frac{\partial x}{\partial z}\Big)^{\!\top} \nabla_x V, \qquad
    \nabla^2_z V \, e_i \approx \frac{\nabla_z V(z + h_i e_i) - \nabla_z V(z - h_i e_i)}{2 h_i}
    \quad \text{(cells fixed)},

each perturbed gradient being a batched evaluation of the rows, their Jacobian and
:func:`~rfp_sim.polytope.volume_cells.cell_gradient` — no further qhull call. The differences
are taken in z, not in the rows x: a perturbation of z moves the rows the way the robot can, so
structural degeneracies of the set stay as they are (the pinv zonotope of the LWR has three
coincident facet planes wherever three of its Jacobian columns are coplanar, for every q); a
perturbation of a single row breaks them, and differences in x then give a Hessian that is not
the one of V(z) (wrong by orders of magnitude near such planes). The incidence is locally
constant wherever V is twice differentiable, so this is the exact Hessian up to the O(h²)
difference error.

The qhull interior point is taken on the cone axis
(:func:`~rfp_sim.polytope.halfspaces.ray_interior_points`, no LP); where the ray gives none
(the apex is not interior: τ at a limit) :func:`~rfp_sim.polytope.volume.volume_gradient`
finds one by its Chebyshev LP and the Hessian is left zero. An empty, flat or unbounded
intersection has volume 0 and zero derivatives. The cone's rows are constants of the problem.
"""

from __future__ import annotations

from typing import NamedTuple

import casadi as cs
import numpy as np

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope.cone import Cone
from rfp_sim.polytope.halfspaces import ray_interior_points
from rfp_sim.polytope.volume import volume_gradient
from rfp_sim.polytope.volume_cells import HESSIAN_STEP, VolumeCells, cell_gradient, volume_cells


class NodeRows(NamedTuple):
    """The rows x(z) = (vec(A) column-major, b) (R,) of z = (q, τ) (P,), R = K (m + 1), and
    the chain rule (∂x/∂z)ᵀ w (P,) of a row gradient w (R,) (reverse mode: the Jacobian
    itself is never formed); the ``*_batch`` functions are the same mapped over the 2P'
    columns of the differences, P' the entries of z the rows depend on (``active``: not q_7
    and τ_7 of the LWR, whose EE lies on joint 7's axis)."""

    rows_fn: cs.Function
    chain_fn: cs.Function
    rows_batch: cs.Function
    chain_batch: cs.Function
    rows: int  # K
    dim: int  # m
    active: np.ndarray  # (P',) indices into z

    @classmethod
    def from_expressions(cls, z: cs.SX, A: cs.SX, b: cs.SX) -> NodeRows:
        """From the symbolic rows A (K, m), b (K,) of the symbol z (P,)."""
        x = cs.vertcat(cs.vec(A), b)
        w = cs.SX.sym("w", x.shape[0])
        rows_fn = cs.Function("node_rows", [z], [x])
        chain_fn = cs.Function("node_rows_vjp", [z, w], [cs.jtimes(x, z, w, True)])
        active = np.flatnonzero(cs.which_depends(x, z, 1, False))
        return cls(rows_fn, chain_fn, rows_fn.map(2 * len(active)),
                   chain_fn.map(2 * len(active)), int(A.shape[0]), int(A.shape[1]), active)

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A (..., K, m), b (..., K) of rows x (..., R)."""
        K, m = self.rows, self.dim
        A = x[..., :m * K].reshape(*x.shape[:-1], m, K)
        return np.swapaxes(A, -1, -2), x[..., m * K:]

    def grad_x(self, dV_dA: np.ndarray, dV_db: np.ndarray) -> np.ndarray:
        """∇_x V (..., R) of the node rows from dV_dA (..., K', m), dV_db (..., K'); rows
        beyond K (the cone's) are dropped."""
        K = self.rows
        flat_A = np.swapaxes(dV_dA[..., :K, :], -1, -2).reshape(*dV_db.shape[:-1], -1)
        return np.concatenate([flat_A, dV_db[..., :K]], axis=-1)


class NodeVolume:
    """V [N³], ∇_z V (P,) at one z, and the Hessian (P, P) on demand (the line search needs
    values only)."""

    def __init__(self, z: np.ndarray, rows: NodeRows, cone_rows: tuple[np.ndarray, np.ndarray],
                 cone: Cone) -> None:
        self.z, self.node_rows, self.cone_rows = z, rows, cone_rows
        x = np.asarray(rows.rows_fn(z)).ravel()  # (R,)
        A, b = rows.split(x)
        self.A, self.b = np.vstack([A, cone_rows[0]]), np.concatenate([b, cone_rows[1]])
        self.cells: VolumeCells | None = None
        self._hessian: np.ndarray | None = None
        self.volume = 0.0
        self.gradient = np.zeros(len(z))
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
        self.volume = volume
        self.gradient = np.asarray(rows.chain_fn(z, rows.grad_x(dV_dA, dV_db))).ravel()

    def hessian(self) -> np.ndarray:
        """∇²_z V (P, P) by central differences of ∇_z V with the cells fixed."""
        if self._hessian is not None:
            return self._hessian
        P = len(self.z)
        self._hessian = np.zeros((P, P))
        if self.cells is None:
            return self._hessian
        rows = self.node_rows
        index = rows.active  # (P',)
        n = len(index)
        step = HESSIAN_STEP * (1.0 + np.abs(self.z[index]))  # (P',)
        Z = np.tile(self.z[:, None], (1, 2 * n))  # (P, 2P'): +h_i e_i, then −h_i e_i
        Z[index, np.arange(n)] += step
        Z[index, n + np.arange(n)] -= step
        A, b = rows.split(np.asarray(rows.rows_batch(Z)).T)  # (2P', K, m), (2P', K)
        cone_A, cone_b = self.cone_rows
        A = np.concatenate([A, np.broadcast_to(cone_A, (2 * n, *cone_A.shape))], axis=1)
        b = np.concatenate([b, np.broadcast_to(cone_b, (2 * n, len(cone_b)))], axis=1)
        _, dV_dA, dV_db = cell_gradient(A, b, self.cells)
        grads = np.asarray(rows.chain_batch(Z, rows.grad_x(dV_dA, dV_db).T)).T  # (2P', P)
        block = ((grads[:n] - grads[n:]) / (2.0 * step[:, None]))[:, index]  # ∂²V/∂z_i∂z_j
        self._hessian[np.ix_(index, index)] = 0.5 * (block + block.T)
        return self._hessian
