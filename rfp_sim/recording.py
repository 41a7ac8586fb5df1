"""Rerun recordings (.rrd, rerun-sdk 0.41) of closed-loop runs, one or several side by side.

Timeline ``sim_time`` [s]. Per run, under ``/<run>/``:

- ``margin/exact``, ``margin/pinv`` — largest-ball radius of the current state [N];
  ``margin/planned_exact``, ``margin/planned_pinv`` — the same at the planned nodes (points);
  ``margin/f_ext`` — |f_ext| [N] on the same axis;
- ``tracking/joint_rad`` ‖q_ref − q‖ [rad], ``tracking/ee_m`` EE distance [m];
- ``torque/cmd`` τ_cmd normalised to [−1, 1] by the limits, one series per joint, with
  ``torque/limit_upper`` / ``torque/limit_lower`` at ±1; ``saturation/joints`` the number of
  saturated joints;
- ``world/`` in 3-D: the links (MuJoCo geoms as boxes, capsules, cylinders, spheres, moved by
  one ``Transform3D`` column per body at ``frame_rate_hz``), the whiteboard, the planned and
  actual EE paths, the force arrow at the EE (``force_scale_m_per_n``, 1 mm per N) and the exact
  residual force polytope as a mesh at the EE (same scale, at ``polytope_rate_hz``).

All time series — scalars, transforms, EE points, force arrows and the polytope meshes — go
out with ``send_columns`` (one call per entity; a frame without a polytope gets a ``Clear``).
The file is written to a temporary name in the target folder and renamed when complete.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from rfp_sim.errors import PolytopeError
from rfp_sim.fileio import atomic_path
from rfp_sim.margins import plan_margins
from rfp_sim.polytope import residual_force_polytope
from rfp_sim.polytope.halfspaces import convex_hull
from rfp_sim.robot import Robot
from rfp_sim.sim.log import SimLog
from rfp_sim.trajectory import Trajectory

TIMELINE = "sim_time"
_POLYTOPE_RGBA = np.array([80, 160, 255, 90], dtype=np.uint8)


class RunRecord(NamedTuple):
    """One run to record: an entity-path-safe ``name``, its log and (optional) plan."""

    name: str
    log: SimLog
    trajectory: Trajectory | None = None


def _times(t: np.ndarray) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=float))]


def _scalars(stream: rr.RecordingStream, path: str, t: np.ndarray, values: np.ndarray) -> None:
    """A (K,) or (K, S) series in one ``send_columns`` call."""
    values = np.asarray(values, dtype=float)
    cols = rr.Scalars.columns(scalars=values)
    if values.ndim == 2:
        cols = cols.partition([values.shape[1]] * values.shape[0])
    stream.send_columns(path, indexes=_times(t), columns=cols)


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def _geom_archetype(model: mujoco.MjModel, g: int) -> rr.AsComponents | None:
    """A MuJoCo geom as a rerun primitive in its body's frame (None for unsupported types)."""
    kind, size = model.geom_type[g], model.geom_size[g]
    pos, quat = model.geom_pos[g], _xyzw(model.geom_quat[g])
    color = (np.clip(model.geom_rgba[g], 0, 1) * 255).astype(np.uint8)
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], centers=[pos], quaternions=[quat], colors=[color],
                          fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], centers=[pos], colors=[color],
                               fill_mode="solid")
    axis = np.zeros(3)
    mujoco.mju_rotVecQuat(axis, np.array([0.0, 0.0, 1.0]), model.geom_quat[g])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:  # rerun: caps at 0 and (0, 0, length)
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]],
                             translations=[pos - size[1] * axis], quaternions=[quat],
                             colors=[color])
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], centers=[pos],
                              quaternions=[quat], colors=[color], fill_mode="solid")
    return None


def _body_entity(model: mujoco.MjModel, b: int) -> str:
    name = model.body(b).name.strip("/").replace("/", "_") or f"body{b}"
    return "world_body" if b == 0 else name


