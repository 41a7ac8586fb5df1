r"""g_F's volumes V(z_k) of P'(q, τ) ∩ C_k at all nodes at once, z_k = (q_k, τ_k), with their
gradients and Hessians from one qhull call per node.

Each node's H-rep rows x(z) = (vec(A) column-major, b) come from one CasADi function of z
(:mod:`rfp_sim.polytope.symbolic_rows`), evaluated for all nodes together (``map``). One
``HalfspaceIntersection`` per node fixes its incidence (the **cells** of
:mod:`rfp_sim.polytope.volume_cells`); the nodes' cells are then joined into one set of
cells over the stacked rows of all nodes — the volume formula only couples rows that meet at
a vertex, so one batched :func:`~rfp_sim.polytope.volume_cells.cell_gradient` gives every
node's row gradient, and

.. math::

    \nabla_{z_k} V = \Big(\frac{\partial x}{\partial z}\Big)^{\!\top} \nabla_x V(z_k), \qquad
    \nabla^2_{z_k} V \, e_i \approx
    \frac{\nabla_z V(z_k + h_{ik} e_i) - \nabla_z V(z_k - h_{ik} e_i)}{2 h_{ik}}
    \quad \text{(cells fixed)}.

The nodes are independent, so the i-th difference of every node is taken in the same batch
(2P' batched gradients for all nodes, P' the entries of z the rows depend on), no further
qhull call. The differences are taken in z, not in the rows x: a perturbation of z moves the
rows the way the robot can, so structural degeneracies of the set stay as they are (the pinv
zonotope of the LWR has three coincident facet planes wherever three of its Jacobian columns
are coplanar, for every q); a perturbation of a single row breaks them, and differences in x
then give a Hessian that is not the one of V(z) (wrong by orders of magnitude near such
planes). The incidence is locally constant wherever V is twice differentiable, so this is the
exact Hessian up to the O(h²) difference error.

The qhull interior point is taken on the cone axis
(:func:`~rfp_sim.polytope.halfspaces.ray_interior_points`, no LP); where the ray gives none
(the apex is not interior: τ at a limit) :func:`~rfp_sim.polytope.volume.volume_gradient`
finds one by its Chebyshev LP and that node's Hessian is left zero, as it is where a
difference meets a singular vertex (nearly coincident planes). An empty, flat or
unbounded intersection has volume 0 and zero derivatives. The cones' rows are constants of
the problem.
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
    itself is never formed). ``active``: the P' entries of z the rows depend on (not q_7 and
    τ_7 of the LWR, whose EE lies on joint 7's axis)."""

    rows_fn: cs.Function
    chain_fn: cs.Function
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
        return cls(rows_fn, chain_fn, int(A.shape[0]), int(A.shape[1]), active)

    @property
    def size(self) -> int:
        """P, the entries of z."""
        return int(self.rows_fn.size1_in(0))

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


class NodeMaps(NamedTuple):
    """The rows and the chain rule of :class:`NodeRows` mapped over the nodes (``nodes``)
    and over the nodes × the 2P' differences of the Hessian (``differences``)."""

    rows_nodes: cs.Function
    chain_nodes: cs.Function
    rows_differences: cs.Function
    chain_differences: cs.Function

    @classmethod
    def build(cls, rows: NodeRows, nodes: int) -> NodeMaps:
        count = 2 * len(rows.active) * nodes
        return cls(rows.rows_fn.map(nodes), rows.chain_fn.map(nodes), rows.rows_fn.map(count),
                   rows.chain_fn.map(count))


def join_cells(cells: list[VolumeCells], rows_each: int) -> VolumeCells:
    """The cells of several nodes over their stacked rows (node j's rows at j·rows_each)."""
    vertex_offset = np.cumsum([0] + [len(c.vertex_rows) for c in cells[:-1]])
    return VolumeCells(
        np.concatenate([c.vertex_rows + j * rows_each for j, c in enumerate(cells)]),
        np.concatenate([c.triangles + vertex_offset[j] for j, c in enumerate(cells)]),
        np.concatenate([c.facet + j * rows_each for j, c in enumerate(cells)]))


