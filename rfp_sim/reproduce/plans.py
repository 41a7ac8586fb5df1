"""The plans the report's sections evaluate, and what ``--quick`` changes.

Every plan is the tracked kind the scenarios and the demo use (trapezoidal transcription,
the smoothing tie-break: :func:`planners.tracking.tracking_plan`), on T = 1 s, through the plan
cache (:func:`planners.cache.cached_plan`), so a re-run reuses it — and a solve that failed is
remembered as failed — and the demo's plans are the report's. The full run uses the paper's
N = 10 intervals (§7: 11 mesh points).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planners.cache import cached_plan
from rfp_sim.errors import PlanningFailed, RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.tracked import PLAN_INTEGRATOR, PLAN_SMOOTHING
from rfp_sim.plan.trajectory import Trajectory

#: The paper's 2 kg cylindrical payload (§7.2.2) [kg].
PAYLOAD_KG = 2.0


@dataclass(frozen=True)
class ConeDirection:
    """A direction g_F is planned for: ``angle_deg`` (the side a push comes from) or
    ``vector`` (the force itself, e.g. (0, 0, −1) a downward load)."""

    label: str
    angle_deg: float | None = None
    vector: tuple[float, float, float] | None = None

    def force_unit(self) -> np.ndarray:
        """Unit force (3,) of a push along this direction (world)."""
        from rfp_sim.disturbance.profiles import resolve_direction

        if self.vector is not None:
            return resolve_direction(self.vector)
        return resolve_direction(float(self.angle_deg or 0.0))

    def plan_kwargs(self) -> dict:
        if self.vector is not None:
            return {"cone_vectors": self.vector}
        return {"cone_direction_deg": float(self.angle_deg or 0.0)}


FRONT = ConeDirection("from the front (0°)", angle_deg=0.0)
LEFT = ConeDirection("from the left (90°)", angle_deg=90.0)
BACK = ConeDirection("from the back (180°)", angle_deg=180.0)
DOWN = ConeDirection("downward (0, 0, −1)", vector=(0.0, 0.0, -1.0))
UP = ConeDirection("upward (0, 0, +1)", vector=(0.0, 0.0, 1.0))


@dataclass(frozen=True)
class Settings:
    """What a run plans and simulates (``--quick`` is the smaller one)."""

    intervals: int
    objectives: tuple[str, ...]  # Fig. 7; g_F planned for :attr:`gf_direction`
    payloads_kg: tuple[float, ...]
    gf_direction: ConeDirection  # the g_F of the margins figures
    impulse_directions: tuple[ConeDirection, ...]  # Fig. 10 (g_F planned for each)
    validation_objectives: tuple[str, ...]
    validation_directions: int  # horizontal push directions per plan, evenly from 0°

    def describe(self) -> str:
        return (f"N = {self.intervals} intervals (T = 1 s); objectives "
                f"{', '.join(self.objectives)}; "
                f"payloads {', '.join(f'{p:g} kg' for p in self.payloads_kg)}; g_F cone "
                f"directions {'; '.join(d.label for d in self.impulse_directions)}; "
                f"validation on {', '.join(self.validation_objectives)} x "
                f"{self.validation_directions} directions x 2 controllers x 2 pushes")


FULL = Settings(intervals=10, objectives=("gA", "gB_sym", "gC", "gD", "gE", "gF"),
                payloads_kg=(0.0, PAYLOAD_KG), gf_direction=FRONT,
                impulse_directions=(FRONT, LEFT, BACK, DOWN, UP),
                validation_objectives=("gA", "gD", "gE"), validation_directions=16)
QUICK = Settings(intervals=4, objectives=("gA", "gD", "gE", "gF"),
                 payloads_kg=(0.0, PAYLOAD_KG), gf_direction=FRONT,
                 impulse_directions=(FRONT, UP), validation_objectives=("gA", "gE"),
                 validation_directions=4)


def settings(quick: bool) -> Settings:
    return QUICK if quick else FULL


def report_plan(robot: Robot, objective: str, intervals: int, *, use_cache: bool = True,
                cone: ConeDirection | None = None) -> Trajectory:
    """One plan of the report (module docstring); a failed solve is an :class:`RfpSimError`
    naming the objective."""
    kwargs = (cone or FRONT).plan_kwargs() if objective == "gF" else {}
    try:
        return cached_plan(robot, objective, use_cache=use_cache, remember_failure=True,
                           intervals=intervals,
                           integrator=PLAN_INTEGRATOR, smoothing=PLAN_SMOOTHING, **kwargs)
    except PlanningFailed as e:
        raise RfpSimError(f"planning {objective} on {robot.name} failed: {e}") from e


def model_caveat(robot: str) -> str:
    """Why the report's robot may differ from the paper's LWR4+ (one clause)."""
    if robot == "kuka_lwr4":
        return ("our LWR4+ link inertials are an estimate (KUKA publishes none per link; the "
                "model-dependence section repeats the key findings with CAD inertials)")
    if robot == "kuka_lwr4_isir":
        return ("the LWR4+ link inertials are the CAD values of the ISIR description, not "
                "ones identified on the paper's arm")
    return f"the robot is {robot}, not the paper's KUKA LWR4+"


def plan_label(objective: str, cone: ConeDirection | None = None) -> str:
    return f"{objective} {cone.label}" if objective == "gF" and cone else objective
