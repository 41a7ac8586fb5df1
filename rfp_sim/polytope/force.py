"""Joint force, force and residual force polytopes (docs/design.md §3), both methods, batched.

Sign convention: f [N] is the force the environment exerts on the end-effector, so the joints
must supply :math:`\\tau - J^T f` and the residual torque box is
:math:`R(\\tau) = [\\tau_{min} - \\tau, \\tau_{max} - \\tau]`.

``exact`` — the admissible set, 2n rows (zero columns of J give rows ``0 <= b``):

.. math::

    \\mathcal{A}(q, \\tau) = \\{ f : \\tau_{min} \\le \\tau - J^T f \\le \\tau_{max} \\}
    = \\{ f : J^T f \\le \\tau - \\tau_{min},\\; -J^T f \\le \\tau_{max} - \\tau \\}

``pinv`` — the paper's eq. (2) with the Moore–Penrose pseudo-inverse, a zonotope:

.. math::

    P'_{pinv} = J^{+T}(\\tau - T), \\quad c = J^{+T}(\\tau - \\tau_{mid}), \\quad
    g_i = J^{+T} e_i \\, (\\tau_{max,i} - \\tau_{min,i}) / 2

Rank-deficient J: the exact set is unbounded along the null space of :math:`J^T` (its ball
radius stays finite); the pinv zonotope is flat (singular values below
``RANK_RTOL`` × the largest count as zero), so its radius is
``<= 0`` and its volume 0. The force polytope is the residual one at τ = 0.
"""

from __future__ import annotations

import numpy as np

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope._checks import (
    check_force,
    check_inputs,
    check_limits,
    check_method,
)
from rfp_sim.polytope.hpolytope import HPolytope
from rfp_sim.polytope.zonotope import (
    Halfspaces,
    Zonotope,
    ZonotopeFrame,
    frame_from_world,
    frame_halfspaces,
    spectral_frame,
)

#: Names accepted by ``method=``.
METHODS = ("exact", "pinv")


def joint_force_polytope(tau_min: np.ndarray, tau_max: np.ndarray) -> HPolytope:
    """Box :math:`\\tau_{min} \\le \\tau \\le \\tau_{max}` [N·m] in joint space (2n rows)."""
    lower, upper = check_limits(tau_min, tau_max, np.size(tau_min))
    n = lower.shape[0]
    return HPolytope(np.vstack([np.eye(n), -np.eye(n)]), np.concatenate([upper, -lower]))


def exact_halfspaces(J: np.ndarray, tau: np.ndarray, tau_min: np.ndarray,
                     tau_max: np.ndarray) -> Halfspaces:
    """Rows of the admissible set; J (..., m, n), tau (..., n) → A (..., 2n, m), b (..., 2n)."""
    Jt = J.swapaxes(-1, -2)  # (..., n, m)
    A = np.concatenate([Jt, -Jt], axis=-2)
    b = np.concatenate([tau - tau_min, tau_max - tau], axis=-1)
    return Halfspaces(A, b)


def pinv_frame(J: np.ndarray, tau: np.ndarray, tau_min: np.ndarray,
               tau_max: np.ndarray) -> ZonotopeFrame:
    """The pinv zonotope of each point in the eigenframe of :math:`J J^T` (batched).

    With :math:`J J^T = U \\Lambda U^T`, :math:`J^{+} U = J^T U \\Lambda^{+}`, so in frame
    coordinates :math:`g_k = w_k (J^T U \\Lambda^{+})_{k,:}` and
    :math:`c = (\\tau - \\tau_{mid})^T J^T U \\Lambda^{+}`. One 3×3 eigendecomposition per
    point; the relative error grows like eps·cond(J)². A zero-width joint
    (``tau_min == tau_max``) can shrink the span, so then the frame is rebuilt from the world
    generators.
    """
    eigenvalues, basis, rank = spectral_frame(J @ np.swapaxes(J, -1, -2))  # (..., m), (..., m, m)
    in_span = np.arange(J.shape[-2]) < rank[..., None]
    inverse = np.where(in_span, 1.0 / np.where(in_span, eigenvalues, 1.0), 0.0)  # Λ⁺ (..., m)
    pinv_u = (np.swapaxes(J, -1, -2) @ basis) * inverse[..., None, :]  # J⁺U (..., n, m)
    half_width = 0.5 * (tau_max - tau_min)  # (n,)
    generators = pinv_u * half_width[:, None]  # (..., n, m)
    centre = np.einsum("...n,...nm->...m", tau - 0.5 * (tau_max + tau_min), pinv_u)
    if np.all(half_width > 0.0):
        return ZonotopeFrame(centre, generators, rank, basis)
    to_world = np.swapaxes(basis, -1, -2)
    return frame_from_world(np.einsum("...i,...ij->...j", centre, to_world), generators @ to_world)


