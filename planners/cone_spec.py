r"""The cone of expected forces of g_F: one direction, or one per node (a time-varying C(t_k)).

A direction is either a horizontal angle naming the side a push comes *from*
(:func:`rfp_sim.disturbance.directions.force_direction_from_angle`, 0° = from the front, force
along −x) or
a 3-D **force vector** (no sign flip; e.g. (0, 0, −1) for a load pressing down). With
``vectors`` of length M the cone at node k is :math:`C(t_k)` around the k-th vector;
:func:`swept_vectors` builds such a list from a start and an end vector,

.. math:: d_k = \frac{(1 - s_k)\, d_0 + s_k\, d_1}{\lVert (1 - s_k)\, d_0 + s_k\, d_1 \rVert},
          \qquad s_k = \frac{k}{M - 1}.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rfp_sim.disturbance.directions import force_direction_from_angle
from rfp_sim.errors import RfpSimError
from rfp_sim.polytope.cone import Cone


class ConeError(RfpSimError):
    """A cone of expected forces that cannot be built (bad angle, vector or count)."""


Vectors = tuple[tuple[float, float, float], ...]


def unit_rows(vectors: object) -> Vectors:
    """One (3,) force vector or (K, 3) of them as K unit rows (empty for None or ())."""
    if vectors is None:
        return ()
    arr = np.asarray(vectors, dtype=float)
    arr = arr.reshape(1, -1) if arr.ndim == 1 and arr.size else arr
    if arr.size == 0:
        return ()
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ConeError(f"cone vectors must be one (x, y, z) force vector or a list of them, "
                        f"got shape {arr.shape}")
    norms = np.linalg.norm(arr, axis=1)
    if not np.all(np.isfinite(arr)) or np.any(norms < 1e-12):
        raise ConeError("cone vectors must be finite and nonzero")
    return tuple((float(x), float(y), float(z)) for x, y, z in arr / norms[:, None])


@dataclass(frozen=True)
class ConeSpec:
    """Half-angle [deg], number of planes k (inscribed) and the axis: ``vectors`` (unit force
    vectors, one for all nodes or one per node) or, when empty, a push *from*
    ``direction_deg``."""

    direction_deg: float = 0.0
    half_angle_deg: float = 30.0
    planes: int = 8
    vectors: Vectors = ()

    def __post_init__(self) -> None:
        if not np.isfinite(self.direction_deg):
            raise ConeError(f"cone direction must be finite, got {self.direction_deg!r}")
        if not 0.0 < self.half_angle_deg < 90.0:
            raise ConeError(f"cone half-angle must lie in (0, 90) deg, got "
                            f"{self.half_angle_deg!r}")
        if int(self.planes) < 3:
            raise ConeError(f"cone needs at least 3 planes, got {self.planes!r}")
        object.__setattr__(self, "vectors", unit_rows(self.vectors))

    def axes(self, num_points: int) -> np.ndarray:
        """Unit force directions (M, 3), one per node."""
        if not self.vectors:
            return np.tile(force_direction_from_angle(self.direction_deg), (num_points, 1))
        vectors = np.asarray(self.vectors)
        if len(vectors) == 1:
            return np.tile(vectors[0], (num_points, 1))
        if len(vectors) != num_points:
            raise ConeError(f"a time-varying cone needs one vector per node: {num_points} "
                            f"for this plan, got {len(vectors)}")
        return vectors

    def cones(self, num_points: int) -> list[Cone]:
        """The polyhedral cone C(t_k) of each node."""
        return [Cone.from_vector(axis, self.half_angle_deg, int(self.planes))
                for axis in self.axes(num_points)]


def swept_vectors(start: Sequence[float], end: Sequence[float], num_points: int) -> Vectors:
    """M unit vectors from ``start`` to ``end`` (normalised linear interpolation)."""
    d0, d1 = (np.asarray(v, dtype=float) for v in unit_rows([start, end]))
    s = np.linspace(0.0, 1.0, num_points)[:, None]
    path = (1.0 - s) * d0 + s * d1
    if np.min(np.linalg.norm(path, axis=1)) < 1e-6:
        raise ConeError("start and end cone vectors are opposite: the sweep between them "
                        "passes through zero; give an intermediate direction with a file")
    return unit_rows(path)
