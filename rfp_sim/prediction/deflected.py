r"""A prediction checked against its own assumption: the plant's torque at the deflected state.

Every method predicts the command as a function of the peak s on the reference — ``static``
and ``pinv`` as if the arm stayed on it, ``linear`` with M, J and the RNEA derivatives frozen
there (:mod:`.response`). The loop's linearised response says where the arm actually is under
the push s û p(t): q = q_ref − s ε, v = v_ref − s ε̇, q̈ = a_ref − s ε̈. There the plant needs
(DESIGN.md §5, τ = τ_ID(q, v, q̈) − J(q)ᵀ f)

.. math:: \tau_d(t_j; s) = \tau_{ID}\big(q_{ref} - s\varepsilon,\; v_{ref} - s\dot\varepsilon,\;
          a_{ref} - s\ddot\varepsilon\big) - J(q_{ref} - s\varepsilon)^T \hat u\, s\, p(t_j),

the full inverse dynamics and the push's moment arms at the deflected configuration. To first
order in s this is the linear command τ_ref + s g exactly (the terms of g are its derivatives),
so what τ_d adds to ``linear`` is the second-order part the linearisation drops — above all the
change of Jᵀû with the configuration, the push's moment arm, which the linear model freezes —
and what it adds to ``static`` and ``pinv`` is also the loop's transient (lag and overshoot of
the feedback).

The check evaluates τ_d at the prediction's own onset s*, takes the secant slope
c_j = (τ_d(t_j; s*) − τ_ref(t_j)) / s* and the onset it implies, the smallest s with
τ_ref + s c outside the limits at some step (:func:`deflected_onset`). A prediction that is
consistent with the state it implies gets back its own onset; one whose assumption fails there
does not. :mod:`.validity` flags a prediction whose implied onset differs from it by more than
:data:`~rfp_sim.prediction.validity.CLAIMED_RTOL` — the accuracy a prediction of the onset
claims. It is a consistency check, one step of a fixed-point iteration, not a corrected
prediction: the arm's true deflection can grow further (the larger moment arm deflects it
more), so a check that passes does not bound the error, and one that fails says only that the
prediction's state is not the one it assumed.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from rfp_sim.model.robot import Robot
from rfp_sim.prediction.first_exit import first_exit
from rfp_sim.prediction.grid import ReferenceGrid
from rfp_sim.prediction.response import LinearResponse


class DeflectedOnset(NamedTuple):
    """The onset the plant's torque at the deflected state implies; joints from 1."""

    onset_n: float  # [N] (inf: the secant never leaves the limits)
    t_s: float  # plan time [s] of its first exit (NaN if none)
    joint: int | None  # the joint that leaves its limits first there


def deflected_torque(robot: Robot, grid: ReferenceGrid, response: LinearResponse,
                     direction: np.ndarray, peak_n: float) -> np.ndarray:
    """τ_d (J, n) [N·m] of the module docstring under the push of ``peak_n`` [N] along
    ``direction`` (3,) [world]; τ_ref itself at the steps the push has not yet reached."""
    eps, eps_dot, eps_ddot = response.motion_along(direction)  # (J, n) each, per N
    shape = grid.shape  # (J,)
    moved = np.flatnonzero(np.any(eps != 0.0, axis=1) | (shape != 0.0))  # steps with a push
    tau = grid.tau_nm.copy()  # (J, n)
    model = robot.pin_model
    data = model.createData()
    frame = robot.pin_frame_id
    u = np.asarray(direction, dtype=float)
    for j in moved:
        q = grid.q[j] - peak_n * eps[j]
        v = grid.v[j] - peak_n * eps_dot[j]
        a = grid.a[j] - peak_n * eps_ddot[j]
        jac = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        tau[j] = pin.rnea(model, data, q, v, a) - jac.T @ u * (peak_n * shape[j])
    return tau


def deflected_onset(robot: Robot, grid: ReferenceGrid, response: LinearResponse,
                    direction: np.ndarray, onset_n: float, tau_min: np.ndarray,
                    tau_max: np.ndarray) -> DeflectedOnset:
    """The onset implied by τ_d at ``onset_n`` [N] (module docstring) against the limits
    ``tau_min``, ``tau_max`` (n,) [N·m]; ``onset_n`` must be finite and positive."""
    tau = deflected_torque(robot, grid, response, direction, onset_n)  # (J, n)
    slope = (tau - grid.tau_nm) / onset_n  # (J, n) [N·m/N] the secant at s*
    s, j, i = first_exit(grid.tau_nm, slope, tau_min, tau_max)
    if i < 0:
        return DeflectedOnset(float("inf"), float("nan"), None)
    return DeflectedOnset(s, float(grid.t_s[j]), i + 1)
