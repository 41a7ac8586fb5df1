"""The two pipelines the report runs side by side: the paper's choices and ours.

A :class:`Pipeline` is every planning and evaluation choice the paper states or we chose
differently; the report plans and evaluates each experiment with both and prints them beside
the paper's numbers.

* :data:`PAPER` — the paper's choices as far as it gives them (§6–7): the explicit Euler
  defect (eq. 9), the pseudo-inverse force polytope (eq. 2) in the objectives *and* in the
  evaluation (§7.2), no smoothing term, the torque bounds of eq. (13) with no headroom and the
  full joint range (eq. 11), g_B as written (eq. 15), and for g_D–g_F the finite-difference
  objective gradients with an L-BFGS Hessian of 10 pairs (§7.1,
  :mod:`rfp_sim.planners.objectives.paper_baseline`), each solve allowed :data:`PAPER_MAX_ITER`
  iterations. g_A–g_C get CasADi's exact derivatives: their finite differences are those of
  a smooth closed form, and our L-BFGS takes 140–890 iterations on them where the paper's
  interior point needed ~20 gradient evaluations (Table 2), so it would time our L-BFGS,
  not theirs (the deviations section measures that choice).
* :data:`OURS` — the defaults of the plans the scenarios and the demo track
  (:func:`rfp_sim.planners.tracking.tracking_plan`): trapezoidal transcription with one-sided
  margins, the exact admissible set, the smoothing tie-break, torque and joint-range
  headroom for the tracking controller, the symmetric g_B, exact derivatives.

Both use N = 10 intervals over T = 1 s (§7) unless the run is ``--quick``, the paper's 2 kg
payload (§7.2.2) and the same whiteboard task (ours: the paper gives no geometry).
:func:`pipeline_plan` plans one objective with a pipeline through the plan cache, always with
the solver's iteration history, so that every section asking for the same plan gets the same
cached file; the solve that makes a plan is its first timing sample (:mod:`.solve_timing`).
"""

from __future__ import annotations

from dataclasses import dataclass

from rfp_sim.planners.cache import cached_plan
from rfp_sim.planners.problem import RANGE_HEADROOM_RAD, TORQUE_HEADROOM
from rfp_sim.errors import PlanningFailed, RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.tracked import PLAN_INTEGRATOR, PLAN_SMOOTHING
from rfp_sim.plan.trajectory import Trajectory

#: Iterations each solve of the paper pipeline may take: what its L-BFGS runs need (with
#: exact gradients the g_E plan of this problem took 1123 IPOPT iterations, g_D 73); its
#: finite-difference runs may stop earlier, by the stagnation rule of
#: ``planners.solve.single.PAPER_STOP``.
PAPER_MAX_ITER = 1500
#: The planners' default iteration limit, ours.
OURS_MAX_ITER = 500
#: Objectives whose derivatives the paper pipeline takes by finite differences.
FD_OBJECTIVES = ("gD", "gE", "gF")


@dataclass(frozen=True)
class Pipeline:
    """Every planning and evaluation choice that differs between the paper and us."""

    name: str  # "paper" or "ours"
    label: str  # how tables and figures name it
    integrator: str  # kinematic defect: "euler" (eq. 9) or "trapezoidal"
    polytope: str  # "pinv" (eq. 2) or "exact", in the objectives and in the evaluation
    smoothing: float  # the smoothing tie-break's ε (0: none)
    torque_headroom: float  # share of the torque limits kept for feedback
    range_headroom_rad: float  # distance kept from the joint limits [rad]
    g_b: str  # objective name of g_B: "gB" (eq. 15 as written) or "gB_sym"
    finite_differences: bool  # g_D–g_F by the paper's FD gradients + L-BFGS
    max_iter: int

    def objective(self, name: str) -> str:
        """The planner's objective for the paper's name (g_B is ours or the paper's)."""
        return self.g_b if name in ("gB", "gB_sym") else name

    def plan_kwargs(self, objective: str, solver: str) -> dict:
        """Keywords of :func:`rfp_sim.planners.cache.cached_plan` for ``objective`` with ``solver``."""
        kwargs: dict = {"solver": solver, "integrator": self.integrator,
                        "polytope": self.polytope, "smoothing": self.smoothing,
                        "torque_headroom": self.torque_headroom,
                        "range_headroom_rad": self.range_headroom_rad,
                        "max_iter": self.max_iter}
        if self.finite_differences and objective in FD_OBJECTIVES:
            kwargs["baseline"] = "paper"
        return kwargs

    def describe(self) -> str:
        g_d = ("finite-difference gradients + L-BFGS (10 pairs) for g_D–g_F, exact for "
               "g_A–g_C" if self.finite_differences else "exact derivatives (CasADi)")
        return (f"{self.integrator} defects, {self.polytope} polytope in objectives and "
                f"evaluation, smoothing {self.smoothing:g}, torque headroom "
                f"{self.torque_headroom:g}, joint-range headroom {self.range_headroom_rad:g} "
                f"rad, g_B = {self.g_b}, {g_d}, at most {self.max_iter} iterations")


PAPER = Pipeline("paper", "paper pipeline", integrator="euler", polytope="pinv",
                 smoothing=0.0, torque_headroom=0.0, range_headroom_rad=0.0, g_b="gB",
                 finite_differences=True, max_iter=PAPER_MAX_ITER)
OURS = Pipeline("ours", "our pipeline", integrator=PLAN_INTEGRATOR, polytope="exact",
                smoothing=PLAN_SMOOTHING, torque_headroom=TORQUE_HEADROOM,
                range_headroom_rad=RANGE_HEADROOM_RAD, g_b="gB_sym",
                finite_differences=False, max_iter=OURS_MAX_ITER)
PIPELINES = (PAPER, OURS)


def pipeline_plan(robot: Robot, objective: str, pipeline: Pipeline, intervals: int, *,
                  solver: str = "ipopt", use_cache: bool = True,
                  cone_kwargs: dict | None = None) -> Trajectory:
    """One plan of ``pipeline`` (raises :class:`~rfp_sim.errors.PlanningFailed`; the cache
    remembers a failure and replays it). ``cone_kwargs`` are g_F's cone keywords."""
    from rfp_sim.reproduce.solve_timing import timed_plan

    name = pipeline.objective(objective)
    kwargs = {"intervals": intervals, **pipeline.plan_kwargs(name, solver)}
    if name == "gF":
        kwargs.update(cone_kwargs or {})

    def plan() -> Trajectory:
        return cached_plan(robot, name, use_cache=use_cache, remember_failure=True,
                           history=True, **kwargs)

    if not use_cache:
        return plan()
    traj = timed_plan(robot, name, plan, **kwargs)
    assert isinstance(traj, Trajectory)
    return traj


def pipeline_plan_or_error(robot: Robot, objective: str, pipeline: Pipeline, intervals: int,
                           **kwargs: object) -> Trajectory:
    """:func:`pipeline_plan`, a failed solve turned into an :class:`RfpSimError` naming it."""
    try:
        return pipeline_plan(robot, objective, pipeline, intervals, **kwargs)  # type: ignore[arg-type]
    except PlanningFailed as e:
        raise RfpSimError(f"planning {objective} ({pipeline.label}) on {robot.name} failed: "
                          f"{e}") from e