def _require_single(J: np.ndarray, name: str) -> None:
    """Refuse batched input where a single polytope value is returned."""
    if np.ndim(J) != 2:
        raise PolytopeError(f"{name} takes one Jacobian J (m, n), got shape {np.shape(J)}; "
                            "use residual_halfspaces for batches")


def residual_zonotope(J: np.ndarray, tau: np.ndarray | None, tau_min: np.ndarray,
                      tau_max: np.ndarray) -> Zonotope:
    """The pinv residual force polytope as a :class:`Zonotope`; J (m, n), tau (n,)."""
    jacobian, torque, lower, upper = check_inputs(J, tau, tau_min, tau_max)
    _require_single(jacobian, "residual_zonotope")
    frame = pinv_frame(jacobian, torque, lower, upper)
    to_world = frame.basis.T  # (m, m)
    return Zonotope(frame.centre @ to_world, frame.generators @ to_world)


def residual_halfspaces(J: np.ndarray, tau: np.ndarray | None, tau_min: np.ndarray,
                        tau_max: np.ndarray, method: str = "exact") -> Halfspaces:
    """Batched H-rep: J (M, m, n) or (m, n), tau (M, n) or (n,) → A (..., K, m), b (..., K).

    ``exact`` gives K = 2n rows; ``pinv`` the hyperplane-shifting rows of
    :func:`~rfp_sim.polytope.zonotope.zonotope_halfspaces` (unit normals, unused rows zero).
    """
    check_method(method, METHODS)
    jacobian, torque, lower, upper = check_inputs(J, tau, tau_min, tau_max)
    if method == "exact":
        return exact_halfspaces(jacobian, torque, lower, upper)
    return frame_halfspaces(pinv_frame(jacobian, torque, lower, upper))


def residual_force_polytope(J: np.ndarray, tau: np.ndarray | None, tau_min: np.ndarray,
                            tau_max: np.ndarray, method: str = "exact") -> HPolytope:
    """Residual force polytope P'(q, τ) [N] as an :class:`HPolytope`; J (m, n), tau (n,)."""
    check_method(method, METHODS)
    _require_single(J, "residual_force_polytope")
    if method == "pinv":
        return residual_zonotope(J, tau, tau_min, tau_max).to_hpolytope()
    return HPolytope(*residual_halfspaces(J, tau, tau_min, tau_max, "exact"))


def force_polytope(J: np.ndarray, tau_min: np.ndarray, tau_max: np.ndarray,
                   method: str = "exact") -> HPolytope:
    """Force polytope P(q) [N]: the residual polytope at τ = 0."""
    return residual_force_polytope(J, None, tau_min, tau_max, method)


def admissible(J: np.ndarray, tau: np.ndarray | None, tau_min: np.ndarray, tau_max: np.ndarray,
               force: np.ndarray, tol: float = 1e-9) -> bool | np.ndarray:
    """Whether the joints can balance ``force`` [N] without leaving their limits.

    .. math:: \\tau_{min} \\le \\tau - J^T f \\le \\tau_{max}

    J (m, n), tau (n,), force (m,) → bool; J (M, m, n), tau (M, n), force (M, m) → (M,) bool.
    ``tol`` [N·m] is the slack allowed on each limit.
    """
    jacobian, torque, lower, upper = check_inputs(J, tau, tau_min, tau_max)
    return admissible_unchecked(jacobian, torque, lower, upper, check_force(force, jacobian), tol)


def admissible_unchecked(J: np.ndarray, tau: np.ndarray, tau_min: np.ndarray,
                         tau_max: np.ndarray, force: np.ndarray, tol: float) -> bool | np.ndarray:
    """:func:`admissible` of inputs already validated (``check_inputs``, ``check_force``)."""
    needed = tau - (force[..., None, :] @ J)[..., 0, :]  # τ − Jᵀf (..., n)
    ok = ((needed >= tau_min - tol) & (needed <= tau_max + tol)).all(axis=-1)
    return bool(ok) if J.ndim == 2 else ok
