"""Horizontal directions: the one place that turns an angle into a force direction.

Angles are measured about +z in the world frame: 0° = +x (the front of the robot), 90° = +y
(its left), 180° the back, 270° the right.

**Reading used everywhere in rfp-sim** (paper Fig. 5): an angle names the side a push comes
*from*. A force "from the front" (0°) is exerted by something standing in front of the robot,
so its vector points along −x:

.. math::

    \\hat f(\\theta) = -(\\cos\\theta, \\sin\\theta, 0)

A direction given as a *vector* is the force vector itself (no sign flip).
"""

from __future__ import annotations

import numpy as np

from rfp_sim.errors import RfpSimError


def force_direction_from_angle(angle_deg: float, dim: int = 3) -> np.ndarray:
    """Unit force vector of a push coming from the side at ``angle_deg`` [deg].

    ``dim`` = 3 returns (3,) with zero z; ``dim`` = 2 returns (2,) for planar task spaces.
    """
    if not np.isfinite(angle_deg):
        raise RfpSimError(f"direction angle must be finite, got {angle_deg!r}")
    if dim not in (2, 3):
        raise RfpSimError(f"task-space dimension must be 2 or 3, got {dim}")
    theta = np.deg2rad(angle_deg)
    u = -np.array([np.cos(theta), np.sin(theta), 0.0])
    return u[:dim]


def unit_vector(vector: np.ndarray | list[float], name: str = "direction") -> np.ndarray:
    """Normalise ``vector``; raises if it is zero or not finite."""
    v = np.asarray(vector, dtype=float).reshape(-1)
    norm = float(np.linalg.norm(v))
    if not np.all(np.isfinite(v)) or norm == 0.0:
        raise RfpSimError(f"{name} must be a finite nonzero vector, got {v.tolist()}")
    return v / norm