class NodeVolumes:
    """Σ_k V(z_k) [N³], ∇V (P, nodes) at one Z = (z_1 … z_nodes) (P, nodes), and the
    Hessians (nodes, P, P) on demand (the line search needs values only)."""

    def __init__(self, Z: np.ndarray, rows: NodeRows, maps: NodeMaps,
                 cone_rows: tuple[np.ndarray, np.ndarray], cones: list[Cone]) -> None:
        """``cone_rows``: each node's cone rows, A (nodes, C, m) and b (nodes, C)."""
        self.Z, self.node_rows, self.maps = Z, rows, maps
        nodes = Z.shape[1]
        A, b = rows.split(np.asarray(maps.rows_nodes(Z)).T)  # (nodes, K, m), (nodes, K)
        self.A = np.concatenate([A, cone_rows[0]], axis=1)  # (nodes, K', m): the cones' last
        self.b = np.concatenate([b, cone_rows[1]], axis=1)
        axes = np.stack([c.axis for c in cones])  # (nodes, m)
        points, ok = _ray_points(self.A, self.b, axes)
        dV_dA, dV_db = np.zeros_like(self.A), np.zeros_like(self.b)
        volume, cells, self.cell_nodes = 0.0, [], []
        for k in range(nodes):
            try:
                if ok[k]:
                    cells.append(volume_cells(self.A[k], self.b[k], points[k]))
                    self.cell_nodes.append(k)
                else:  # apex not interior: the Chebyshev LP finds a point; no Hessian
                    grad = volume_gradient(self.A[k], self.b[k])
                    volume += grad.volume
                    dV_dA[k], dV_db[k] = grad.dV_dA, grad.dV_db
            except PolytopeError:  # unbounded / qhull failure at a wild iterate: nothing
                continue
        self.cells = join_cells(cells, self.A.shape[1]) if cells else None
        if self.cells is not None:
            sel = self.cell_nodes
            v, gA, gb = cell_gradient(self.A[sel].reshape(-1, rows.dim), self.b[sel].ravel(),
                                      self.cells)
            volume += float(v)
            dV_dA[sel] = gA.reshape(len(sel), -1, rows.dim)
            dV_db[sel] = gb.reshape(len(sel), -1)
        self.volume = volume
        self.gradient = np.asarray(maps.chain_nodes(Z, rows.grad_x(dV_dA, dV_db).T))  # (P, nodes)
        self._hessians: np.ndarray | None = None

    def hessians(self) -> np.ndarray:
        """∇²_z V(z_k) (nodes, P, P) by central differences of ∇_z V with the cells fixed."""
        if self._hessians is not None:
            return self._hessians
        rows, Z = self.node_rows, self.Z
        P, nodes = Z.shape
        self._hessians = np.zeros((nodes, P, P))
        if self.cells is None:
            return self._hessians
        index = rows.active  # (P',)
        n = len(index)
        step = HESSIAN_STEP * (1.0 + np.abs(Z[index]))  # (P', nodes)
        pert = np.tile(Z[:, :, None], (1, 1, 2 * n))  # (P, nodes, 2P'): +h_i e_i, then −h_i e_i
        pert[index, :, np.arange(n)] += step
        pert[index, :, n + np.arange(n)] -= step
        Zs = pert.reshape(P, -1)  # (P, nodes·2P'), node-major
        A, b = rows.split(np.asarray(self.maps.rows_differences(Zs)).T)  # (nodes·2P', K, m)
        sel, K = self.cell_nodes, rows.rows
        # the nodes' full rows at each difference: the perturbed K rows, then the cones'
        A_sel = np.repeat(self.A[sel][None], 2 * n, axis=0)  # (2P', S, K', m)
        b_sel = np.repeat(self.b[sel][None], 2 * n, axis=0)  # (2P', S, K')
        A_sel[:, :, :K] = A.reshape(nodes, 2 * n, K, rows.dim)[sel].swapaxes(0, 1)
        b_sel[:, :, :K] = b.reshape(nodes, 2 * n, K)[sel].swapaxes(0, 1)
        rows_each = A_sel.shape[2]
        with np.errstate(divide="ignore", invalid="ignore"):  # singular: handled below
            _, gA, gb = cell_gradient(A_sel.reshape(2 * n, -1, rows.dim),
                                      b_sel.reshape(2 * n, -1), self.cells)
        dV_dA = np.zeros((nodes, 2 * n, rows_each, rows.dim))
        dV_db = np.zeros((nodes, 2 * n, rows_each))
        dV_dA[sel] = gA.reshape(2 * n, len(sel), rows_each, rows.dim).swapaxes(0, 1)
        dV_db[sel] = gb.reshape(2 * n, len(sel), rows_each).swapaxes(0, 1)
        W = rows.grad_x(dV_dA, dV_db).reshape(nodes * 2 * n, -1).T  # (R, nodes·2P')
        grads = np.asarray(self.maps.chain_differences(Zs, W)).reshape(P, nodes, 2 * n)
        for k in sel:
            block = ((grads[index, k, :n] - grads[index, k, n:]) / (2.0 * step[:, k])).T
            if not np.all(np.isfinite(block)):  # a perturbed vertex's three rows became
                continue  # singular (nearly coincident planes): no Hessian, as for an LP node
            self._hessians[k][np.ix_(index, index)] = 0.5 * (block + block.T)
        return self._hessians


def _ray_points(A: np.ndarray, b: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interior points on each node's cone axis: A (nodes, K', m), axes (nodes, m); one
    batched call when the cone is the same at every node."""
    if np.all(axes == axes[0]):
        return ray_interior_points(A, b, axes[0])
    points, ok = np.zeros(axes.shape), np.zeros(len(axes), dtype=bool)
    for k in range(len(axes)):
        points[k], ok[k] = ray_interior_points(A[k], b[k], axes[k])
    return points, ok
