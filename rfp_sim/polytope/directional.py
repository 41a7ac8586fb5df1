"""Directional margin: how far the admissible set reaches along a given force direction.

For an H-rep :math:`\\{ f : a_i \\cdot f \\le b_i \\}` and a unit direction
:math:`\\hat u = u / \\lVert u \\rVert` the ray :math:`s \\hat u` leaves the set at

.. math:: s^* = \\min_{i \\,:\\, a_i \\cdot \\hat u > 0} \\frac{b_i}{a_i \\cdot \\hat u}

the largest magnitude [N] of a force along :math:`\\hat u` that stays admissible: the set
holds :math:`s \\hat u` for all :math:`0 \\le s \\le s^*` (the radial function of the set, or
the LP :math:`\\max s` s.t. :math:`s \\hat u \\in P`). It is not the support function
:math:`h(\\hat u) = \\max_{f \\in P} \\hat u \\cdot f`, which is larger unless the exit facet
is normal to :math:`\\hat u`. Its minimum over all directions is the largest-ball radius of
:func:`~rfp_sim.polytope.ball.largest_ball`, so it is never below that radius.

Rows that do not bound the ray (:math:`a_i \\cdot \\hat u \\le 0` up to rounding, or
negligible rows in the sense of :func:`~rfp_sim.polytope.halfspaces.row_norms`) are ignored
when :math:`b_i \\ge 0` and give ``-inf`` when :math:`b_i < 0`; a violated row that does
bound the ray gives its negative :math:`b_i / a_i \\cdot \\hat u`. So ``s* <= 0`` exactly
when the origin is outside the set (τ beyond its limits: no segment from the origin along
:math:`\\hat u` is admissible), like the ball radius, and ``s* = +inf`` when the set is
unbounded along :math:`\\hat u`.

``exact`` uses the 2n rows of the admissible set; ``pinv`` the zonotope's facet rows from
generator pairs, written in minors of J as for the pinv ball
(:func:`~rfp_sim.polytope.pinv_ball.minors_rows`), with the spectral rows of
:func:`~rfp_sim.polytope.zonotope.frame_halfspaces` where :math:`J J^T` is near-singular.
"""

from __future__ import annotations

import numpy as np

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope._checks import check_force, check_inputs, check_method
from rfp_sim.polytope.force import METHODS, exact_halfspaces, pinv_frame
from rfp_sim.polytope.halfspaces import ZERO_ROW_RTOL, row_norms
from rfp_sim.polytope.pinv_ball import MinorsRows, minors_rows
from rfp_sim.polytope.zonotope import frame_halfspaces


def ray_exit(A: np.ndarray, b: np.ndarray, used: np.ndarray, u: np.ndarray) -> np.ndarray:
    """:math:`\\min_i b_i / (a_i \\cdot \\hat u)^+`; A (K, R, m), b and used (K, R), u (K, m).

    A row opens along :math:`\\hat u` when :math:`a_i \\cdot \\hat u >` ``ZERO_ROW_RTOL``
    :math:`\\lVert a_i \\rVert` (so the null rows of a flat zonotope, met at a rounding-level
    angle by an in-plane direction, do not cut it); rows that are not ``used`` or do not open
    give +inf for :math:`b_i \\ge 0` and -inf for :math:`b_i < 0`. → (K,).
    """
    slope = np.einsum("kri,ki->kr", A, u)  # (K, R)
    bounds = used & (slope > ZERO_ROW_RTOL * np.linalg.norm(A, axis=-1))
    with np.errstate(divide="ignore", invalid="ignore"):
        value = np.where(bounds, b / np.where(bounds, slope, 1.0),
                         np.where(b < 0.0, -np.inf, np.inf))  # (K, R)
    return np.min(value, axis=-1) if value.shape[-1] else np.full(value.shape[:-1], np.inf)


