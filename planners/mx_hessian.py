r"""The Lagrangian Hessian of an MX problem (g_F) assembled from an SX constraint part.

An objective through callbacks (g_F's volumes) makes the whole NLP MX. Left to itself, CasADi
then differentiates the constraints through the MX call of their SX function, which costs
more than the solve at N = 10. This module supplies IPOPT's ``hess_lag`` instead:

.. math::

    \nabla^2_{xx} L = \lambda_f \nabla^2 f(x) + \nabla^2_{xx} (\lambda_g^\top g(x))

with the objective's Hessian taken on its (small) MX graph and the constraints' in SX, the
same exact Hessian assembled cheaply (upper triangle, as IPOPT's interface expects).
"""

from __future__ import annotations

import casadi as cs


def mx_hessian_lagrangian(x_sx: cs.SX, g_sx: cs.SX, x_mx: cs.MX, f_mx: cs.MX) -> cs.Function:
    """``hess_lag`` (x, p, lam_f, lam_g) → triu ∇²L for the NLP (x_mx, f_mx, g_sx(x))."""
    lam_sx = cs.SX.sym("lam_g", g_sx.shape[0])
    hess_g = cs.Function("hess_g", [x_sx, lam_sx], [cs.hessian(cs.dot(lam_sx, g_sx), x_sx)[0]])
    lam_f, lam_g = cs.MX.sym("lam_f"), cs.MX.sym("lam_g", g_sx.shape[0])
    p = cs.MX.sym("p", 0, 1)
    hess = lam_f * cs.hessian(f_mx, x_mx)[0] + hess_g(x_mx, lam_g)
    return cs.Function("hess_lag", [x_mx, p, lam_f, lam_g], [cs.triu(hess)],
                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
