"""One robot, seen three ways that agree: MuJoCo, Pinocchio and CasADi (via adam).

.. code-block:: python

    robot = Robot.load("kuka_lwr4", payload_kg=2.0)   # or payload=Payload(2.0, radius_m=...)
    robot.ee_position(q)          # (3,) [m], world frame (Pinocchio)
    robot.ee_jacobian(q)          # (m, n) linear Jacobian at the EE point, world axes
    robot.casadi.mass_matrix      # casadi.Function q -> M(q)

Sign convention (docs/design.md §2): M(q) v̇ + h(q, v) = τ + J(q)ᵀ f, with f the force the
environment exerts on the EE.
"""

from __future__ import annotations

import functools
import math
import numbers
import os
import tempfile
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from rfp_sim.errors import ModelError
from rfp_sim.model.compose import DEFAULT_ROBOT, ComposedModel, compose
from rfp_sim.model.scene import Payload, Whiteboard
from rfp_sim.model.symbolic import CasadiDynamics


@dataclass(frozen=True)
class Limits:
    """Joint limits read from the MJCF: q [rad], v [rad/s], τ [N m], each (n,)."""

    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    tau_min: np.ndarray
    tau_max: np.ndarray


def joint_actuators(model: mujoco.MjModel) -> np.ndarray:
    """Index of each joint's motor (n,); :func:`~rfp_sim.model.compose.compose` checked there is
    one."""
    return np.array([int(np.flatnonzero(model.actuator_trnid[:, 0] == j)[0])
                     for j in range(model.njnt)])


def _limits(composed: ComposedModel, actuators: np.ndarray) -> Limits:
    m = composed.mj_model
    n = m.njnt
    q_min = np.full(n, -np.inf)
    q_max = np.full(n, np.inf)
    tau_min = np.empty(n)
    tau_max = np.empty(n)
    for j in range(n):
        if m.jnt_limited[j]:
            q_min[j], q_max[j] = m.jnt_range[j]
        a = int(actuators[j])
        gear = float(m.actuator_gear[a, 0])
        lo, hi = sorted(m.actuator_ctrlrange[a] * gear)
        if m.actuator_forcelimited[a]:
            lo, hi = max(lo, m.actuator_forcerange[a, 0]), min(hi, m.actuator_forcerange[a, 1])
        tau_min[j], tau_max[j] = lo, hi
    return Limits(q_min, q_max, composed.v_max.copy(), tau_min, tau_max)


