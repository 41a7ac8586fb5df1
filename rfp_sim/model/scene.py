"""Scene parts composed around a robot: the whiteboard rectangle R and the EE payload.

Both are plain frozen dataclasses; :func:`add_whiteboard` and :func:`add_payload` add them to a
``dm_control.mjcf`` model (:func:`rfp_sim.model.compose.compose` calls them). The planners use
:class:`Whiteboard` for the task constraint of §6.2.1.

MuJoCo is imported by the one helper that uses it (a rotation to a quaternion), so the scene's
geometry (the whiteboard, the payload) imports without it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rfp_sim.errors import ModelError


def _vec3(value: object, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ModelError(f"{name} must be 3 finite numbers, got {value!r}")
    return arr


@dataclass(frozen=True)
class Whiteboard:
    r"""The rectangle R of the paper's §6.2.1, on which the EE must stay at every node.

    R = { c + s·u + t·w : |s| ≤ half_width, |t| ≤ half_height }, with the unit normal
    n = w × u on the side of the robot (the writing side). The default is a vertical board
    0.55 m in front of the base (x = 0.55 m), 0.7 m wide (y ∈ [−0.35, 0.35] m) and 0.4 m tall
    (z ∈ [0.25, 0.65] m), reachable by both bundled 7-DoF arms: the farthest corner is 0.74 m
    from the LWR4+ shoulder (reach 0.87 m) and 0.71 m from the iiwa 14's (reach 0.95 m).

    .. math::

        d_\perp(p) = n^\top (p - c), \qquad |u^\top (p - c)| \le a, \quad |w^\top (p - c)| \le b
    """

    center_m: tuple[float, float, float] = (0.55, 0.0, 0.45)
    u_axis: tuple[float, float, float] = (0.0, 1.0, 0.0)  # width direction
    w_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)  # height direction
    half_width_m: float = 0.35
    half_height_m: float = 0.20
    thickness_m: float = 0.01  # drawing only: the board is behind its plane
    visible: bool = True

    def __post_init__(self) -> None:
        u = _vec3(self.u_axis, "whiteboard u_axis")
        w = _vec3(self.w_axis, "whiteboard w_axis")
        _vec3(self.center_m, "whiteboard center_m")
        if abs(np.linalg.norm(u) - 1) > 1e-9 or abs(np.linalg.norm(w) - 1) > 1e-9:
            raise ModelError("whiteboard u_axis and w_axis must be unit vectors")
        if abs(float(u @ w)) > 1e-9:
            raise ModelError("whiteboard u_axis and w_axis must be orthogonal")
        if not (self.half_width_m > 0 and self.half_height_m > 0):
            raise ModelError(
                f"whiteboard half sizes must be positive, got "
                f"{self.half_width_m} × {self.half_height_m} m"
            )

    @property
    def center(self) -> np.ndarray:
        return np.asarray(self.center_m, dtype=float)

    @property
    def u(self) -> np.ndarray:
        return np.asarray(self.u_axis, dtype=float)

    @property
    def w(self) -> np.ndarray:
        return np.asarray(self.w_axis, dtype=float)

    @property
    def normal(self) -> np.ndarray:
        """Unit normal w × u [-] of the writing side. For the default board it is −x."""
        return np.cross(self.w, self.u)

    def plane_distance(self, point_m: np.ndarray) -> np.ndarray:
        """Signed distance of point(s) (..., 3) to the board's plane [m]."""
        return (np.asarray(point_m) - self.center) @ self.normal

    def in_plane_coords(self, point_m: np.ndarray) -> np.ndarray:
        """(..., 2) coordinates (s, t) [m] of point(s) along u and w, relative to the centre."""
        rel = np.asarray(point_m) - self.center
        return np.stack([rel @ self.u, rel @ self.w], axis=-1)

    def contains(self, point_m: np.ndarray, tol_m: float = 1e-6) -> np.ndarray:
        """Whether point(s) lie on R: in its plane and inside its edges (within ``tol_m``)."""
        st = self.in_plane_coords(point_m)
        inside = (np.abs(st[..., 0]) <= self.half_width_m + tol_m) & (
            np.abs(st[..., 1]) <= self.half_height_m + tol_m
        )
        return inside & (np.abs(self.plane_distance(point_m)) <= tol_m)

    def point(self, s_m: float, t_m: float) -> np.ndarray:
        """The point c + s u + t w [m]."""
        return self.center + s_m * self.u + t_m * self.w

    @property
    def corners(self) -> np.ndarray:
        """(4, 3) corners [m], counter-clockwise seen from the robot."""
        a, b = self.half_width_m, self.half_height_m
        return np.array([self.point(s, t) for s, t in ((-a, -b), (a, -b), (a, b), (-a, b))])

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) rotation with columns (−n, u, w): the board's frame, x into the board."""
        return np.column_stack([-self.normal, self.u, self.w])


@dataclass(frozen=True)
class Payload:
    """A solid cylinder rigidly fixed at the EE site, centred on the EE point.

    Its axis is the site's z axis. Inertia about its centre of mass:
    I_zz = m r² / 2, I_xx = I_yy = m (3 r² + L²) / 12.
    """

    mass_kg: float = 2.0
    radius_m: float = 0.03
    length_m: float = 0.10
    rgba: tuple[float, float, float, float] = field(default=(0.2, 0.2, 0.8, 1.0))

    def __post_init__(self) -> None:
        for name in ("mass_kg", "radius_m", "length_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ModelError(f"payload {name} must be a positive number, got {value!r}")

    @property
    def diag_inertia(self) -> tuple[float, float, float]:
        """Principal inertia (I_xx, I_yy, I_zz) [kg m²] about the centre of mass."""
        m, r, length = self.mass_kg, self.radius_m, self.length_m
        i_perp = m * (3 * r**2 + length**2) / 12
        return (i_perp, i_perp, m * r**2 / 2)


#: Name of the body that carries the payload, a child of the EE site's body.
PAYLOAD_BODY = "rfp_payload"


def add_whiteboard(worldbody: Any, board: Whiteboard) -> None:
    """Add ``board`` to an MJCF ``worldbody`` (``dm_control.mjcf``) as a box geom of its
    thickness behind the writing plane, without contacts (a visual and a task, not an
    obstacle); translucent when ``board.visible``, invisible otherwise."""
    import mujoco

    half = [board.thickness_m / 2, board.half_width_m, board.half_height_m]
    centre = board.center - board.normal * board.thickness_m / 2
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, board.rotation.reshape(-1))
    worldbody.add("geom", name="whiteboard", type="box", size=half, pos=centre.tolist(),
                  quat=quat.tolist(), contype=0, conaffinity=0,
                  rgba=[0.95, 0.95, 0.95, 0.6 if board.visible else 0.0])


def add_payload(ee_body: Any, payload: Payload) -> None:
    """Add ``payload`` under the MJCF body of the EE site (``dm_control.mjcf``): a body
    :data:`PAYLOAD_BODY` with the payload's inertia at the site's body origin and a massless,
    contact-free cylinder to show it."""
    body = ee_body.add("body", name=PAYLOAD_BODY)
    body.add("inertial", pos=[0, 0, 0], mass=payload.mass_kg,
             diaginertia=list(payload.diag_inertia))
    body.add("geom", type="cylinder", size=[payload.radius_m, payload.length_m / 2],
             contype=0, conaffinity=0, mass=0, rgba=list(payload.rgba))
