r"""The predicted saturation onset of a push of known direction and profile: one function.

A push f(t) = s û p(t) [N] (û a unit force direction in the world frame, p the unit-peak
profile of :mod:`.pushes` peaking at t*, s ≥ 0 its unknown peak) saturates the tracking loop
when a command leaves the torque limits [τ_min, τ_max] at some control step t_j of the run
(:mod:`.window`). Each method predicts the command as a function of s at the reference of
:mod:`.grid` and returns the smallest s that takes it outside the limits, with the step and
the joint where that happens first:

``static`` — the exact residual set at the reference: the loop balances the push
statically, τ(t) = τ_ref(t) − J(q_ref(t))ᵀ û s p(t), so

.. math:: s^* = \min_{j,i}\; \frac{\tau_{max,i} - \tau_{ref,i}(t_j)}{c_i(t_j)}\ [c_i > 0],\;
          \frac{\tau_{min,i} - \tau_{ref,i}(t_j)}{c_i(t_j)}\ [c_i < 0], \qquad
          c(t) = -J(q_{ref}(t))^T \hat u\, p(t)

over the whole run — min_j of the exact directional margin at t_j
(:func:`~rfp_sim.polytope.directional_margin`) divided by p(t_j), not only at the peak.

``pinv`` — the same with the paper's zonotope :math:`J^{+T}(\tau_{ref} - T)` in place of the
exact set: min_j of its directional margin over p(t_j). The zonotope's facets are not single
joints, so this method names no joint.

``linear`` — the loop's linearised response (:mod:`.response`): τ(t) ≈ τ_ref(t) + s g_û(t),
the same minimum with c = g_û. It accounts for the feedback's lag and overshoot and for the
deflection's first-order effect on the torque; in the quasi-static limit (stiff gains, slow
push) g_û → −Jᵀ û p and it becomes ``static``.

Where the reference alone commands a torque outside the limits (s* = 0) every method returns
0 at the first such step. Every prediction carries a :class:`~.validity.Validity` from the
linear response, whichever method made it: range limits and deflection at onset, the onset
the plant's torque at the deflected state implies (:mod:`.deflected`), and for ``pinv`` its
excess over the exact set; each check is flagged by the rule :mod:`.validity` states.

:class:`OnsetPredictor` holds what does not depend on the direction — the reference along the
run and the three unit responses — so each further direction costs a few (J, n) array
operations (the ``pinv`` margins a batched zonotope evaluation) and the deflected-state check,
one inverse dynamics and Jacobian per control step the push reaches; :func:`predict_onset` is
the one-shot form.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from rfp_sim.disturbance.directions import unit_vector
from rfp_sim.errors import PredictionError, RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.polytope import directional_margin
from rfp_sim.prediction.feedback import feedback_gains
from rfp_sim.prediction.first_exit import first_exit
from rfp_sim.prediction.grid import ReferenceGrid, reference_grid
from rfp_sim.prediction.pushes import PushProfile, RampPush
from rfp_sim.prediction.response import LinearResponse, linear_response
from rfp_sim.prediction.validity import Validity, assess, unassessed, zonotope_check
from rfp_sim.prediction.window import TAIL_S, RunWindow, run_window
from rfp_sim.sim import SimConfig
from rfp_sim.sim.controller import Controller

METHODS = ("static", "pinv", "linear")


@dataclass(frozen=True, eq=False)
class OnsetPrediction:
    """A predicted onset along one direction (module docstring); joints counted from 1."""

    method: str  # one of METHODS
    direction: np.ndarray  # (3,) unit force direction, world frame
    onset_n: float  # predicted smallest peak s* [N] that saturates (inf: none in the run)
    t_s: float  # plan time [s] of the first saturated step at s* (NaN if none)
    joint: int | None  # joint that saturates first (None for pinv, or if none)
    validity: Validity

    @property
    def reliable(self) -> bool:
        """False when the validity check flags the prediction (see ``validity.reason``)."""
        return self.validity.reliable

    def relative_error(self, measured_n: float) -> float:
        """(predicted − measured) / measured: > 0 where the prediction promises too much."""
        return self.onset_n / measured_n - 1.0


class OnsetPredictor:
    """Predictions for one plan, controller and push timing, along any direction.

    ``robot`` is the plant, ``controller`` tracks ``trajectory`` (its ``saturation`` limits are
    the limits that count), ``push`` (default a 150 ms :class:`~.pushes.RampPush`) peaks at
    ``t_s`` [s] of plan time; ``config`` sets the physics step and control period of the run
    it predicts (default :class:`~rfp_sim.sim.SimConfig`), ``tail_s`` how long the run goes
    on after the push.
    """

    def __init__(self, robot: Robot, trajectory: Trajectory, controller: Controller,
                 t_s: float, *, push: PushProfile | None = None,
                 config: SimConfig | None = None, tail_s: float = TAIL_S) -> None:
        trajectory.check_robot(robot)
        self.robot, self.trajectory, self.controller = robot, trajectory, controller
        self.push = push or RampPush()
        self.config = config or SimConfig()
        self.window: RunWindow = run_window(trajectory, t_s, self.push, tail_s)
        self.grid: ReferenceGrid = reference_grid(robot, trajectory, self.window, self.push,
                                                  self.config)
        self.tau_min = np.asarray(controller.saturation.tau_min, dtype=float)  # (n,) [N·m]
        self.tau_max = np.asarray(controller.saturation.tau_max, dtype=float)  # (n,) [N·m]

    @cached_property
    def _linear(self) -> tuple[LinearResponse | None, str]:
        """The unit responses, or None and the reason the linear model does not apply."""
        try:
            gains = feedback_gains(self.controller, self.robot)
        except PredictionError as e:
            return None, str(e)
        return linear_response(self.robot, self.grid, gains), ""

    @property
    def response(self) -> LinearResponse | None:
        """The loop's unit responses (computed on first use), or None when the linear model
        does not cover the controller (:attr:`unmodelled` says why)."""
        return self._linear[0]

    @property
    def unmodelled(self) -> str:
        """Why there is no linear response ("" when there is one)."""
        return self._linear[1]

    @cached_property
    def _reference_exit(self) -> tuple[int, int] | None:
        """(step, joint) of the first reference torque outside the limits, or None."""
        tau = self.grid.tau_nm
        out = (tau < self.tau_min) | (tau > self.tau_max)  # (J, n)
        steps = np.flatnonzero(out.any(axis=1))
        return None if not steps.size else (int(steps[0]), int(np.flatnonzero(out[steps[0]])[0]))

    def predict(self, direction: np.ndarray, method: str = "static") -> OnsetPrediction:
        """The ``method`` prediction (one of :data:`METHODS`) along ``direction`` (3,), a
        force direction in the world frame (normalised here)."""
        if method not in METHODS:
            raise RfpSimError(f"unknown prediction method {method!r}; valid methods: "
                              f"{', '.join(METHODS)}")
        u = unit_vector(direction, "force direction")
        if u.shape != (3,):
            raise RfpSimError(f"force direction must be a 3-vector, got {u.tolist()}")
        task = u[list(self.robot.task_axes)]  # (m,)
        if not np.linalg.norm(task) > 1e-12:
            raise PredictionError(f"a push along {u.tolist()} has no component in "
                                  f"{self.robot.name}'s task space")
        grid = self.grid
        slope = None if method == "pinv" else self._slope(u, method)  # (J, n) [N·m/N]
        saturated = self._reference_exit
        if saturated is not None:  # the reference alone leaves the limits: s* = 0
            j, i = saturated
            return OnsetPrediction(method, u, 0.0, float(grid.t_s[j]), i + 1, unassessed(
                f"the reference commands joint {i + 1} outside its torque limits at "
                f"t = {grid.t_s[j]:.3f} s without any push"))
        if slope is None:
            onset, j, joint = self._pinv(task)
        else:
            onset, j, i = first_exit(grid.tau_nm, slope, self.tau_min, self.tau_max)
            joint = i + 1 if i >= 0 else None
        t = float(grid.t_s[j]) if j >= 0 else float("nan")
        validity = unassessed(f"closed-loop response not modelled: {self.unmodelled}") \
            if self.response is None else assess(self.robot, grid, self.response, u, onset,
                                                 self.tau_min, self.tau_max)
        if method == "pinv":
            static, _, _ = first_exit(grid.tau_nm, self._slope(u, "static"), self.tau_min,
                                      self.tau_max)
            validity = zonotope_check(validity, onset, static)
        return OnsetPrediction(method, u, onset, t, joint, validity)

    def _slope(self, u: np.ndarray, method: str) -> np.ndarray:
        """c (J, n) [N·m/N]: the command's change per N of peak, −Jᵀû p (static) or g_û."""
        if method == "static":
            return -np.einsum("jki,k->ji", self.grid.jacobian, u) * self.grid.shape[:, None]
        response = self.response
        if response is None:
            raise PredictionError(f"no linear prediction: {self.unmodelled}")
        return response.along(u)[1]

    def _pinv(self, task: np.ndarray) -> tuple[float, int, None]:
        """min_j of the pinv directional margin along the task part of û over p(t_j)."""
        grid = self.grid
        pushed = np.flatnonzero(grid.shape > 0.0)  # steps where the push acts
        if not pushed.size:
            return float("inf"), -1, None
        axes = list(self.robot.task_axes)
        jac = grid.jacobian[pushed][:, axes, :]  # (P, m, n)
        scale = float(np.linalg.norm(task))  # the push of magnitude s has s·|û_task| in-plane
        margin = directional_margin(jac, grid.tau_nm[pushed], self.tau_min, self.tau_max,
                                    np.broadcast_to(task, (pushed.size, task.size)), "pinv")
        ratio = np.asarray(margin) / (scale * grid.shape[pushed])  # (P,) [N]
        k = int(np.argmin(ratio))
        return (float(ratio[k]), int(pushed[k]), None) if np.isfinite(ratio[k]) else \
            (float("inf"), -1, None)


def predict_onset(robot: Robot, trajectory: Trajectory, controller: Controller,
                  direction: np.ndarray, t_s: float, *, push: PushProfile | None = None,
                  method: str = "static", config: SimConfig | None = None,
                  tail_s: float = TAIL_S) -> OnsetPrediction:
    """The ``method`` prediction of the onset of ``push`` peaking at ``t_s`` [s] along
    ``direction`` (3,) [world] on ``trajectory`` tracked by ``controller`` (module docstring;
    arguments as :class:`OnsetPredictor` and
    :func:`~rfp_sim.prediction.onset.saturation_onset`). For several directions or methods,
    build one :class:`OnsetPredictor` and call its :meth:`~OnsetPredictor.predict`."""
    return OnsetPredictor(robot, trajectory, controller, t_s, push=push, config=config,
                          tail_s=tail_s).predict(direction, method)
