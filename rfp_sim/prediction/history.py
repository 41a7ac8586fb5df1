r"""The static prediction of a run's saturation, from the plan alone, to print beside its verdict.

It is the ``static`` method of :mod:`rfp_sim.prediction.predict` applied to a logged force
history instead of a push profile: for f(t) = s û p(t) the predicted onset s / ``push_ratio``
is min_t s*(û, t) / p(t), the same number; here the direction may change along the run
(random pushes, noise).

Along the run's scripted force history f(t) [N], at every step with f ≠ 0, the exact
admissible set *at the reference* — :math:`A(q_{ref}, \tau_{ref})` with
:math:`\tau_{ref} = M(q_{ref})\,a_{ref} + h(q_{ref}, v_{ref})`, the plan's own motion, not the
simulated state — and its directional margin :math:`s^*(t)` along f(t)/|f(t)|. The prediction
is that the loop saturates iff some |f(t)| exceeds :math:`s^*(t)`; ``push_ratio``
:math:`= \max_t |f(t)| / s^*(t)` says by how much (the push scaled by 1/ratio is the predicted
onset). It ignores the deflection the push causes, the feedback's lag and the joints' range
limits, which is why it is a prediction and is printed as one.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rfp_sim.model.robot import Robot
from rfp_sim.polytope import directional_margin
from rfp_sim.sim.log import SimLog
from rfp_sim.sim.shown import shown_pair


class StaticPrediction(NamedTuple):
    """Prediction over the pushed steps of a run (times are plan times [s])."""

    saturates: bool
    push_ratio: float  # max_t |f(t)| / s*(t)
    at_s: float  # instant of that maximum
    margin_n: float  # s*(t) there [N]
    force_n: float  # |f(t)| there [N]

    def text(self) -> str:
        """``prediction (static ...): ...`` — labelled as a prediction."""
        says = "saturates" if self.saturates else "does not saturate"
        force, margin = shown_pair(self.force_n, self.margin_n)
        ratio, _ = shown_pair(self.push_ratio, 1.0)
        return (f"prediction (static: exact admissible set at the reference): {says} — "
                f"|f| = {force} N against a margin of {margin} N along it at "
                f"t = {self.at_s:.3f} s ({ratio} x; predicted onset at "
                f"{1.0 / self.push_ratio:.3g} x this push)")


def static_prediction(robot: Robot, log: SimLog) -> StaticPrediction | None:
    """The prediction for the force history of ``log`` (module docstring); None without a
    push."""
    lim, axes = robot.limits, list(robot.task_axes)
    force_norm = np.linalg.norm(log.f_ext[:, axes], axis=1)  # (K,) task-space |f| [N]
    pushed = np.flatnonzero(force_norm > 0.0)
    if pushed.size == 0:
        return None
    jac = robot.ee_jacobians(log.q_ref[pushed])  # (P, m, n)
    tau = robot.inverse_dynamics_rows(log.q_ref[pushed], log.v_ref[pushed],
                                      log.a_ref[pushed])  # (P, n)
    margin = np.asarray(directional_margin(jac, tau, lim.tau_min, lim.tau_max,
                                           log.f_ext[pushed][:, axes], "exact"), dtype=float)
    positive = margin > 0.0
    ratio = np.full(pushed.size, np.inf)  # (P,) inf where the reference itself is outside
    ratio[positive] = force_norm[pushed][positive] / margin[positive]
    worst = int(np.argmax(ratio))
    return StaticPrediction(bool(ratio[worst] > 1.0), float(ratio[worst]),
                            float(log.t[pushed[worst]]), float(margin[worst]),
                            float(force_norm[pushed[worst]]))
