"""Independent reference computations shared by the tests (not rfp-sim code)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog


def lp_radius(J: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """max r s.t. the ball of radius r fits in {f : lo <= tau - Jᵀ f <= hi}, by HiGHS."""
    A = np.vstack([J.T, -J.T])
    b = np.concatenate([tau - lo, hi - tau])
    norms = np.linalg.norm(A, axis=1)
    keep = norms > 1e-12
    res = linprog([-1.0], A_ub=norms[keep, None], b_ub=b[keep], bounds=[(None, None)],
                  method="highs")
    assert res.status == 0
    return float(res.x[0])


def mujoco_inverse_dynamics(robot, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """τ = M(q) a + h(q, v) (n,) [N m] from MuJoCo's ``mj_inverse``, independent of Pinocchio
    (the robot's own ``inverse_dynamics``)."""
    import mujoco

    model = robot.mj_model
    data = mujoco.MjData(model)
    joints = [model.joint(name) for name in robot.mj_joint_names]
    qpos = np.array([j.qposadr[0] for j in joints])
    dof = np.array([j.dofadr[0] for j in joints])
    data.qpos[qpos], data.qvel[dof], data.qacc[dof] = q, v, a
    mujoco.mj_inverse(model, data)
    return data.qfrc_inverse[dof].copy()


def pinv_radius(J: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Largest origin-centred ball in the zonotope J^{+T}(τ − t), t in the torque box: the
    smallest facet offset of the scipy ConvexHull of the 2ⁿ mapped box corners."""
    import itertools

    from scipy.spatial import ConvexHull

    corners = np.array(list(itertools.product(*zip(lo, hi, strict=True))))  # (2ⁿ, n)
    hull = ConvexHull((tau - corners) @ np.linalg.pinv(J))  # rows J^{+T}(τ − t)
    return float(np.min(-hull.equations[:, -1]))


def mujoco_site_jacobian(robot, q: np.ndarray) -> np.ndarray:
    """(3, n) linear Jacobian of the EE site in world axes by MuJoCo's ``mj_jacSite``,
    independent of Pinocchio (the robot's own ``ee_jacobian``)."""
    import mujoco

    model = robot.mj_model
    data = mujoco.MjData(model)
    joints = [model.joint(name) for name in robot.mj_joint_names]
    data.qpos[[j.qposadr[0] for j in joints]] = q
    mujoco.mj_forward(model, data)
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, None, robot.mj_site_id)
    return jacp[:, [j.dofadr[0] for j in joints]]
