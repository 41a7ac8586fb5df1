r"""Actions and rewards of the two action modes.

Action. ``force``: a ∈ [−1, 1]^m (m = the task dimension: 3, or 2 for a planar arm, on the
task axes) is the EE force :math:`f = f_{max}\,a` [N], world axes, added to the scripted
disturbance — an adversarial or learned disturbance. ``torque``: a ∈ [−1, 1]^n is a residual
joint torque :math:`\tau_{res} = s \odot a` [N·m], added to the controller's command before
saturation — a learned robust correction; s_i is the torque that alone accelerates joint i by
α = ``torque_accel_rad_s2`` at the plan's start, capped at the joint's torque limit
(:mod:`rfp_sim.env.torque_scale`), so a full-scale action means the same on every joint.

Reward of one environment step, from its physics steps k (each term in ``info["reward_terms"]``):

.. math::
    \text{tracking} = \overline{\lVert e_{EE,k} \rVert} / e_{fail}, \quad
    \text{saturation} = \text{share of (step, joint) pairs saturated}, \quad
    \text{effort} = \lVert a \rVert^2 / \dim a, \quad
    \text{failure} = [\text{terminated}], \quad
    \text{steps\_forfeited} = \text{steps left to the plan's end when it fails}

.. math::
    r = s\,\bigl(\text{tracking} + \text{saturation}
        + \text{failure}\,(w_{fail} + \bar r\,\text{steps\_forfeited})\bigr)
        - w_{effort}\,\text{effort}

with s = +1 in ``force`` mode (the disturber is paid for pushing the robot off its plan, into
saturation and failure, and pays for force) and s = −1 in ``torque`` mode (the corrector pays for
all of them); e_fail = ``max_err_ee_m``, w_effort = ``effort_weight``, w_fail =
``failure_weight``, :math:`\bar r` = :data:`STEP_PAY_BOUND`.

Failure ranks first. On a step that does not fail, tracking ≤ 1 (an EE error above e_fail is a
failure) and saturation ≤ 1, so tracking + saturation ≤ :math:`\bar r` = 2. A failure pays
every step it cuts off at that bound, plus w_fail: whenever :math:`w_{fail} > \bar r +
w_{effort}` (the defaults: 10 > 2.1), making the arm fail at a step earns the disturber more
than any way of keeping it just under the failure bounds from that step to the end, and costs
the corrector more than any error it could have tracked with instead. Without the forfeited
steps a one-off failure bonus competes with up to 2 per step for the rest of the horizon, and
an adversary that keeps the arm just short of failing can out-earn one that makes it fail.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TypeVar

import gymnasium
import numpy as np

from rfp_sim.env.settings import EpisodeSettings
from rfp_sim.env.torque_scale import torque_action_scale_nm
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot


class ActionError(RfpSimError):
    """An action of the wrong shape or with non-finite entries."""


class ActionMap:
    """Scales actions of ``settings.action_mode`` for ``robot`` into a force or a torque (the
    torque scale is that of the start pose ``q0`` (n,) [rad])."""

    def __init__(self, settings: EpisodeSettings, robot: Robot, q0: np.ndarray) -> None:
        self.mode = settings.action_mode
        self.axes = list(robot.task_axes)
        if self.mode == "force":
            self.scale = np.full(len(self.axes), float(settings.f_max_n))  # (m,) [N]
        else:  # (n,) [N·m]
            self.scale = torque_action_scale_nm(robot, q0, settings.torque_accel_rad_s2)
        dim = self.scale.shape[0]
        self.space = gymnasium.spaces.Box(-1.0, 1.0, shape=(dim,), dtype=np.float32)
        self._shape = (dim,)
        self._all_axes = self.axes == [0, 1, 2]

    def checked(self, action: object) -> np.ndarray:
        """The action as float64 (dim,) in [−1, 1] (clipped), or an :class:`ActionError`."""
        a = np.asarray(action, dtype=float)
        if a.shape != self._shape:
            raise ActionError(f"{self.mode} action must have shape {self._shape}, got {a.shape}")
        values = a.tolist()
        if not all(map(math.isfinite, values)):
            raise ActionError(f"{self.mode} action must be finite, got {values}")
        return np.minimum(np.maximum(a, -1.0), 1.0)

    def force_world(self, a: np.ndarray) -> np.ndarray | None:
        """The EE force (3,) [N] of a checked ``force`` action (dim,), or (K, 3) of K actions
        (K, dim) (None in ``torque`` mode)."""
        if self.mode != "force":
            return None
        if self._all_axes:
            return self.scale * a
        f = np.zeros((*a.shape[:-1], 3))
        f[..., self.axes] = self.scale * a
        return f

    def torque(self, a: np.ndarray) -> np.ndarray | None:
        """The residual joint torque (n,) [N·m] of a checked ``torque`` action, or (K, n) of K
        actions (None in ``force`` mode)."""
        return self.scale * a if self.mode == "torque" else None


#: Bound on tracking + saturation of a step that does not fail (module docstring).
STEP_PAY_BOUND = 2.0


def step_terms(settings: EpisodeSettings, a: np.ndarray, err_ee_m: np.ndarray,
               err_sum_m: float, saturated_cells: int, cells: int, terminated: bool,
               steps_left: int) -> dict[str, float]:
    """The terms of one step: the EE errors (B,) [m] of its physics steps and their sum
    ``err_sum_m`` [m] (as ``np.add.reduce`` sums them), the count of saturated (step, joint)
    cells among ``cells``, the checked action ``a``, whether the episode failed and how many
    environment steps were left to the plan's end after this one."""
    # a NaN error counts as a failure's (the sum is also not finite on overflow)
    total = err_sum_m if math.isfinite(err_sum_m) else \
        float(np.add.reduce(np.nan_to_num(err_ee_m, nan=settings.max_err_ee_m)))
    tracking = total / err_ee_m.size / settings.max_err_ee_m if err_ee_m.size else 0.0
    return {"tracking": tracking,
            "saturation": saturated_cells / cells if cells else 0.0,
            "effort": float(a.dot(a)) / a.size,
            "failure": float(terminated),
            "steps_forfeited": float(max(steps_left, 0)) if terminated else 0.0}


Term = TypeVar("Term", float, np.ndarray)


def total_reward(settings: EpisodeSettings, terms: Mapping[str, Term]) -> Term:
    """r from its terms (module docstring): one step's floats, or (G,) arrays of G steps."""
    sign = 1.0 if settings.action_mode == "force" else -1.0
    failure = terms["failure"] * (settings.failure_weight +
                                  STEP_PAY_BOUND * terms["steps_forfeited"])
    pay = terms["tracking"] + terms["saturation"] + failure
    return sign * pay - settings.effort_weight * terms["effort"]
