r"""A positive-definite exact-Hessian model for ``sqpmethod`` + daqp (the active-set solver).

daqp solves *strictly convex* QPs only, but the Lagrangian Hessian
:math:`\nabla^2_{xx} L = \lambda_f \nabla^2 f + \sum_i \lambda_i \nabla^2 g_i` of this problem
is indefinite (it is positive definite at best on the null space of the active constraints).
CasADi's ``convexify_strategy="regularize"`` adds a Gershgorin shift, which is so large here
that the SQP converges linearly, and its eigenvalue strategies cannot be used: their dense
tridiagonalisation keeps the Householder coefficients in a fixed array of 100, and this
Hessian is one coupled block of 100–250 variables.

This module supplies ``hess_lag`` instead, an augmented Lagrangian on the active set:

.. math::

    H = \nabla^2_{xx} L + \rho \sum_{i \in \mathcal A}
        \frac{\nabla g_i \nabla g_i^\top}{\lVert \nabla g_i \rVert^2}
        + \rho \sum_{j \in \mathcal B} e_j e_j^\top + \delta I

with :math:`\mathcal A` the equality rows (dynamics defects, endpoints, board plane,
v_1 = v_M = 0) and the inequality rows whose multiplier is nonzero, and :math:`\mathcal B`
the variables at a bound. On the QP's feasible set those rows' steps are fixed
(:math:`A_E d = -c_E`; an active row or bound that stays active), so the added terms are
constants and the QP step is the Newton step of the true Lagrangian; they make H positive
definite wherever the reduced Hessian is, once ρ is large enough — :data:`RHO` (with 1e2 many
iterates needed δ > 0 and the SQP stalled). Normalising the rows keeps the QP well
conditioned: the rows' gradient norms differ widely (torque defects in N m against
kinematic rows), and unnormalised, a ρ large enough for every row made daqp fail.
:math:`\delta` is the smallest value, at least

.. math:: \delta_0 = c \, \lVert \nabla_x L(x, \lambda) \rVert_\infty
    \quad (c = :data:`PROXIMAL`; components of variables at a bound left out),

for which a sparse LDLᵀ factorisation (CasADi's ``ldl``, AMD ordering — no BLAS, whose
threads crawl on a loaded machine) of H + δI has a positive D (δ₀ · :data:`DELTA_GROWTH`:sup:`j`,
or 0 when :math:`\delta_0 \le` :data:`DELTA_MIN` and H is already positive definite). The
floor δ₀ is the regularised Newton step of Li, Fukushima, Qi and Yamashita (Comput. Optim.
Appl. 28, 2004): the trajectory has directions of almost zero curvature (the redundant arm's
self-motion changes Σ τᵀτ hardly at all), along which an undamped step is as long as the
gradient allows — of order one or more in the scaled variables, beyond the region where the
linearised constraints hold, so the ℓ1 line search fails and the SQP stalls (a fixed floor,
:data:`RETRY_DELTA_MIN`, converges only linearly). With δ ≥ c‖∇L‖ a step along such a
direction has length at most about 1/c,
while near a KKT point ∇L → 0, δ → 0 and the step becomes Newton's again. δ is chosen
afresh at every iterate: carrying the last δ over, as IPOPT does, kept a large δ from the
first iterations for dozens of iterations.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import casadi as cs
import numpy as np

from rfp_sim.planners.derivatives.lagrangian_hessian import objective_hessian

#: A CasADi SX or MX expression (the stubs type the two apart; g_F's cost is MX).
Symbolic = Any

#: Weight ρ of the active rows (each normalised to unit gradient norm) and bounds.
RHO = 1e4
DELTA_MIN, DELTA_MAX, DELTA_GROWTH = 1e-8, 1e10, 4.0
#: c of the floor δ ≥ c‖∇ₓL‖∞ (scaled problem): steps along flat directions ≲ 1/c; a larger c
#: damps more and converges more slowly.
PROXIMAL = 0.1
#: Smallest δ of the second attempt (:mod:`rfp_sim.planners.solve.single`): every step damped, none huge.
RETRY_DELTA_MIN = 1e-2
#: A row is active when its multiplier exceeds this; a variable when this close to a bound.
ACTIVE_TOL = 1e-9


@contextmanager
def _native_stderr_muted() -> Iterator[None]:
    """Send file descriptor 2 to /dev/null for the block (CasADi's C++ warnings go there, not
    to ``sys.stderr``); the block is a few microseconds of native code."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


