"""The 3-D part of a run at the recording rate: links, EE paths, force arrow, admissible set.

Links are the MuJoCo geoms (boxes, capsules, cylinders, spheres) logged once in their body
frames and moved by one ``Transform3D`` column per body. The force arrow and the exact
admissible set :math:`\\mathcal{A}(q, \\tau_{req})` are drawn at the EE point with one length
scale ``force_scale_m_per_n`` [m/N], so the arrow's tip leaves the polytope exactly when f is
outside. The set is a flat-shaded mesh (vertex normals = facet normals, faint faces) with its
edges as line segments, from :func:`~rfp_sim.polytope.facets.exact_facet_mesh`; frames
without a bounded non-empty set get a ``Clear``.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np
import pyarrow as pa
import rerun as rr
from rerun.encodings import Vec3DBatch

from rfp_sim.model.robot import Robot
from rfp_sim.polytope.facets import exact_facet_mesh
from rfp_sim.recording.series import TIMELINE, Sink, time_column
from rfp_sim.recording.style import (
    ACTUAL_PATH_RGB,
    FORCE_NORM,
    LARGEST_PUSH_RGB,
    PLANNED_PATH_RGB,
    POLYTOPE_EDGE_RGB,
    POLYTOPE_RGBA,
)
from rfp_sim.sim.log import SimLog

#: Arrow type of a batch of 3-D line strips (rerun's LineStrip3D component).
_STRIPS = pa.list_(pa.field("item", pa.list_(pa.field("item", pa.float32(), nullable=False), 3),
                            nullable=False))
#: Shaft radius of the force arrows [UI points].
ARROW_UI_POINTS = 6.0
#: Largest smallest singular value ratio of J below which the exact set counts as unbounded.
RANK_RTOL = 1e-6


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


def _kinematics(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body positions (F, B, 3), quaternions xyzw (F, B, 4) and EE Jacobians (F, 3, n)."""
    model = robot.mj_model
    data = mujoco.MjData(model)
    frames = q.shape[0]
    pos, quat = np.empty((frames, model.nbody, 3)), np.empty((frames, model.nbody, 4))
    jac = np.empty((frames, 3, model.nv))
    for i in range(frames):
        data.qpos[:] = q[i]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jac[i], None, robot.mj_site_id)
        pos[i], quat[i] = data.xpos, _xyzw(data.xquat)
    return pos, quat, jac[:, :, :robot.nq]


def _segments(edges: np.ndarray) -> pa.Array:
    """Line segments (E, 2, 3) as E two-point strips, built in one go (rerun's own conversion
    of an (E, 2, 3) array loops over the strips in Python)."""
    offsets = np.arange(0, 2 * len(edges) + 1, 2, dtype=np.int32)
    points = Vec3DBatch(edges.reshape(-1, 3).astype(np.float32)).as_arrow_array()
    return pa.ListArray.from_arrays(offsets, points, type=_STRIPS)


@functools.lru_cache(maxsize=8)
def _static_geometry(robot: Robot) -> tuple[tuple[str, rr.AsComponents], ...]:
    """(entity path below ``robot/``, archetype) of every drawable geom, built once per
    robot: the geometry is the model's, the same in every recording of it."""
    model = robot.mj_model
    out = []
    for g in range(model.ngeom):
        arch = _geom_archetype(model, g)
        if arch is not None:
            out.append((f"{_body_entity(model, int(model.geom_bodyid[g]))}/geom{g}", arch))
    return tuple(out)


def _log_robot(stream: Sink, root: str, robot: Robot, index: list[rr.TimeColumn],
               pos: np.ndarray, quat: np.ndarray) -> None:
    model = robot.mj_model
    for path, arch in _static_geometry(robot):
        stream.log(f"{root}/robot/{path}", arch, static=True)
    for b in range(1, model.nbody):
        stream.send_columns(f"{root}/robot/{_body_entity(model, b)}", indexes=index,
                            columns=rr.Transform3D.columns(translation=pos[:, b],
                                                           quaternion=quat[:, b]))


