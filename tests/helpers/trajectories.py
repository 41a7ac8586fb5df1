"""Hand-made trajectories for the closed-loop tests (independent of the planners).

A minimum-jerk joint motion between two configurations, sampled at N + 1 nodes, with the
planned torques from inverse dynamics at the nodes — the same file format the planners write.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory

Q_START = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.6, 0.0])  # [rad], 7-DoF arms
Q_END = np.array([0.5, 0.8, 0.2, -1.0, 0.3, 0.5, 0.2])


def _identity(robot: Robot) -> dict:
    """The robot part of a plan's metadata, as the planners write it (content hash included)."""
    return {"robot": robot.name, "joint_names": list(robot.joint_names),
            "payload_kg": robot.payload_kg, "ee_site": robot.ee_site,
            "model_source": robot.source, "model_sha256": robot.sha256}


def min_jerk(robot: Robot, q_start: np.ndarray = Q_START, q_end: np.ndarray = Q_END, *,
             nodes: int = 10, duration_s: float = 1.0) -> Trajectory:
    """q(t) = q_0 + (q_1 − q_0)(10s³ − 15s⁴ + 6s⁵), s = t/T, on ``nodes`` + 1 mesh points."""
    t = np.linspace(0.0, duration_s, nodes + 1)
    s = t / duration_s
    dq = (q_end - q_start)[None, :]
    q = q_start + dq * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    v = dq * ((30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s)[:, None]
    a = dq * ((60 * s - 180 * s**2 + 120 * s**3) / duration_s**2)[:, None]
    tau = np.stack([robot.inverse_dynamics(q[k], v[k], a[k]) for k in range(nodes)])
    meta = {**_identity(robot), "objective": "min_jerk_fixture", "failed": False}
    return Trajectory(t, q, v, tau, meta)


def hold(robot: Robot, q: np.ndarray, duration_s: float = 1.0) -> Trajectory:
    """Stand still at ``q``: v = 0, τ = g(q) on two nodes."""
    t = np.array([0.0, duration_s])
    qs = np.tile(q, (2, 1))
    meta = {**_identity(robot), "objective": "hold"}
    return Trajectory(t, qs, np.zeros_like(qs), robot.gravity_torques(q)[None, :].copy(), meta)


def write(traj: Trajectory, path: Path) -> Path:
    return traj.save(path)


def bang_bang(robot: Robot, q_start: np.ndarray = Q_START, q_end: np.ndarray = Q_END, *,
              intervals: int = 10, duration_s: float = 1.0) -> Trajectory:
    """A trapezoidal plan: constant acceleration +a over the first half, −a over the second,
    a = 4(q_end − q_start)/T², from rest to rest; τ_k = ID(q_k, v_k, a_k) at the nodes."""
    h = duration_s / intervals
    half = intervals // 2
    accel = 4.0 * (q_end - q_start) / duration_s**2  # (n,)
    a = np.vstack([np.tile(accel, (half, 1)), np.tile(-accel, (intervals - half, 1))])
    q, v = [np.asarray(q_start, dtype=float)], [np.zeros_like(q_start, dtype=float)]
    for k in range(intervals):
        v.append(v[k] + h * a[k])
        q.append(q[k] + 0.5 * h * (v[k] + v[k + 1]))
    q_arr, v_arr = np.array(q), np.array(v)
    tau = np.stack([robot.inverse_dynamics(q_arr[k], v_arr[k], a[k]) for k in range(intervals)])
    meta = {"robot": robot.name, "joint_names": list(robot.joint_names),
            "objective": "bang_bang_fixture", "integrator": "trapezoidal"}
    return Trajectory(np.linspace(0.0, duration_s, intervals + 1), q_arr, v_arr, tau, meta)
