"""Cone of expected forces (paper §5.2): apex at the end-effector, polyhedral approximation.

A circular cone with unit axis d and half-angle α is replaced by k planes through the apex.
Default ``k = 8``, **inscribed**: the k edges lie on the circular cone,

.. math::

    e_j = \\cos\\alpha_e \\, d + \\sin\\alpha_e (\\cos\\varphi_j \\, p + \\sin\\varphi_j \\, q),
    \\quad \\varphi_j = 2\\pi j / k, \\quad n_j \\propto e_j \\times e_{j+1}

with α_e = α, so the polyhedral cone is a subset of the circular one (never credits a force
outside it). ``circumscribed=True`` instead uses :math:`\\tan\\alpha_e = \\tan\\alpha/\\cos(\\pi/k)`
so that the planes are tangent to the circular cone. For m = 2 the cone is the exact wedge of
two planes (k is 2). Rows are :math:`n_j \\cdot f \\le 0` with unit outward :math:`n_j`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rfp_sim.disturbance.directions import force_direction_from_angle, unit_vector
from rfp_sim.errors import PolytopeError, RfpSimError
from rfp_sim.polytope.hpolytope import HPolytope

#: Number of planes of a 3-D cone unless given.
DEFAULT_PLANES = 8


@dataclass(frozen=True, eq=False)
class Cone:
    """Cone with apex at the origin: unit ``axis`` (m,), ``half_angle_rad`` in (0, π/2)."""

    axis: np.ndarray
    half_angle_rad: float
    k: int = DEFAULT_PLANES
    circumscribed: bool = False

    def __post_init__(self) -> None:
        try:
            axis = unit_vector(self.axis, "cone axis")
        except RfpSimError as e:
            raise PolytopeError(str(e)) from e
        if axis.shape[0] not in (2, 3):
            raise PolytopeError(f"cone axis must have 2 or 3 entries, got {axis.shape[0]}")
        half_angle = float(self.half_angle_rad)
        if not 0.0 < half_angle < 0.5 * np.pi:
            raise PolytopeError(f"half_angle_rad must lie in (0, π/2), got {self.half_angle_rad}")
        k = 2 if axis.shape[0] == 2 else int(self.k)
        if k < 3 and axis.shape[0] == 3:
            raise PolytopeError(f"a 3-D cone needs k >= 3 planes, got {self.k}")
        axis.setflags(write=False)
        object.__setattr__(self, "axis", axis)
        object.__setattr__(self, "half_angle_rad", half_angle)
        object.__setattr__(self, "k", k)

    @classmethod
    def from_vector(cls, vector: np.ndarray, half_angle_deg: float, k: int = DEFAULT_PLANES,
                    circumscribed: bool = False) -> Cone:
        """Cone around the force vector ``vector`` (no sign flip), half-angle in [deg]."""
        return cls(np.asarray(vector, dtype=float), np.deg2rad(half_angle_deg), k, circumscribed)

    @classmethod
    def from_angle(cls, direction_deg: float, half_angle_deg: float, k: int = DEFAULT_PLANES,
                   dim: int = 3, circumscribed: bool = False) -> Cone:
        """Cone around a push coming *from* the horizontal angle ``direction_deg`` [deg].

        The axis is :func:`rfp_sim.disturbance.directions.force_direction_from_angle`, e.g. 0° →
        (−1, 0, 0).
        """
        try:
            axis = force_direction_from_angle(direction_deg, dim)
        except RfpSimError as e:
            raise PolytopeError(str(e)) from e
        return cls(axis, np.deg2rad(half_angle_deg), k, circumscribed)

    @property
    def dim(self) -> int:
        """Task-space dimension m."""
        return self.axis.shape[0]

    def edge_half_angle(self) -> float:
        """Half-angle α_e [rad] of the edges (α inscribed, larger if circumscribed)."""
        if not self.circumscribed:
            return self.half_angle_rad
        return float(np.arctan(np.tan(self.half_angle_rad) / np.cos(np.pi / self.k)))

    def edges(self) -> np.ndarray:
        """Unit edge directions (k, m), counter-clockwise about the axis."""
        d = self.axis
        alpha = self.edge_half_angle()
        if self.dim == 2:
            side = np.array([-d[1], d[0]])
            return np.array([np.cos(alpha) * d - np.sin(alpha) * side,
                             np.cos(alpha) * d + np.sin(alpha) * side])
        helper = np.eye(3)[np.argmin(np.abs(d))]
        p = np.cross(d, helper)
        p /= np.linalg.norm(p)
        q = np.cross(d, p)
        phi = 2.0 * np.pi * np.arange(self.k) / self.k  # (k,)
        ring = np.cos(phi)[:, None] * p + np.sin(phi)[:, None] * q  # (k, 3)
        return np.cos(alpha) * d + np.sin(alpha) * ring

    def halfspaces(self) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``A f <= 0``: A (k, m) unit outward normals, b zeros (k,)."""
        e = self.edges()
        if self.dim == 2:
            normals = np.array([[e[0, 1], -e[0, 0]], [-e[1, 1], e[1, 0]]])
        else:
            normals = np.cross(e, np.roll(e, -1, axis=0))  # (k, 3)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        normals *= -np.sign(normals @ self.axis)[:, None]  # outward: n · d < 0
        return normals, np.zeros(len(normals))

    def to_hpolytope(self) -> HPolytope:
        """The (unbounded) cone as an H-polytope value."""
        return HPolytope(*self.halfspaces())


def cone_intersection(polytope: HPolytope, cone: Cone) -> HPolytope:
    """:math:`P \\cap C` by stacking H-representations."""
    if polytope.dim != cone.dim:
        raise PolytopeError(f"polytope has dimension {polytope.dim}, cone {cone.dim}")
    return polytope.intersect(cone.to_hpolytope())
