"""Zonotopes and their H-representation by hyperplane shifting (no vertices, no LP).

.. math::

    Z = \\{ c + \\textstyle\\sum_k \\lambda_k g_k : \\lambda_k \\in [-1, 1] \\}, \\qquad
    h_Z(u) = u \\cdot c + \\textstyle\\sum_k |u \\cdot g_k|

A full-dimensional zonotope in R³ has facet normals :math:`\\pm g_i \\times g_j` (non-parallel
pairs); in R² the normals are the perpendiculars of single generators. The offset of the row
with unit normal u is the support function :math:`h_Z(u)`.

Flat zonotopes (generator rank r < m) are handled in the eigenbasis of
:math:`\\sum_k g_k g_k^T`: there the last m − r coordinates of every generator are exactly
zero, the facets of Z inside its span come from the rank-r formula, and each null direction
e_j adds the two rows :math:`\\pm e_j \\cdot x \\le \\pm c_j`. So a flat Z gets radius
:math:`\\le 0` from :func:`~rfp_sim.polytope.ball.largest_ball`, never a spurious positive one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope._checks import finite_array
from rfp_sim.polytope.hpolytope import HPolytope

#: Singular values below ``RANK_RTOL`` × the largest are treated as zero.
RANK_RTOL = 1e-6
#: Candidate normals shorter than this × the product of their generators' norms are dropped.
PARALLEL_RTOL = 1e-12


class Halfspaces(NamedTuple):
    """Batched H-representation ``A f <= b``: A (..., K, m), b (..., K).

    Unused rows are all-zero (``0 <= 0``), so every point of a batch has the same K.
    """

    A: np.ndarray
    b: np.ndarray


class ZonotopeFrame(NamedTuple):
    """Batched zonotope in an orthonormal frame whose first ``rank`` axes span the generators.

    centre (..., m) and generators (..., n, m) in frame coordinates (generators exactly zero
    beyond ``rank``), rank (...,), basis (..., m, m) with the frame axes as world columns.
    """

    centre: np.ndarray
    generators: np.ndarray
    rank: np.ndarray
    basis: np.ndarray


def spectral_frame(gram: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigenvalues (..., m) descending, eigenvectors (..., m, m) and rank of a PSD Gram matrix."""
    eigenvalues, basis = np.linalg.eigh(gram)
    eigenvalues, basis = eigenvalues[..., ::-1], basis[..., ::-1]
    largest = eigenvalues[..., :1]  # (..., 1)
    rank = np.sum((eigenvalues > RANK_RTOL**2 * largest) & (largest > 0.0), axis=-1)
    return eigenvalues, basis, rank


def frame_from_world(centre: np.ndarray, generators: np.ndarray) -> ZonotopeFrame:
    """Frame from world centre (..., m) and generators (..., n, m) (eigenbasis of Σ g gᵀ)."""
    _, basis, rank = spectral_frame(np.swapaxes(generators, -1, -2) @ generators)
    in_span = np.arange(centre.shape[-1]) < rank[..., None]  # (..., m)
    gen = (generators @ basis) * in_span[..., None, :]  # (..., n, m) exact zeros off-span
    c = np.einsum("...i,...ij->...j", centre, basis)  # (..., m)
    return ZonotopeFrame(c, gen, rank, basis)


def _cross_pairs(gen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """g_i × g_j for i < j (..., P, 3) and the products of their norms (..., P)."""
    i, j = np.triu_indices(gen.shape[-2], k=1)
    a, b = gen[..., i, :], gen[..., j, :]  # (..., P, 3)
    cross = np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                      a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                      a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)
    norms = np.linalg.norm(gen, axis=-1)  # (..., n)
    return cross, norms[..., i] * norms[..., j]


def _perpendicular(vectors: np.ndarray) -> np.ndarray:
    """Rotate the first two coordinates by +90° (…, k, m); other coordinates zero."""
    out = np.zeros_like(vectors)
    out[..., 0], out[..., 1] = -vectors[..., 1], vectors[..., 0]
    return out