def unit_direction(direction: np.ndarray) -> np.ndarray:
    """``direction`` / ‖direction‖ per row, defined for every row with a nonzero entry: the row
    is first divided by its largest magnitude, so a force whose squares underflow (the far
    tail of a Gaussian impulse, 1e-162 N) still has its direction."""
    peak = np.max(np.abs(direction), axis=-1, keepdims=True)  # (..., 1)
    zero = np.flatnonzero(peak[..., 0].reshape(-1) == 0.0)
    if zero.size:
        raise PolytopeError(f"direction must be nonzero; zero at rows {zero[:10].tolist()} — "
                            "mask the steps without a force before calling directional_margin")
    scaled = direction / peak
    return scaled / np.linalg.norm(scaled, axis=-1, keepdims=True)


def pinv_exit(J: np.ndarray, tau: np.ndarray, lower: np.ndarray, upper: np.ndarray,
              u: np.ndarray, rows: MinorsRows | None = None) -> np.ndarray:
    """Batched pinv exit distance; J (M, m, n), tau (M, n), u (M, m) unit → (M,); ``rows``
    the points' :func:`~rfp_sim.polytope.pinv_ball.minors_rows` if already built.

    Each facet pair ±u_p is one :func:`ray_exit` pair of rows written out: the row with
    sign(u_p · û) bounds the ray, the other only matters when its offset is negative.
    """
    if rows is None:
        rows = minors_rows(J, tau, lower, upper)
    d = (rows.normals @ u[:, :, None])[..., 0]  # (M, P): u_p · û
    opens = np.abs(d) > ZERO_ROW_RTOL * np.sqrt(np.sum(rows.normals**2, axis=-1))
    sign = np.sign(d)
    with np.errstate(divide="ignore", invalid="ignore"):
        exit_p = np.where(opens, (rows.spread + sign * rows.shift) / np.abs(d), np.inf)
    behind = np.where(opens, rows.spread - sign * rows.shift,
                      rows.spread - np.abs(rows.shift))  # offset of the non-bounding row(s)
    value = np.where(rows.facet, np.where(behind < 0.0, -np.inf, exit_p), np.inf)
    value = np.min(value, axis=-1) if value.shape[-1] else np.full(len(J), np.inf)
    if not np.all(rows.ok):  # near-singular J Jᵀ: the spectral rows handle flat zonotopes
        bad = ~rows.ok
        A_bad, b_bad = frame_halfspaces(pinv_frame(J[bad], tau[bad], lower, upper))
        value[bad] = ray_exit(A_bad, b_bad, row_norms(A_bad)[1], u[bad])
    return value


def directional_margin(J: np.ndarray, tau: np.ndarray | None, tau_min: np.ndarray,
                       tau_max: np.ndarray, direction: np.ndarray,
                       method: str = "exact") -> float | np.ndarray:
    """Largest admissible force magnitude [N] along ``direction`` (see the module docstring).

    J (m, n), tau (n,), direction (m,) → float; J (K, m, n), tau (K, n), direction (K, m) →
    (K,). ``direction`` need not be unit but must be nonzero; ``tau=None`` means τ = 0.
    """
    check_method(method, METHODS)
    jacobian, torque, lower, upper = check_inputs(J, tau, tau_min, tau_max)
    u = unit_direction(check_force(direction, jacobian))
    single = jacobian.ndim == 2
    batch_j = jacobian.reshape(-1, *jacobian.shape[-2:])  # (K, m, n)
    batch_tau = torque.reshape(batch_j.shape[0], -1)  # (K, n)
    batch_u = u.reshape(batch_j.shape[0], -1)  # (K, m)
    if method == "exact":
        A, b = exact_halfspaces(batch_j, batch_tau, lower, upper)  # (K, 2n, m), (K, 2n)
        value = ray_exit(A, b, row_norms(A)[1], batch_u)
    else:
        value = pinv_exit(batch_j, batch_tau, lower, upper, batch_u)
    return float(value[0]) if single else value
