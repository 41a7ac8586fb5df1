"""What a report run plans and simulates, and what ``--quick`` changes.

:class:`Settings` holds the sizes of a run: the paper's N = 10 intervals over T = 1 s (§7:
11 mesh points), its six objectives, no payload and its 2 kg (§7.2.2), both solvers (§7.1),
the directions g_F is planned for (Fig. 10), the perturbed initial guesses of Fig. 8, the
timing repeats. ``--quick`` is a CI-sized run whose every verdict line says so (N = 4).

Every plan goes through :func:`rfp_sim.reproduce.pipelines.pipeline_plan` (the plan cache,
with the solver's history), so the sections share them and a re-run solves nothing.
:func:`report_plan` is a plan of *our* pipeline — the tracked plans the scenarios and the demo
use (:func:`rfp_sim.planners.tracking.tracking_plan` makes the same ones).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.reproduce.pipelines import OURS, PAPER, Pipeline, pipeline_plan_or_error

#: The paper's 2 kg cylindrical payload (§7.2.2) [kg].
PAYLOAD_KG = 2.0
#: The paper's number of intervals (§7).
PAPER_INTERVALS = 10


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
RIGHT = ConeDirection("from the right (270°)", angle_deg=270.0)
DOWN = ConeDirection("downward (0, 0, −1)", vector=(0.0, 0.0, -1.0))
UP = ConeDirection("upward (0, 0, +1)", vector=(0.0, 0.0, 1.0))


@dataclass(frozen=True)
class Settings:
    """What a run plans, simulates and times (``--quick`` is the smaller one)."""

    intervals: int
    objectives: tuple[str, ...]  # the paper's names (g_B is each pipeline's own)
    payloads_kg: tuple[float, ...]
    solvers: tuple[str, ...]  # §7.1
    gf_direction: ConeDirection  # the g_F of Figs 7 and 8 and of §7.1
    impulse_directions: tuple[ConeDirection, ...]  # Fig. 10 (g_F planned for each)
    perturbed_starts: int  # Fig. 8: initial guesses besides the default one
    solve_repeats: int  # §7.1: timed solves per problem
    solve_budget_cpu_s: float  # §7.1: a problem whose first solve took more is timed once
    paper_finite_differences: bool  # the paper pipeline's FD gradients (§7.1)
    objective_repeats: int  # §7.4, Table 3
    operation_repeats: int  # §7.4, Table 4, per node
    validation_objectives: tuple[str, ...]
    validation_directions: int  # horizontal push directions per plan, controller and push

    def describe(self) -> str:
        return (f"N = {self.intervals} intervals (T = 1 s); objectives "
                f"{', '.join(self.objectives)}; payloads "
                f"{', '.join(f'{p:g} kg' for p in self.payloads_kg)}; solvers "
                f"{', '.join(self.solvers)}; g_F cone directions "
                f"{'; '.join(d.label for d in self.impulse_directions)}; "
                f"{self.perturbed_starts} perturbed initial guesses per objective (Fig. 8); "
                f"{self.solve_repeats} timed solves per problem (§7.1); validation on "
                f"{', '.join(self.validation_objectives)} x {self.validation_directions} "
                "directions x 2 controllers x 2 pushes")

    def quick_note(self) -> str:
        """What a verdict line of this run says when its N is not the paper's ("" if it
        is)."""
        if self.intervals == PAPER_INTERVALS:
            return ""
        return (f"--quick: N = {self.intervals}, not the paper's {PAPER_INTERVALS}"
                + ("" if self.paper_finite_differences else
                   "; the paper pipeline with exact derivatives"))

    def pipelines(self) -> tuple[Pipeline, Pipeline]:
        """(paper, ours) of this run: the paper pipeline without its finite differences in
        a quick run."""
        paper = PAPER if self.paper_finite_differences else replace(
            PAPER, finite_differences=False, label="paper pipeline (exact derivatives)")
        return paper, OURS


FULL = Settings(intervals=PAPER_INTERVALS, objectives=("gA", "gB", "gC", "gD", "gE", "gF"),
                payloads_kg=(0.0, PAYLOAD_KG), solvers=("ipopt", "sqp"), gf_direction=FRONT,
                impulse_directions=(FRONT, LEFT, BACK, RIGHT, DOWN, UP), perturbed_starts=5,
                solve_repeats=5, solve_budget_cpu_s=120.0, paper_finite_differences=True,
                objective_repeats=20, operation_repeats=10,
                validation_objectives=("gA", "gD", "gE"), validation_directions=16)
QUICK = Settings(intervals=4, objectives=("gA", "gC", "gD", "gE", "gF"),
                 payloads_kg=(0.0, PAYLOAD_KG), solvers=("ipopt", "sqp"), gf_direction=FRONT,
                 impulse_directions=(FRONT, UP), perturbed_starts=5, solve_repeats=5,
                 solve_budget_cpu_s=20.0, paper_finite_differences=False,
                 objective_repeats=5, operation_repeats=3,
                 validation_objectives=("gA", "gE"), validation_directions=4)


def settings(quick: bool) -> Settings:
    return QUICK if quick else FULL


def report_plan(robot: Robot, objective: str, intervals: int, *, use_cache: bool = True,
                cone: ConeDirection | None = None) -> Trajectory:
    """One plan of our pipeline with interior point (module docstring); a failed solve is an
    :class:`~rfp_sim.errors.RfpSimError` naming the objective."""
    return plan_of(robot, objective, OURS, intervals, use_cache=use_cache, cone=cone)


def plan_of(robot: Robot, objective: str, pipeline: Pipeline, intervals: int, *,
            solver: str = "ipopt", use_cache: bool = True,
            cone: ConeDirection | None = None) -> Trajectory:
    """One plan of ``pipeline`` (g_F planned for ``cone``, by default :data:`FRONT`); a
    failed solve is an :class:`~rfp_sim.errors.RfpSimError` naming it."""
    return pipeline_plan_or_error(robot, objective, pipeline, intervals, solver=solver,
                                  use_cache=use_cache,
                                  cone_kwargs=(cone or FRONT).plan_kwargs())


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