def _log_polytopes(stream: Sink, root: str, robot: Robot, log: SimLog,
                   frames: np.ndarray, jac: np.ndarray, scale: float) -> None:
    """The exact admissible set of every frame, scaled, at the EE; meshes and edges."""
    lim = robot.limits
    sv = np.linalg.svd(jac, compute_uv=False)  # (F, 3)
    bounded = sv[:, -1] > RANK_RTOL * sv[:, 0]
    mesh = exact_facet_mesh(jac, log.tau_required[frames], lim.tau_min, lim.tau_max)
    drawn = bounded & (mesh.vertex_counts > 0)
    path = f"{root}/admissible_set_exact"
    t = log.t[frames]
    for k in np.flatnonzero(~drawn):  # rare: empty (τ beyond its limits) or unbounded
        stream.set_time(TIMELINE, duration=float(t[k]))
        stream.log(path, rr.Clear(recursive=True))
    if not np.any(drawn):
        return
    frame_of_vertex = np.repeat(np.arange(len(frames)), mesh.vertex_counts)
    keep_v = drawn[frame_of_vertex]
    keep_t = np.repeat(drawn, mesh.triangle_counts)
    keep_e = np.repeat(drawn, mesh.edge_counts)
    ee = log.ee_actual[frames]  # (F, 3)
    positions = ee[frame_of_vertex[keep_v]] + scale * mesh.positions[keep_v]
    edges = ee[np.repeat(np.arange(len(frames)), mesh.edge_counts)[keep_e], None, :] \
        + scale * mesh.edges[keep_e]
    counts_v, counts_t = mesh.vertex_counts[drawn], mesh.triangle_counts[drawn]
    stream.log(path, rr.Mesh3D.from_fields(albedo_factor=POLYTOPE_RGBA), static=True)
    index = time_column(t[drawn])
    stream.send_columns(path, indexes=index, columns=[
        *rr.Mesh3D.columns(vertex_positions=positions, vertex_normals=mesh.normals[keep_v])
        .partition(counts_v),
        *rr.Mesh3D.columns(triangle_indices=mesh.triangles[keep_t]).partition(counts_t)])
    stream.log(f"{path}/edges", rr.LineStrips3D.from_fields(colors=[POLYTOPE_EDGE_RGB],
               radii=rr.Radius.ui_points(1.0)), static=True)
    stream.send_columns(f"{path}/edges", indexes=index,
                        columns=rr.LineStrips3D.columns(strips=_segments(edges))
                        .partition(mesh.edge_counts[drawn]))


def _log_largest_push(stream: Sink, root: str, log: SimLog, scale: float) -> None:
    """The largest push, static: a light arrow where and as it acts at its peak (the status
    text gives |f| and the time), so the push shows from the first frame: the viewer opens at
    the start of the timeline, where f is usually still 0."""
    f_norm = np.linalg.norm(log.f_ext[:log.steps_completed], axis=1)
    if not f_norm.size or f_norm.max() == 0.0:
        return
    k = int(np.argmax(f_norm))
    stream.log(f"{root}/largest_push", rr.Arrows3D(
        origins=[log.ee_actual[k]], vectors=[scale * log.f_ext[k]], colors=[LARGEST_PUSH_RGB],
        radii=rr.Radius.ui_points(ARROW_UI_POINTS)), static=True)


def log_scene(stream: Sink, root: str, robot: Robot, log: SimLog,
              record_hz: float, scale: float) -> None:
    """Links, EE point, force arrow and admissible set at ``record_hz``; the paths and the
    largest push once."""
    every = max(1, round(1.0 / (record_hz * log.dt_s)))
    frames = np.arange(0, log.steps_completed, every)
    if not frames.size:
        return
    t = log.t[frames]
    pos, quat, jac = _kinematics(robot, log.q[frames])
    index = time_column(t)
    _log_robot(stream, root, robot, index, pos, quat)
    stream.send_columns(f"{root}/ee", indexes=index,
                        columns=rr.Points3D.columns(positions=log.ee_actual[frames]))
    stream.log(f"{root}/force", rr.Arrows3D.from_fields(
        colors=[FORCE_NORM.color], radii=rr.Radius.ui_points(ARROW_UI_POINTS)), static=True)
    stream.send_columns(f"{root}/force", indexes=index, columns=rr.Arrows3D.columns(
        origins=log.ee_actual[frames], vectors=scale * log.f_ext[frames]))
    _log_largest_push(stream, root, log, scale)
    if robot.task_dim == 3:  # a planar task space has no 3-D set to draw
        _log_polytopes(stream, root, robot, log, frames, jac, scale)
    stream.log(f"{root}/ee_planned_path", rr.LineStrips3D([log.ee_planned],
               colors=[PLANNED_PATH_RGB]), static=True)
    stream.log(f"{root}/ee_actual_path", rr.LineStrips3D([log.ee_actual],
               colors=[ACTUAL_PATH_RGB]), static=True)
