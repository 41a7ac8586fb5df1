r"""The pinv ball without a pseudo-inverse: hyperplane shifting written in minors of J.

For a full-row-rank J (m, n) let :math:`A = (J J^T)^{-1}`, so the pinv generators are
:math:`g_k = A J_k r_k` (:math:`r_k = (\tau_{max,k} - \tau_{min,k})/2`, :math:`J_k` the k-th
column) and the centre is :math:`c = A J \delta` with :math:`\delta = \tau - \tau_{mid}`.
Because :math:`(A a) \times (A b) = \det(A)\, A^{-T} (a \times b)` (and, in the plane,
:math:`(A a)^\perp = \det(A)\, A^{-T} a^\perp`), every facet normal is

.. math::

    u_p = J J^T w_p, \qquad w_p = J_i \times J_j \;(m = 3), \qquad w_p = J_i^\perp \;(m = 2)

and its support values need no inverse at all, since :math:`u_p \cdot A x = w_p \cdot x`:

.. math::

    r = \min_p \frac{\sum_k r_k\, |w_p \cdot J_k| - |w_p \cdot J \delta|}
                   {\lVert J J^T w_p \rVert}

For m = 3, :math:`w_p \cdot J_k = \det[J_i, J_j, J_k]`. This is the same radius as
:func:`~rfp_sim.polytope.zonotope.frame_ball` (the tests hold them, and an LP, equal) at a
fraction of the cost, and it is better conditioned: no eigen-decomposition, no inverse.
Points whose :math:`J J^T` is near-singular are left to the spectral path (flag ``ok``).
"""

from __future__ import annotations

from functools import cache
from typing import NamedTuple

import numpy as np

from rfp_sim.polytope.zonotope import PARALLEL_RTOL

#: A point takes the minors path when det(J Jᵀ) > GRAM_RTOL · (trace(J Jᵀ)/m)^m.
GRAM_RTOL = 1e-9


class MinorsBall(NamedTuple):
    """Radius (M,) [N], unit worst direction (M, m), and which points were well-posed (M,)."""

    radius_n: np.ndarray
    direction: np.ndarray
    ok: np.ndarray


@cache
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The column pairs i < j (2, P) of n joints, P = n (n − 1) / 2, and the flat indices
    (4, 3, P) into a row-major J (3, n) of the factors of :math:`(J_i \times J_j)_c =
    J_{c+1,i} J_{c+2,j} - J_{c+2,i} J_{c+1,j}` (components cyclic)."""
    i, j = np.triu_indices(n, k=1)
    nxt, prv = np.array([1, 2, 0])[:, None], np.array([2, 0, 1])[:, None]
    cross = np.stack([nxt * n + i, prv * n + j, prv * n + i, nxt * n + j])  # (4, 3, P)
    return np.stack([i, j]), cross


def _norm(x: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis (einsum: faster than ``np.linalg.norm`` here)."""
    return np.sqrt(np.einsum("...i,...i->...", x, x))


def _facet_vectors(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """w_p (M, P, m) and the scale that decides whether w_p is a real facet (M, P)."""
    cols = J.swapaxes(-1, -2)  # (M, n, m)
    norms = _norm(cols)  # (M, n)
    if J.shape[-2] == 2:
        w = np.stack([-cols[..., 1], cols[..., 0]], axis=-1)  # (M, n, 2)
        return w, norms
    pairs, cross = _pairs(J.shape[-1])
    f = J.reshape(J.shape[0], -1)[:, cross]  # (M, 4, 3, P): the factors of every J_i × J_j
    w = f[:, 0] * f[:, 1] - f[:, 2] * f[:, 3]  # (M, 3, P)
    scale = norms[:, pairs]  # (M, 2, P): |J_i|, |J_j|
    return w.swapaxes(-1, -2), scale[:, 0] * scale[:, 1]


def well_posed_gram(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:math:`J J^T` (M, m, m) and whether it is safely invertible (M,): det(J Jᵀ) >
    ``GRAM_RTOL`` · (trace(J Jᵀ)/m)^m."""
    m = J.shape[-2]
    gram = J @ J.swapaxes(-1, -2)  # (M, m, m)
    scale = (gram.diagonal(axis1=-2, axis2=-1).sum(axis=-1) / m) ** m
    return gram, np.linalg.det(gram) > GRAM_RTOL * scale


class MinorsRows(NamedTuple):
    """Facet normals u_p = J Jᵀ w_p (M, P, m), Σ_k r_k|w_p·J_k| (M, P), w_p·Jδ (M, P), which
    pairs are facets (M, P), and which points were well-posed (M,).

    The rows are :math:`u_p \\cdot f \\le` ``spread + shift`` and
    :math:`-u_p \\cdot f \\le` ``spread - shift`` (u_p not normalised).
    """

    normals: np.ndarray
    spread: np.ndarray
    shift: np.ndarray
    facet: np.ndarray
    ok: np.ndarray


def minors_rows(J: np.ndarray, tau: np.ndarray, tau_min: np.ndarray,
                tau_max: np.ndarray) -> MinorsRows:
    """Batched pinv facet rows; J (M, m, n), tau (M, n), limits (n,). Inputs already validated."""
    gram, ok = well_posed_gram(J)  # (M, m, m), (M,)
    half_range = 0.5 * (tau_max - tau_min)  # (n,)
    delta = tau - 0.5 * (tau_max + tau_min)  # (M, n)
    w, w_scale = _facet_vectors(J)  # (M, P, m), (M, P)
    spread = np.abs(w @ J) @ half_range  # (M, P)
    shift = np.einsum("mpi,mi->mp", w, np.einsum("mij,mj->mi", J, delta))  # (M, P)
    u = w @ gram  # (M, P, m): JJᵀ w_p (gram is symmetric)
    return MinorsRows(u, spread, shift, _norm(w) > PARALLEL_RTOL * w_scale, ok)


def minors_ball(J: np.ndarray, tau: np.ndarray, tau_min: np.ndarray,
                tau_max: np.ndarray) -> MinorsBall:
    """Batched pinv ball; J (M, m, n), tau (M, n), limits (n,). Inputs already validated."""
    return rows_ball(minors_rows(J, tau, tau_min, tau_max))


def rows_ball(rows: MinorsRows) -> MinorsBall:
    """The pinv ball of facet rows already built (:func:`minors_rows`), so a caller that also
    needs the rows for a directional margin builds them once."""
    u, spread, shift, facet, ok = rows
    u_norm = _norm(u)  # (M, P)
    with np.errstate(divide="ignore", invalid="ignore"):
        value = np.where(facet, (spread - np.abs(shift)) / u_norm, np.inf)  # (M, P)
    points = np.arange(value.shape[0])
    worst = value.argmin(axis=-1)  # (M,)
    radius = value[points, worst]  # (M,)
    n_worst = u_norm[points, worst][:, None]  # (M, 1)
    sign = np.where(shift[points, worst] > 0.0, -1.0, 1.0)[:, None]  # (M, 1)
    direction = sign * u[points, worst] / np.where(n_worst > 0.0, n_worst, 1.0)  # (M, m)
    return MinorsBall(radius, direction, ok & np.isfinite(radius))
