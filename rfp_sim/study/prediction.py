"""What the polytope predicts for an impulse sweep: the largest peak each direction can take.

For the sweep's impulse (centre and width) the prediction is the ``static`` onset of
:mod:`rfp_sim.prediction`: the smallest peak at which the torque the reference needs, minus
Jᵀ of the push, leaves the limits at some control step of the push's run (the exact residual
set over the whole push, not only at its peak) — a peak above it cannot be balanced by the
joints, so the controller saturates.
"""

from __future__ import annotations

import numpy as np

from rfp_sim.disturbance.directions import force_direction_from_angle
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.prediction import ImpulsePush, OnsetPredictor
from rfp_sim.sim.controller import Controller


def predicted_peak_n(robot: Robot, trajectory: Trajectory, controller: Controller,
                     center_s: float, width_s2: float, angles_deg: np.ndarray) -> np.ndarray:
    """Predicted onsets [N] (A,) of the impulse of width ``width_s2`` [s²] peaking at
    t_0 + ``center_s`` for pushes from ``angles_deg`` (A,); NaN where the push has no
    component in the task space."""
    predictor = OnsetPredictor(robot, trajectory, controller,
                               float(trajectory.t[0] + center_s), push=ImpulsePush(width_s2))
    axes = list(robot.task_axes)
    angles = np.atleast_1d(np.asarray(angles_deg, dtype=float))
    out = np.full(len(angles), np.nan)  # a push with no component in the task space: NaN
    for k, angle in enumerate(angles):
        u = force_direction_from_angle(float(angle), dim=3)
        if np.linalg.norm(u[axes]) > 1e-12:
            out[k] = predictor.predict(u, "static").onset_n
    return out