def _candidate_normals(gen: np.ndarray, rank: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit facet-normal candidates (..., C, m) in frame coordinates, validity (..., C).

    Invalid candidates are zero vectors. When every zonotope is full-dimensional only the
    rank-m family is built (the common, fast case).
    """
    m = gen.shape[-1]
    full_rank = m
    families = []  # (vectors (..., c, m), scale (..., c), rank the family is for)
    if m == 3:
        families.append((*_cross_pairs(gen), 3))
    families.append((_perpendicular(gen), np.linalg.norm(gen, axis=-1), 2))
    if np.all(rank == full_rank):
        families = families[:1]
    else:
        e1 = np.zeros((*gen.shape[:-2], 1, m))
        e1[..., 0, 0] = 1.0
        families.append((e1, np.ones(e1.shape[:-1]), 1))
    normals, valid = [], []
    for vectors, scale, family_rank in families:
        length = np.linalg.norm(vectors, axis=-1)  # (..., c)
        ok = (length > PARALLEL_RTOL * scale) & (rank[..., None] == family_rank)
        normals.append(vectors * (ok / np.where(ok, length, 1.0))[..., None])
        valid.append(ok)
    if not np.all(rank == full_rank):
        ok = np.arange(m) >= rank[..., None]  # null direction e_j is a row when j >= rank
        normals.append(np.eye(m) * ok[..., None])
        valid.append(ok)
    return np.concatenate(normals, axis=-2), np.concatenate(valid, axis=-1)


class SupportRows(NamedTuple):
    """Candidate unit normals u (..., C, m) in the frame, Σ|u·g| (..., C), u·c (..., C), valid."""

    normals: np.ndarray
    spread: np.ndarray
    shift: np.ndarray
    valid: np.ndarray


def support_rows(frame: ZonotopeFrame) -> SupportRows:
    """Facet normals and the support values of both signs.

    .. math:: h(\\pm u) = \\textstyle\\sum_k |u \\cdot g_k| \\pm u \\cdot c
    """
    normals, valid = _candidate_normals(frame.generators, frame.rank)  # (..., C, m)
    spread = np.sum(np.abs(normals @ np.swapaxes(frame.generators, -1, -2)), axis=-1)
    shift = np.einsum("...ci,...i->...c", normals, frame.centre)  # (..., C)
    return SupportRows(normals, spread, shift, valid)


def frame_halfspaces(frame: ZonotopeFrame) -> Halfspaces:
    """World H-rep of the rows ±u: A (..., 2C, m) unit normals (unused rows zero), b (..., 2C)."""
    rows = support_rows(frame)
    world = rows.normals @ np.swapaxes(frame.basis, -1, -2)  # (..., C, m)
    A = np.concatenate([world, -world], axis=-2)
    b = np.concatenate([rows.spread + rows.shift, rows.spread - rows.shift], axis=-1)
    return Halfspaces(A, b * np.concatenate([rows.valid, rows.valid], axis=-1))


def frame_ball(frame: ZonotopeFrame) -> tuple[np.ndarray, np.ndarray]:
    """Hyperplane-shifting radius (...,) and unit worst direction (..., m) in world coordinates.

    .. math::

        r = \\min_u \\min(h(u), h(-u))
          = \\min_u \\left(\\textstyle\\sum_k |u \\cdot g_k| - |u \\cdot c|\\right)
    """
    rows = support_rows(frame)
    value = np.where(rows.valid, rows.spread - np.abs(rows.shift), np.inf)  # (..., C)
    worst = np.argmin(value, axis=-1)  # (...,)
    radius = np.take_along_axis(value, worst[..., None], axis=-1)[..., 0]
    normal = np.take_along_axis(rows.normals, worst[..., None, None], axis=-2)[..., 0, :]
    sign = np.where(np.take_along_axis(rows.shift, worst[..., None], axis=-1) > 0.0, -1.0, 1.0)
    direction = np.einsum("...ij,...j->...i", frame.basis, sign * normal)
    return radius, direction * np.isfinite(radius)[..., None]


def zonotope_halfspaces(centre: np.ndarray, generators: np.ndarray) -> Halfspaces:
    """Hyperplane-shifting H-rep of batched world zonotopes; centre (..., m), gens (..., n, m)."""
    return frame_halfspaces(frame_from_world(centre, generators))


@dataclass(frozen=True, eq=False)
class Zonotope:
    """Centre ``centre`` (m,) [N] and generators ``generators`` (n, m) [N], one per row."""

    centre: np.ndarray
    generators: np.ndarray

    def __post_init__(self) -> None:
        centre = finite_array(self.centre, "centre", (1,)).copy()
        generators = finite_array(self.generators, "generators", (2,)).copy()
        if generators.shape[1] != centre.shape[0] or centre.shape[0] not in (2, 3):
            raise PolytopeError(f"generators must be (n, m) with m = len(centre) in (2, 3), got "
                                f"{generators.shape} and centre {centre.shape}")
        centre.setflags(write=False)
        generators.setflags(write=False)
        object.__setattr__(self, "centre", centre)
        object.__setattr__(self, "generators", generators)

    def support(self, directions: np.ndarray) -> np.ndarray:
        """Support function :math:`h_Z(u)` for directions (..., m) → (...)."""
        u = np.asarray(directions, dtype=float)
        return u @ self.centre + np.sum(np.abs(u @ self.generators.T), axis=-1)

    def box_vertices(self) -> np.ndarray:
        """All 2ⁿ points :math:`c + \\sum_k \\pm g_k` (2ⁿ, m), hull vertices among them."""
        n = self.generators.shape[0]
        signs = 1.0 - 2.0 * ((np.arange(2**n)[:, None] >> np.arange(n)) & 1)  # (2ⁿ, n)
        return self.centre + signs @ self.generators

    def to_hpolytope(self) -> HPolytope:
        """H-polytope by hyperplane shifting; unused candidate rows are dropped."""
        A, b = zonotope_halfspaces(self.centre, self.generators)  # (2C, m), (2C,)
        used = np.any(A != 0.0, axis=1)
        return HPolytope(A[used], b[used])