class ConvexifiedHessian(cs.Callback):
    """``hess_lag`` for sqpmethod: (x, p, lam_f, lam_g) → H (nx, nx), sparse, PD.

    ``hess_g`` (x, lam_g) → ∇²(λᵀg) is the constraints' Hessian
    (:func:`rfp_sim.planners.derivatives.stage_hessian.constraint_hessian`); the objective's is taken on f.

    ``delta_history`` records δ at each call (for diagnostics).
    """

    def __init__(self, x: Symbolic, f: Symbolic, g: Symbolic, hess_g: cs.Function,
                 equality: np.ndarray, lbx: np.ndarray | None = None,
                 ubx: np.ndarray | None = None, rho: float = RHO,
                 proximal: float = PROXIMAL) -> None:
        cs.Callback.__init__(self)
        self.nx, self.ng = x.shape[0], g.shape[0]
        self.equality = np.asarray(equality, bool)
        self.lbx = np.full(self.nx, -np.inf) if lbx is None else np.asarray(lbx, float)
        self.ubx = np.full(self.nx, np.inf) if ubx is None else np.asarray(ubx, float)
        hess_f = objective_hessian(x, f)
        jac_fn = cs.Function("jac_g", [x], [cs.jacobian(g, x)])
        x_mx, lam_f = cs.MX.sym("x", self.nx), cs.MX.sym("lam_f")
        lam_g = cs.MX.sym("lam_g", self.ng)
        w_g, w_x = cs.MX.sym("w_g", self.ng), cs.MX.sym("w_x", self.nx)
        jac = jac_fn(x_mx)
        augmented = (lam_f * hess_f(x_mx) + hess_g(x_mx, lam_g)
                     + rho * cs.mtimes(jac.T, cs.mtimes(cs.diag(w_g), jac)) + rho * cs.diag(w_x))
        self._hess = cs.Function("hess_augmented", [x_mx, lam_f, lam_g, w_g, w_x], [augmented])
        self._row_norms2 = cs.Function("row_norms2", [x_mx], [cs.sum2(jac**2)])
        grad_f = cs.Function("grad_f", [x], [cs.gradient(f, x)])
        self._grad_lag = cs.Function("grad_lag", [x_mx, lam_f, lam_g],
                                     [lam_f * grad_f(x_mx) + cs.mtimes(jac.T, lam_g)])
        self.proximal = proximal
        self._sp = self._hess.sparsity_out(0)
        self._ldl = cs.Linsol("pd_test", "ldl", self._sp)
        self._eye = cs.DM.eye(self.nx)
        self.delta = 0.0
        self.delta_min = DELTA_MIN
        self.delta_history: list[float] = []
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
        return self._sp

    def _positive_definite(self, H: cs.DM) -> bool:
        if float(cs.mmin(cs.diag(H))) <= 0.0:  # necessary
            return False
        with _native_stderr_muted():  # a zero in D is an answer here, not a warning to print
            self._ldl.sfact(H)
            self._ldl.nfact(H)
        return self._ldl.neig(H) == 0 and self._ldl.rank(H) == self.nx

    def eval(self, arg: Sequence[cs.DM]) -> list[cs.DM]:
        x = np.asarray(arg[0]).ravel()
        lam_g = np.asarray(arg[3]).ravel()
        active = self.equality | (np.abs(lam_g) > ACTIVE_TOL)
        norms2 = np.asarray(self._row_norms2(x)).ravel()
        w_g = np.where(active, 1.0 / np.maximum(norms2, 1e-12), 0.0)  # unit-norm rows
        w_x = ((x <= self.lbx + ACTIVE_TOL) | (x >= self.ubx - ACTIVE_TOL)).astype(float)
        H = cs.DM(self._hess(x, arg[2], lam_g, w_g, w_x))
        grad = np.asarray(self._grad_lag(x, arg[2], lam_g)).ravel()  # (nx,)
        floor = max(self.delta_min, self.proximal * float(np.max(np.abs(grad[w_x == 0.0]),
                                                               initial=0.0)))
        delta = 0.0
        if floor > DELTA_MIN or not self._positive_definite(H):
            delta = floor
            while delta < DELTA_MAX and not self._positive_definite(H + delta * self._eye):
                delta *= DELTA_GROWTH
        self.delta = delta
        self.delta_history.append(delta)
        return [H + delta * self._eye if delta else H]