def _log_robot(stream: rr.RecordingStream, root: str, robot: Robot, log: SimLog,
               frames: np.ndarray) -> None:
    model = robot.mj_model
    data = mujoco.MjData(model)
    pos = np.empty((frames.size, model.nbody, 3))
    quat = np.empty((frames.size, model.nbody, 4))
    for i, k in enumerate(frames):
        data.qpos[:] = log.q[k]
        mujoco.mj_kinematics(model, data)
        pos[i], quat[i] = data.xpos, _xyzw(data.xquat)
    for b in range(model.nbody):
        path = f"{root}/robot/{_body_entity(model, b)}"
        for g in np.flatnonzero(model.geom_bodyid == b):
            arch = _geom_archetype(model, int(g))
            if arch is not None:
                stream.log(f"{path}/geom{g}", arch, static=True)
        if b > 0:
            stream.send_columns(path, indexes=_times(log.t[frames]),
                                columns=rr.Transform3D.columns(translation=pos[:, b],
                                                               quaternion=quat[:, b]))


def _faces(vertices: np.ndarray) -> np.ndarray:
    """Outward triangles (F, 3) of the convex hull of ``vertices`` (V, 3)."""
    hull = convex_hull(vertices)
    faces = hull.simplices.copy()
    centre = vertices.mean(axis=0)
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), a - centre) < 0
    faces[flip] = faces[flip][:, ::-1]
    return faces


