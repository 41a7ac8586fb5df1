r"""Planned trajectories: the ``.npz`` file format and the smooth reference sampler.

File (docs/design.md §6): arrays ``t`` (M,), ``q`` (M, n), ``v`` (M, n), ``tau`` (M−1, n) and a JSON
string ``meta``, read as a typed :class:`~rfp_sim.plan.meta.PlanMeta` (robot and model identity,
payload, objective, polytope method, cone, task, solver outcome, and the ``integrator`` of the
transcription). :mod:`rfp_sim.plan.npz_file` reads the file without trusting it.

The reference depends on how the plan was transcribed (``meta.integrator``):

``"euler"`` (the paper's explicit Euler, :math:`q_{k+1} = q_k + h v_k`; assumed for a file
without the key, which predates the planners' ``"trapezoidal"`` default). No continuous
motion satisfies those kinematics, so the reference is the cubic
Hermite polynomial through (q_k, v_k) and (q_{k+1}, v_{k+1}) on each interval; v_ref and a_ref
are its exact first and second derivatives (continuous q and v, piecewise-linear a). With
s = (t − t_k)/h:

.. math::

    q(s) = (2s^3 - 3s^2 + 1) q_k + (s^3 - 2s^2 + s) h v_k + (-2s^3 + 3s^2) q_{k+1}
           + (s^3 - s^2) h v_{k+1}

``"trapezoidal"`` (:math:`q_{k+1} = q_k + \tfrac{h}{2}(v_k + v_{k+1})`, exact for a constant
acceleration :math:`a_k = (v_{k+1} - v_k)/h` on the interval). The reference is that motion:
piecewise-constant a, piecewise-linear v, piecewise-quadratic q,

.. math::

    q(t) = q_k + v_k (t - t_k) + \tfrac12 a_k (t - t_k)^2

so at every node the inverse dynamics of the reference equals the planned τ_k exactly.

Node times: a grid uniform to rounding is put on exact multiples of its interval when the
trajectory is made (:func:`rfp_sim.plan.node_times.snap_uniform`), so a time that is a node
(0.3 = 300 · 1 ms) samples the interval starting there; the simulation puts its step times
that are a node up to rounding on the node (:func:`rfp_sim.plan.node_times.snap_to_nodes`).

Outside [t_1, t_M] the reference holds the end point with zero velocity and acceleration.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import IO, TYPE_CHECKING, NamedTuple

import numpy as np

from rfp_sim.errors import TrajectoryError
from rfp_sim.plan.meta import FORMAT_VERSION as FORMAT_VERSION
from rfp_sim.plan.meta import PlanMeta
from rfp_sim.plan.node_times import snap_uniform
from rfp_sim.plan.npz_file import read_npz
from rfp_sim.process.files import write_atomic

if TYPE_CHECKING:
    from rfp_sim.model.robot import Robot

#: Transcriptions (kinematic defects) whose motion :meth:`Trajectory.sample` reproduces: the
#: paper's explicit Euler, or the update that is exact for a constant acceleration on each
#: interval (see :mod:`rfp_sim.planners.transcription`). The planner accepts exactly these.
INTEGRATORS = ("euler", "trapezoidal")


class Reference(NamedTuple):
    """Reference state at time(s) t: each (n,) for scalar t, (K, n) for an array of K times."""

    q: np.ndarray  # [rad]
    v: np.ndarray  # [rad/s]
    a: np.ndarray  # [rad/s²]


@dataclass(frozen=True)
class Trajectory:
    """A planned trajectory on M nodes for an n-joint robot.

    ``meta`` may be given as a JSON-like mapping; it is checked and stored as a
    :class:`PlanMeta`.
    """

    t: np.ndarray  # (M,) [s], strictly increasing
    q: np.ndarray  # (M, n) [rad]
    v: np.ndarray  # (M, n) [rad/s]
    tau: np.ndarray  # (M-1, n) [N m], τ_k held on [t_k, t_{k+1})
    meta: PlanMeta = field(default_factory=PlanMeta)

    def __post_init__(self) -> None:
        for name in ("t", "q", "v", "tau"):
            value = np.asarray(getattr(self, name))
            if value.dtype.kind not in "fiu":
                raise TrajectoryError(f"trajectory: {name} must be a real numeric array, got "
                                      f"dtype {value.dtype}")
            object.__setattr__(self, name, value.astype(float))
        if isinstance(self.meta, Mapping):
            object.__setattr__(self, "meta", PlanMeta.from_json(self.meta))
        elif not isinstance(self.meta, PlanMeta):
            raise TrajectoryError(f"trajectory meta must be a PlanMeta or a mapping, got "
                                  f"{type(self.meta).__name__}")
        _validate_arrays(self.t, self.q, self.v, self.tau, source="trajectory")
        object.__setattr__(self, "t", snap_uniform(self.t))
        if self.integrator not in INTEGRATORS:
            raise TrajectoryError(f"unknown integrator {self.integrator!r} in the metadata; "
                                  f"known: {', '.join(INTEGRATORS)}")

    # ------------------------------------------------------------------ facts
    @property
    def num_nodes(self) -> int:
        return self.t.shape[0]

    @property
    def nq(self) -> int:
        return self.q.shape[1]

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def robot_name(self) -> str | None:
        return self.meta.robot

    @property
    def failed(self) -> bool:
        return self.meta.failed

    @property
    def integrator(self) -> str:
        """How the plan was transcribed: ``"euler"`` or ``"trapezoidal"`` (the planners'
        default); a file without the key is read as ``"euler"``."""
        return self.meta.integrator

    # ------------------------------------------------------------------ sampling
    def sample(self, t: float | np.ndarray, side: str = "right") -> Reference:
        """Reference at time(s) ``t`` [s], the motion of :attr:`integrator` (module docstring).

        At a node the acceleration may jump (trapezoidal plans): ``side="right"`` gives the
        value of the interval that starts there, ``"left"`` the limit from the interval that
        ends there (at t_1 the rest before the start: v = a = 0).
        """
        if side not in ("right", "left"):
            raise TrajectoryError(f"side must be 'right' or 'left', got {side!r}")
        t_arr = np.asarray(t, dtype=float)
        scalar = t_arr.ndim == 0
        ts = np.atleast_1d(t_arr)
        if not np.all(np.isfinite(ts)):
            raise TrajectoryError("sample times must be finite")
        nodes = self.t
        k = np.clip(np.searchsorted(nodes, ts, side="left" if side == "left" else "right") - 1,
                    0, len(nodes) - 2)
        h = (nodes[k + 1] - nodes[k])[:, None]  # (K, 1)
        s = np.clip((ts - nodes[k]) / h[:, 0], 0.0, 1.0)[:, None]
        if self.integrator == "trapezoidal":
            q, dq, ddq = self._constant_acceleration(k, s * h, h)
        else:
            q, dq, ddq = self._hermite(k, s, h)
        outside = ((ts <= nodes[0]) if side == "left" else (ts < nodes[0])) | (ts > nodes[-1])
        if np.any(outside):
            before = ts <= nodes[0]
            q[before], q[outside & ~before] = self.q[0], self.q[-1]
            dq[outside] = 0.0
            ddq[outside] = 0.0
        if scalar:
            return Reference(q[0], dq[0], ddq[0])
        return Reference(q, dq, ddq)

    def _hermite(self, k: np.ndarray, s: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, ...]:
        """Cubic Hermite on intervals k (K,) at fractions s (K, 1) of lengths h (K, 1)."""
        q0, q1 = self.q[k], self.q[k + 1]
        m0, m1 = self.v[k] * h, self.v[k + 1] * h
        s2, s3 = s * s, s * s * s
        q = (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * q1 \
            + (s3 - s2) * m1
        dq = ((6 * s2 - 6 * s) * q0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * q1
              + (3 * s2 - 2 * s) * m1) / h
        ddq = ((12 * s - 6) * q0 + (6 * s - 4) * m0 + (-12 * s + 6) * q1
               + (6 * s - 2) * m1) / (h * h)
        return q, dq, ddq

    def _constant_acceleration(self, k: np.ndarray, dt: np.ndarray,
                               h: np.ndarray) -> tuple[np.ndarray, ...]:
        """a_k held on interval k (K,) of length h (K, 1), at dt (K, 1) [s] after its start."""
        acc = (self.v[k + 1] - self.v[k]) / h  # (K, n)
        return self.q[k] + self.v[k] * dt + 0.5 * acc * dt * dt, self.v[k] + acc * dt, acc

    def nominal_torque(self, t: float | np.ndarray) -> np.ndarray:
        """The planned τ_k in force at time(s) ``t`` (zero-order hold, last one held)."""
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        k = np.clip(np.searchsorted(self.t, ts, side="right") - 1, 0, len(self.tau) - 1)
        out = self.tau[k]
        return out[0] if np.ndim(t) == 0 else out

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the ``.npz`` file atomically (temporary file, then rename)."""
        meta_json = json.dumps(self.meta.to_json(), allow_nan=False)

        def write(f: IO[bytes]) -> None:
            np.savez(f, t=self.t, q=self.q, v=self.v, tau=self.tau, meta=np.array(meta_json))

        return write_atomic(path, write)

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, robot: Robot | None = None) -> Trajectory:
        """Read and validate a trajectory file.

        Checks the members (real numeric arrays of consistent shapes, finite), the metadata
        (:meth:`PlanMeta.from_json`), and — given ``robot`` — that it was planned for that
        robot (:meth:`check_robot`).
        """
        p = Path(path)
        arrays, meta = read_npz(p)
        try:
            traj = cls(meta=PlanMeta.from_json(meta), **arrays)
        except TrajectoryError as e:
            raise TrajectoryError(f"{p}: {e}") from e
        if robot is not None:
            traj.check_robot(robot, source=str(p))
        return traj

    def retarget(self, robot: Robot) -> Trajectory:
        """This plan, declared made for ``robot`` (an explicit ``--robot``/``--payload``)."""
        meta = replace(self.meta, robot=robot.name, model_source=robot.source,
                       model_sha256=robot.sha256, payload_kg=robot.payload_kg)
        return replace(self, meta=meta)

    def check_robot(self, robot: Robot, *, source: str = "trajectory",
                    content: bool = True) -> None:
        """Raise unless this trajectory was planned for ``robot``.

        Compares the name, the joint count and names, and (with ``content``) the content hash
        of the composed model when the file has one (:attr:`PlanMeta.model_sha256`). A warm
        start, only a guess, passes ``content=False``.
        """
        meta = self.meta
        if meta.robot is not None and meta.robot != robot.name:
            raise TrajectoryError(
                f"{source} was planned for robot {meta.robot!r}, not {robot.name!r}; "
                f"evaluate it on that model (--robot {meta.model_source or meta.robot}, or "
                f"robot={(meta.model_source or meta.robot)!r} in Python) or plan again"
            )
        if self.nq != robot.nq:
            raise TrajectoryError(f"{source} has {self.nq} joints; {robot.name} has {robot.nq}")
        names = meta.joint_names
        if names is not None and tuple(names) != tuple(robot.joint_names):
            raise TrajectoryError(
                f"{source} joint names {list(names)} differ from {list(robot.joint_names)}"
            )
        if content and meta.model_sha256 is not None and meta.model_sha256 != robot.sha256:
            raise TrajectoryError(
                f"{source} was planned on a model with content hash {meta.model_sha256[:12]}, "
                f"but {robot.name} from {robot.source} (payload {robot.payload_kg:g} kg) hashes "
                f"to {robot.sha256[:12]}: the MJCF, payload or whiteboard differ; load the "
                "plan's model or plan again"
            )


def _validate_arrays(t: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                     source: str) -> None:
    if t.ndim != 1 or t.shape[0] < 2:
        raise TrajectoryError(f"{source}: t must be a 1-D array of at least 2 times, "
                              f"got shape {t.shape}")
    m = t.shape[0]
    if q.ndim != 2 or q.shape[0] != m:
        raise TrajectoryError(f"{source}: q must have shape ({m}, n), got {q.shape}")
    n = q.shape[1]
    if v.shape != (m, n):
        raise TrajectoryError(f"{source}: v must have shape ({m}, {n}), got {v.shape}")
    if tau.shape != (m - 1, n):
        raise TrajectoryError(f"{source}: tau must have shape ({m - 1}, {n}), got {tau.shape}")
    for name, arr in (("t", t), ("q", q), ("v", v), ("tau", tau)):
        bad = ~np.isfinite(arr)
        if np.any(bad):
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            raise TrajectoryError(f"{source}: {name} holds a non-finite value at index {idx}")
    if np.any(np.diff(t) <= 0):
        raise TrajectoryError(f"{source}: t must be strictly increasing")
