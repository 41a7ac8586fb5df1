r"""The full-scale residual torque of each joint in ``torque`` mode: equal joint accelerations.

A torque action a ∈ [−1, 1]^n is the residual :math:`\tau_{res} = s \odot a` [N·m] added to
the computed-torque command. With the controller's model equal to the plant, the closed loop's
joint error obeys :math:`\ddot e + K_d \dot e + K_p e (+ K_i \textstyle\int e) = M(q)^{-1}
\tau_{res}`, so what an action does to joint i is an acceleration, and a share of each joint's
torque limit is the wrong unit: the wrist's inertia is thousands of times smaller than the
shoulder's, and the same share of torque spins it thousands of times faster. The scale is

.. math::
    s_i = \min\!\left(\frac{\alpha}{(M(q_0)^{-1})_{ii}},\ \tau_{lim,i}\right), \qquad
    \tau_{lim,i} = \min(|\tau_{min,i}|, |\tau_{max,i}|)

with α = ``torque_accel_rad_s2`` [rad/s²] and q_0 the plan's first node: a full-scale action on
joint i alone accelerates joint i by α at the start pose (1 / (M⁻¹)_ii is the inertia joint i
meets with the other joints free, never more than M_ii), capped at what the joint can exert.
α = inf gives each joint's torque limit.

The default α = 100 rad/s² (``EpisodeSettings.torque_accel_rad_s2``): a full-scale step held on
one joint moves it off its reference by at most about α/ω² = 0.04 rad at the default bandwidth
ω = 50 rad/s (the error equation above, critically damped) — a correction of the order of the
failure bound at a shoulder joint, not a throw — and uniformly random actions run whole
episodes (``tests/test_env_defaults.py``).
"""

from __future__ import annotations

import math

import numpy as np

from rfp_sim.model.robot import Robot


def torque_action_scale_nm(robot: Robot, q0: np.ndarray, accel_rad_s2: float) -> np.ndarray:
    """The full-scale residual torque s (n,) [N·m] of each joint (module docstring)."""
    lim = robot.limits
    tau_lim = np.minimum(np.abs(lim.tau_min), np.abs(lim.tau_max))  # (n,) [N·m]
    if math.isinf(accel_rad_s2):
        return tau_lim.astype(float)
    m_inv_diag = np.diag(np.linalg.inv(robot.mass_matrix(q0)))  # (n,) [1/(kg m²)]
    return np.minimum(accel_rad_s2 / m_inv_diag, tau_lim)