def _mesh_frame(robot: Robot, log: SimLog, k: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices (V, 3) [N] and outward triangles (F, 3) of A(q_k, τ_req,k); None if none."""
    lim = robot.limits
    try:
        poly = residual_force_polytope(robot.ee_jacobian(log.q[k]), log.tau_required[k],
                                       lim.tau_min, lim.tau_max, "exact")
        # f = 0 is strictly inside when the margin is positive: no Chebyshev LP needed
        inside = log.margin_exact_n[k] > 1e-6
        vertices = poly.vertices(np.zeros(3) if inside else None)
        if len(vertices) < 4:
            return None
        return vertices, _faces(vertices)
    except PolytopeError:
        return None


def _log_polytopes(stream: rr.RecordingStream, root: str, robot: Robot, log: SimLog,
                   frames: np.ndarray, scale: float) -> None:
    """The meshes of all ``frames`` in one ``send_columns``; a ``Clear`` where there is none."""
    if len(robot.task_axes) != 3:
        return  # a planar task space has no 3-D polytope to draw
    kept, vertices, faces, cleared = [], [], [], []
    for k in frames:
        mesh = _mesh_frame(robot, log, int(k))
        if mesh is None:
            cleared.append(k)
            continue
        kept.append(k)
        vertices.append(log.ee_actual[k] + scale * mesh[0])
        faces.append(mesh[1].astype(np.uint32))
    path = f"{root}/polytope"
    for k in cleared:  # rare: empty, flat or failed polytopes
        stream.set_time(TIMELINE, duration=float(log.t[k]))
        stream.log(path, rr.Clear(recursive=False))
    if not kept:
        return
    columns = [*rr.Mesh3D.columns(vertex_positions=np.concatenate(vertices))
               .partition([len(v) for v in vertices]),
               *rr.Mesh3D.columns(triangle_indices=np.concatenate(faces))
               .partition([len(f) for f in faces]),
               *rr.Mesh3D.columns(albedo_factor=np.tile(_POLYTOPE_RGBA, (len(kept), 1)))]
    stream.send_columns(path, indexes=_times(log.t[kept]), columns=columns)


def _log_run(stream: rr.RecordingStream, robot: Robot, run: RunRecord, frame_rate_hz: float,
             polytope_rate_hz: float, scale: float) -> None:
    name, log, traj = run
    t = log.t
    _scalars(stream, f"{name}/margin/exact", t, log.margin_exact_n)
    _scalars(stream, f"{name}/margin/pinv", t, log.margin_pinv_n)
    _scalars(stream, f"{name}/margin/f_ext", t, np.linalg.norm(log.f_ext, axis=1))
    if traj is not None:
        for method in ("exact", "pinv"):
            planned = plan_margins(traj, robot, method)  # all M nodes, g(q_M) at the last
            path = f"{name}/margin/planned_{method}"
            stream.log(path, rr.SeriesPoints(names=f"planned {method}", marker_sizes=4),
                       static=True)
            _scalars(stream, path, planned.t - traj.t[0], planned.margin_n)
    _scalars(stream, f"{name}/tracking/joint_rad", t, log.err_joint_rad)
    _scalars(stream, f"{name}/tracking/ee_m", t, log.err_ee_m)
    lim = robot.limits
    mid, half = 0.5 * (lim.tau_max + lim.tau_min), 0.5 * (lim.tau_max - lim.tau_min)
    stream.log(f"{name}/torque/cmd", rr.SeriesLines(names=list(robot.joint_names)), static=True)
    if len(t):
        _scalars(stream, f"{name}/torque/cmd", t, (log.tau_cmd - mid) / half)
        ends = t[[0, -1]]
        _scalars(stream, f"{name}/torque/limit_upper", ends, np.ones(2))
        _scalars(stream, f"{name}/torque/limit_lower", ends, -np.ones(2))
    _scalars(stream, f"{name}/saturation/joints", t, log.saturated.sum(axis=1))

    world = f"{name}/world"
    every = max(1, round(1.0 / (frame_rate_hz * log.dt_s)))
    frames = np.arange(0, log.steps_completed, every)
    if frames.size:
        _log_robot(stream, world, robot, log, frames)
        stream.send_columns(f"{world}/ee", indexes=_times(t[frames]),
                            columns=rr.Points3D.columns(positions=log.ee_actual[frames]))
        stream.send_columns(f"{world}/force", indexes=_times(t[frames]), columns=rr.Arrows3D
                            .columns(origins=log.ee_actual[frames],
                                     vectors=scale * log.f_ext[frames]))
        poly_every = max(1, round(1.0 / (polytope_rate_hz * log.dt_s)))
        _log_polytopes(stream, world, robot, log, np.arange(0, log.steps_completed, poly_every),
                       scale)
        stream.log(f"{world}/ee_planned_path", rr.LineStrips3D([log.ee_planned],
                   colors=[[40, 200, 40]]), static=True)
        stream.log(f"{world}/ee_actual_path", rr.LineStrips3D([log.ee_actual],
                   colors=[[230, 60, 60]]), static=True)
    status = (f"diverged after {log.steps_completed} of {log.steps_planned} steps: "
              f"{log.divergence_reason}" if log.diverged else
              f"completed {log.steps_completed} steps")
    stream.log(f"{name}/status", rr.TextDocument(status), static=True)


def blueprint(names: Sequence[str]) -> rrb.Blueprint:
    """Runs side by side: 3-D view over margin, tracking, torque and saturation plots."""
    columns = [rrb.Vertical(
        rrb.Spatial3DView(origin=f"/{n}/world", name=f"{n}: robot, force, polytope"),
        rrb.TimeSeriesView(origin=f"/{n}/margin", name=f"{n}: margins and |f| [N]"),
        rrb.TimeSeriesView(origin=f"/{n}/tracking", name=f"{n}: tracking error"),
        rrb.TimeSeriesView(origin=f"/{n}/torque", name=f"{n}: τ_cmd / limit"),
        rrb.TimeSeriesView(origin=f"/{n}/saturation", name=f"{n}: saturated joints"),
        row_shares=[3, 2, 1, 2, 1]) for n in names]
    return rrb.Blueprint(rrb.Horizontal(*columns), collapse_panels=True)


def write_recording(path: str | os.PathLike[str], robot: Robot, runs: Sequence[RunRecord], *,
                    frame_rate_hz: float = 50.0, polytope_rate_hz: float = 10.0,
                    force_scale_m_per_n: float = 1e-3) -> Path:
    """Record ``runs`` of ``robot`` into ``path`` (.rrd), atomically; returns the path."""
    stream = rr.RecordingStream("rfp-sim")
    with atomic_path(path) as tmp:
        try:
            stream.save(tmp, default_blueprint=blueprint([r.name for r in runs]))
            for run in runs:
                _log_run(stream, robot, run, frame_rate_hz, polytope_rate_hz,
                         force_scale_m_per_n)
            stream.flush()
        finally:
            stream.disconnect()  # closes the file before the rename (or the clean-up)
    return Path(path)
