r"""A positive-definite exact-Hessian model for ``sqpmethod`` + daqp (the active-set solver).

daqp solves *strictly convex* QPs only, but the Lagrangian Hessian
:math:`\nabla^2_{xx} L = \lambda_f \nabla^2 f + \sum_i \lambda_i \nabla^2 g_i` of this problem
is indefinite (it is positive definite only on the null space of the constraint Jacobian).
CasADi's ``convexify_strategy="regularize"`` adds a Gershgorin shift, which is so large here
that the SQP converges linearly (thousands of iterations), and its eigenvalue strategies abort.

This module supplies ``hess_lag`` instead, the classical augmented-Lagrangian fix:

.. math::

    H = \nabla^2_{xx} L + \rho A_E^\top A_E + \delta I

with :math:`A_E` the Jacobian of the equality rows (Euler defects, endpoints, board plane,
v_1 = v_M = 0). On the QP's feasible set :math:`A_E d = -c_E`, so the added
:math:`\tfrac12 \rho \lVert A_E d \rVert^2` is a constant and the QP step is the Newton step of
the true Lagrangian; :math:`\rho A_E^\top A_E` makes H positive definite wherever the reduced
Hessian is. :math:`\delta` (0, else 1e-8 growing ×10) is added only until a Cholesky
factorisation succeeds, like IPOPT's inertia correction; near a local solution it is 0 and the
SQP converges superlinearly.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as cs
import numpy as np

#: Weight ρ of the equality-row term (the rows and the variables are O(1) after scaling).
RHO = 100.0
DELTA_MIN, DELTA_MAX = 1e-8, 1e8


class ConvexifiedHessian(cs.Callback):
    """``hess_lag`` for sqpmethod: (x, p, lam_f, lam_g) → H (nx, nx), dense, PD."""

    def __init__(self, x: cs.SX, f: cs.SX, g: cs.SX, equality: np.ndarray) -> None:
        cs.Callback.__init__(self)
        self.nx, self.ng = x.shape[0], g.shape[0]
        lam_f, lam_g = cs.SX.sym("lam_f"), cs.SX.sym("lam_g", self.ng)
        lagrangian = lam_f * f + cs.dot(lam_g, g)
        hess = cs.hessian(lagrangian, x)[0]
        eq_rows = g[np.flatnonzero(equality).tolist()]
        self._hess = cs.Function("hess_exact", [x, lam_f, lam_g], [hess])
        self._jac_eq = cs.Function("jac_eq", [x], [cs.jacobian(eq_rows, x)])
        self.delta = 0.0
        self.construct("convexified_hessian", {})

    def get_n_in(self) -> int:
        return 4

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ("x", "p", "lam_f", "lam_g")[i]

    def get_name_out(self, i: int) -> str:
        return "hess_gamma_x_x"

    def get_sparsity_in(self, i: int) -> cs.Sparsity:
        return [cs.Sparsity.dense(self.nx), cs.Sparsity(0, 1), cs.Sparsity.dense(1),
                cs.Sparsity.dense(self.ng)][i]

    def get_sparsity_out(self, i: int) -> cs.Sparsity:
        return cs.Sparsity.dense(self.nx, self.nx)

    def eval(self, arg: Sequence[cs.DM]) -> list:
        x, lam_f, lam_g = arg[0], arg[2], arg[3]
        H = np.asarray(cs.DM(self._hess(x, lam_f, lam_g)))  # (nx, nx)
        A = np.asarray(cs.DM(self._jac_eq(x)))  # (n_eq, nx)
        H = 0.5 * (H + H.T) + RHO * A.T @ A
        delta = 0.0
        eye = np.eye(self.nx)
        while True:
            try:
                np.linalg.cholesky(H + delta * eye)
                break
            except np.linalg.LinAlgError:
                delta = DELTA_MIN if delta == 0.0 else delta * 10.0
                if delta > DELTA_MAX:
                    break
        self.delta = delta
        return [cs.DM(H + delta * eye)]