class Robot:
    """A composed robot model with numeric (Pinocchio) and symbolic (CasADi) dynamics.

    Build it with :meth:`load`. Numeric methods reuse one Pinocchio ``Data``: a ``Robot`` is
    not thread-safe; give each thread or process its own.
    """

    def __init__(self, composed: ComposedModel, *, payload: Payload | None,
                 whiteboard: Whiteboard | None, ee_site: str = "ee") -> None:
        self.composed = composed
        self.payload = payload
        self.whiteboard = whiteboard
        self.ee_site = ee_site
        self.source = composed.source  # bundled name or absolute MJCF path
        self.sha256 = composed.sha256  # content hash of the composed model
        self.name = composed.name
        self.mj_model: mujoco.MjModel = composed.mj_model
        self.joint_names: tuple[str, ...] = composed.joint_names
        self.mj_joint_names = tuple(composed.prefix + j for j in composed.joint_names)
        self.nq = len(self.joint_names)
        self.task_axes = composed.task_axes
        self.task_dim = len(self.task_axes)
        self.actuator_ids = joint_actuators(self.mj_model)  # (n,) motor of each joint
        self.limits = _limits(composed, self.actuator_ids)
        self.mj_site_id = self.mj_model.site(composed.ee_site).id
        self.pin_model = self._build_pinocchio(composed.xml)
        self.pin_data = self.pin_model.createData()
        self.pin_frame_id = self.pin_model.getFrameId(composed.ee_site)
        if self.pin_frame_id >= self.pin_model.nframes:
            raise ModelError(f"Pinocchio has no frame for the EE site {composed.ee_site!r}")
        pin_joints = tuple(self.pin_model.names[1:])
        if pin_joints != self.mj_joint_names:
            raise ModelError(
                f"Pinocchio joint order {pin_joints} differs from MuJoCo's {self.mj_joint_names}"
            )

    @classmethod
    def load(
        cls,
        robot: str | os.PathLike[str] = DEFAULT_ROBOT,
        *,
        ee_site: str = "ee",
        payload_kg: float = 0.0,
        payload: Payload | None = None,
        whiteboard: Whiteboard | bool | None = True,
    ) -> Robot:
        """Load a bundled robot by name, or a user's MJCF by path.

        ``payload_kg`` [kg] > 0 adds a default-sized cylinder of that mass at the EE;
        ``payload`` a :class:`Payload` of any size instead (give one or the other).
        ``whiteboard=True`` adds the default :class:`Whiteboard` for 3-D task spaces.
        """
        payload = _payload(payload_kg, payload)
        board = Whiteboard() if whiteboard is True else (whiteboard or None)
        composed = compose(robot, ee_site=ee_site, payload=payload, whiteboard=board)
        return cls(composed, payload=payload, whiteboard=composed.whiteboard, ee_site=ee_site)

    @staticmethod
    def _build_pinocchio(xml: str) -> pin.Model:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "scene.xml"
            try:
                path.write_text(xml)
            except OSError as e:  # Pinocchio reads MJCF from a file only
                raise ModelError(f"cannot write {path} (the composed model, for Pinocchio): "
                                 f"{e.strerror or e}; free space in the temporary folder "
                                 "or point TMPDIR elsewhere") from e
            try:
                return pin.buildModelFromMJCF(str(path))
            except (RuntimeError, ValueError) as e:
                raise ModelError(f"Pinocchio cannot read the composed model: {e}") from e

    # ------------------------------------------------------------------ properties
    @property
    def payload_kg(self) -> float:
        """Mass of the payload at the EE [kg] (0 without one)."""
        return self.payload.mass_kg if self.payload is not None else 0.0

    @property
    def mass_kg(self) -> float:
        """Total mass of the robot and its payload [kg]."""
        return float(self.mj_model.body_mass.sum())

    @cached_property
    def casadi(self) -> CasadiDynamics:
        """CasADi functions of this model (built on first use, then kept)."""
        return CasadiDynamics.from_mujoco(
            self.mj_model, self.mj_joint_names, self.composed.ee_frame_body, self.task_axes
        )

    def new_data(self) -> mujoco.MjData:
        """A fresh ``MjData`` for this model."""
        return mujoco.MjData(self.mj_model)

    # ------------------------------------------------------------------ numeric (Pinocchio)
    def _check_q(self, q: np.ndarray, name: str = "q") -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise ModelError(f"{name} must have shape ({self.nq},), got {q.shape}")
        return q

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """EE point in the world frame [m], (3,)."""
        q = self._check_q(q)
        pin.framesForwardKinematics(self.pin_model, self.pin_data, q)
        return self.pin_data.oMf[self.pin_frame_id].translation.copy()

    def ee_jacobian(self, q: np.ndarray, *, full: bool = False) -> np.ndarray:
        """Linear Jacobian of the EE point in world axes, (m, n); (3, n) with ``full``."""
        q = self._check_q(q)
        jac = pin.computeFrameJacobian(
            self.pin_model, self.pin_data, q, self.pin_frame_id, pin.LOCAL_WORLD_ALIGNED
        )[:3]
        return jac if full else jac[list(self.task_axes)]

    def _check_rows(self, rows: np.ndarray, name: str = "q") -> np.ndarray:
        rows = np.ascontiguousarray(rows, dtype=float)
        if rows.ndim != 2 or rows.shape[1] != self.nq:
            raise ModelError(f"{name} must have shape (K, {self.nq}), got {rows.shape}")
        return rows

    def ee_jacobians(self, q_rows: np.ndarray, *, full: bool = False) -> np.ndarray:
        """:meth:`ee_jacobian` of each row of ``q_rows`` (K, n): (K, m, n), (K, 3, n) with
        ``full`` — the inputs checked once, one Pinocchio call per row."""
        q_rows = self._check_rows(q_rows)
        out = np.empty((q_rows.shape[0], 3, self.nq))  # (K, 3, n)
        model, data, frame = self.pin_model, self.pin_data, self.pin_frame_id
        world = pin.LOCAL_WORLD_ALIGNED
        for k, q in enumerate(q_rows):
            out[k] = pin.computeFrameJacobian(model, data, q, frame, world)[:3]
        return out if full else out[:, list(self.task_axes)]

    def inverse_dynamics_rows(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """:meth:`inverse_dynamics` of each row of (K, n) ``q``, ``v``, ``a``: (K, n) [N m]."""
        q, v, a = self._check_rows(q), self._check_rows(v, "v"), self._check_rows(a, "a")
        if not q.shape == v.shape == a.shape:
            raise ModelError(f"q, v and a must have the same rows, got {q.shape}, {v.shape}, "
                             f"{a.shape}")
        out = np.empty_like(q)  # (K, n)
        model, data, rnea = self.pin_model, self.pin_data, pin.rnea
        for k in range(q.shape[0]):
            out[k] = rnea(model, data, q[k], v[k], a[k])
        return out

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) [kg m²], (n, n), symmetric."""
        mat = pin.crba(self.pin_model, self.pin_data, self._check_q(q))
        return np.triu(mat) + np.triu(mat, 1).T

    def bias_forces(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """h(q, v): Coriolis, centrifugal and gravity torques [N m], (n,)."""
        return pin.nle(self.pin_model, self.pin_data, self._check_q(q), self._check_q(v, "v"))

    def gravity_torques(self, q: np.ndarray) -> np.ndarray:
        """g(q) [N m], (n,)."""
        return pin.computeGeneralizedGravity(self.pin_model, self.pin_data, self._check_q(q))

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """τ = M(q) a + h(q, v) [N m], (n,)."""
        return pin.rnea(self.pin_model, self.pin_data, self._check_q(q),
                        self._check_q(v, "v"), self._check_q(a, "a")).copy()

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """v̇ = M(q)⁻¹ (τ − h(q, v)) [rad/s²], (n,)."""
        return pin.aba(self.pin_model, self.pin_data, self._check_q(q),
                       self._check_q(v, "v"), self._check_q(tau, "tau")).copy()

    def __repr__(self) -> str:
        pay = f", payload={self.payload.mass_kg} kg" if self.payload else ""
        return f"Robot({self.name!r}, nq={self.nq}{pay})"


def _payload(payload_kg: object, payload: object) -> Payload | None:
    """The payload of :meth:`Robot.load`'s ``payload_kg`` or ``payload`` (None: none)."""
    if payload is not None and not isinstance(payload, Payload):
        raise ModelError(f"payload must be a Payload, got {payload!r}; give a mass [kg] as "
                         "payload_kg")
    mass = float(payload_kg) if isinstance(payload_kg, numbers.Real) \
        and not isinstance(payload_kg, bool) else math.nan
    if not (math.isfinite(mass) and mass >= 0):
        raise ModelError(f"payload_kg must be a finite number >= 0 [kg], got {payload_kg!r}")
    if payload is not None and mass:
        raise ModelError(f"give payload_kg ({mass:g} kg) or payload ({payload}), not both")
    return payload if payload is not None else (Payload(mass_kg=mass) if mass else None)


@functools.lru_cache(maxsize=16)
def cached_robot(name: str, payload_kg: float = 0.0) -> Robot:
    """The robot ``name`` (bundled name or MJCF path) with a payload of ``payload_kg`` [kg]
    (0: none), loaded once per process: a study worker or a report loads each model once."""
    return Robot.load(name, payload_kg=payload_kg)
