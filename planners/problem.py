r"""What to plan: the task on the whiteboard, the bounds, the objective and the solver.

This module only *describes* a problem (rockit style): :mod:`rfp_sim.planners.transcription` turns a
:class:`PlanningProblem` into an NLP and :mod:`rfp_sim.planners.solve.single` solves it. Everything here is
a
frozen dataclass of plain numbers and names, so a problem can be stored in a trajectory's
``meta`` and compared.

Task (paper §6.2.1, docs/design.md §4): the EE point starts at :math:`p_I` and ends at
:math:`p_F`, both given in the whiteboard's in-plane coordinates (s, t) [m], so they lie on its
plane by construction; at every node it stays on the rectangle R. Defaults
:math:`p_I = R(-0.25, 0)` and :math:`p_F = R(0.25, 0)`: on the default board, (0.55, ∓0.25,
0.45) m, a 0.5 m stroke reached by ``kuka_lwr4`` and ``kuka_iiwa14`` with and without the 2 kg
payload (checked by the tests).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from rfp_sim.planners.cone_spec import ConeSpec
from rfp_sim.errors import RfpSimError
from rfp_sim.model.compose import DEFAULT_ROBOT
from rfp_sim.model.scene import Whiteboard
from rfp_sim.plan.trajectory import INTEGRATORS
from rfp_sim.polytope import METHODS

#: Objective names: eqs. (14)–(19) of the paper plus ``gB_sym``, the corrected eq. (15).
OBJECTIVES = ("gA", "gB", "gB_sym", "gC", "gD", "gE", "gF")
#: Objectives that depend on a force polytope (the ``polytope`` method applies to them).
POLYTOPE_OBJECTIVES = ("gD", "gE", "gF")
SOLVERS = ("ipopt", "sqp")
#: Hessian of the Lagrangian: exact (CasADi AD) or L-BFGS with 10 pairs (the paper's setup).
HESSIANS = ("exact", "limited-memory")
BASELINES = (None, "paper")
#: Default task: p_I and p_F in whiteboard coordinates (s, t) [m].
DEFAULT_START_ST_M = (-0.25, 0.0)
DEFAULT_END_ST_M = (0.25, 0.0)
#: Fraction of the torque limits the plan leaves to the tracking controller's feedback.
TORQUE_HEADROOM = 0.15
#: Distance the plan keeps from each end of the joint range [rad] (the simulator's limit).
RANGE_HEADROOM_RAD = 0.02


class ProblemError(RfpSimError):
    """A planning problem is ill-posed before any solver runs (bad name, bad number)."""


def _choice(value: object, valid: tuple, name: str) -> None:
    if value not in valid:
        raise ProblemError(f"{name} {value!r} is not valid; choose one of "
                           f"{', '.join(str(v) for v in valid)}")


def _positive(value: float, name: str) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ProblemError(f"{name} must be a positive number, got {value!r}")


@dataclass(frozen=True)
class Task:
    """EE task on the whiteboard R: start and end in board coordinates (s, t) [m]."""

    whiteboard: Whiteboard = field(default_factory=Whiteboard)
    start_st_m: tuple[float, float] = DEFAULT_START_ST_M
    end_st_m: tuple[float, float] = DEFAULT_END_ST_M

    def __post_init__(self) -> None:
        board = self.whiteboard
        for name in ("start_st_m", "end_st_m"):
            s, t = (float(x) for x in getattr(self, name))
            object.__setattr__(self, name, (s, t))
            if not (np.isfinite(s) and np.isfinite(t)):
                raise ProblemError(f"task {name} must be finite, got {(s, t)}")
            if abs(s) > board.half_width_m or abs(t) > board.half_height_m:
                raise ProblemError(
                    f"task {name} = ({s:g}, {t:g}) m lies outside the whiteboard rectangle "
                    f"|s| <= {board.half_width_m:g} m, |t| <= {board.half_height_m:g} m")

    @property
    def p_start_m(self) -> np.ndarray:
        """:math:`p_I` (3,) [m], world frame."""
        return self.whiteboard.point(*self.start_st_m)

    @property
    def p_end_m(self) -> np.ndarray:
        """:math:`p_F` (3,) [m], world frame."""
        return self.whiteboard.point(*self.end_st_m)

    def to_meta(self) -> dict:
        board = asdict(self.whiteboard)
        board.pop("rgba", None)
        return {"whiteboard": board, "start_st_m": list(self.start_st_m),
                "end_st_m": list(self.end_st_m), "p_start_m": self.p_start_m.tolist(),
                "p_end_m": self.p_end_m.tolist()}


@dataclass(frozen=True)
class PlanningProblem:
    r"""A complete description of one trajectory optimisation (paper §6, docs/design.md §4).

    ``intervals`` is the number of intervals N (M = N + 1 nodes), ``duration_s`` the horizon
    T [s]. ``velocity_scale`` and ``torque_scale`` shrink the model's |v| and τ limits (1 = the
    MJCF limits). ``polytope`` selects ``exact`` or ``pinv`` for g_D–g_F; ``baseline="paper"``
    selects the paper's finite-difference derivative setup
    (:mod:`rfp_sim.planners.objectives.paper_baseline`, always
    L-BFGS); ``hessian="limited-memory"`` asks for L-BFGS with the fast objectives too.
    ``integrator`` selects the kinematic defect (``trapezoidal``, the default, whose plan is a
    motion the simulator can track with exactly the planned torques at the nodes; ``euler``,
    the paper's scheme). ``one_sided`` (None: on for trapezoidal plans) bounds the motion's
    torque on both sides of each node, where a trapezoidal plan's acceleration jumps, and
    makes g_E count both sides, so that the planned margin is the one the simulation meets;
    g_F counts both sides only with ``one_sided=True``.
    ``smoothing`` ε ∈ [0, 1) asks for the smoothest motion (least :math:`\sum_k h \lVert a_k
    \rVert^2`) among the plans that keep at least 1 − ε of the objective's improvement over
    the g_A plan of the same problem (:mod:`rfp_sim.planners.solve.tie_break`; 0, the paper's problem, by
    default). The ball objectives are flat in the motion of joints whose columns hardly bound
    the ball (the LWR's wrist), so the optimiser may leave them zig-zagging from node to node.
    ``torque_headroom`` r ∈ [0, 1) bounds every planned torque (τ_k, g(q_M) and the one-sided
    torques) by (1 − r)(τ_min, τ_max), leaving r of each limit to the tracking controller's
    feedback, while the objectives' residuals and margins keep the full limits (0 is the
    paper's bound; the default :data:`TORQUE_HEADROOM`). ``range_headroom_rad`` keeps every
    q_k that far inside the joint range [rad], where the simulated joint's limit acts (0: the
    full range; default :data:`RANGE_HEADROOM_RAD`).
    """

    robot: str = DEFAULT_ROBOT
    payload_kg: float = 0.0
    objective: str = "gA"
    intervals: int = 10
    duration_s: float = 1.0
    task: Task = field(default_factory=Task)
    polytope: str = "exact"
    cone: ConeSpec = field(default_factory=ConeSpec)
    velocity_scale: float = 1.0
    torque_scale: float = 1.0
    torque_headroom: float = TORQUE_HEADROOM
    range_headroom_rad: float = RANGE_HEADROOM_RAD
    solver: str = "ipopt"
    hessian: str = "exact"
    baseline: str | None = None
    max_iter: int = 500
    tol: float = 1e-6
    integrator: str = "trapezoidal"
    smoothing: float = 0.0
    one_sided: bool | None = None

    def __post_init__(self) -> None:
        _choice(self.objective, OBJECTIVES, "objective")
        _choice(self.integrator, INTEGRATORS, "integrator")
        _choice(self.one_sided, (None, True, False), "one_sided")
        if self.one_sided and self.integrator != "trapezoidal":
            raise ProblemError("one_sided margins apply to trapezoidal plans (an Euler plan's "
                               "node torque is not the torque of a motion); use "
                               "integrator='trapezoidal' or one_sided=False")
        for name in ("smoothing", "torque_headroom"):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.0 <= value < 1.0):
                raise ProblemError(f"{name} must be a fraction in [0, 1), got {value!r}")
        _choice(self.polytope, METHODS, "polytope method")
        _choice(self.solver, SOLVERS, "solver")
        _choice(self.hessian, HESSIANS, "hessian")
        _choice(self.baseline, BASELINES, "baseline")
        if self.baseline == "paper" and self.objective not in POLYTOPE_OBJECTIVES:
            raise ProblemError(f"baseline 'paper' applies to {', '.join(POLYTOPE_OBJECTIVES)}; "
                               f"objective {self.objective!r} has exact derivatives already")
        if int(self.intervals) != self.intervals or self.intervals < 2:
            raise ProblemError(f"intervals N must be an integer >= 2, got {self.intervals!r}")
        _positive(self.duration_s, "duration_s")
        for name in ("velocity_scale", "torque_scale"):
            _positive(getattr(self, name), name)
        if not (np.isfinite(self.range_headroom_rad) and self.range_headroom_rad >= 0):
            raise ProblemError(f"range_headroom_rad must be a non-negative angle [rad], got "
                               f"{self.range_headroom_rad!r}")
        if not (np.isfinite(self.payload_kg) and self.payload_kg >= 0):
            raise ProblemError(f"payload_kg must be a non-negative mass, got {self.payload_kg!r}")
        if self.objective == "gF":
            self.cone.axes(self.num_points)  # a per-node cone must have M vectors
        if int(self.max_iter) < 1:
            raise ProblemError(f"max_iter must be >= 1, got {self.max_iter!r}")
        _positive(self.tol, "tol")

    @property
    def num_points(self) -> int:
        """M = N + 1 nodes."""
        return int(self.intervals) + 1

    @property
    def one_sided_margins(self) -> bool:
        """Whether the motion's torque on both sides of each node is bounded and g_E counts
        both (``one_sided``; None, the default, means yes for trapezoidal plans)."""
        if self.one_sided is None:
            return self.integrator == "trapezoidal"
        return bool(self.one_sided)

    @property
    def objective_both_sides(self) -> bool | None:
        """Whether the objective counts the motion on both sides of each node: g_E whenever
        :attr:`one_sided_margins` holds, g_F only with ``one_sided=True``; None for objectives
        without node margins or volumes."""
        if self.objective == "gE":
            return self.one_sided_margins
        if self.objective == "gF":
            return self.one_sided is True
        return None

    @property
    def step_s(self) -> float:
        """h = T / N [s]."""
        return self.duration_s / self.intervals

    def to_meta(self) -> dict:
        """JSON-ready description for a trajectory's ``meta``."""
        return {
            "robot": self.robot, "payload_kg": self.payload_kg, "objective": self.objective,
            "intervals": int(self.intervals), "duration_s": self.duration_s,
            "polytope": self.polytope if self.objective in POLYTOPE_OBJECTIVES else None,
            "cone": asdict(self.cone) if self.objective == "gF" else None,
            "task": self.task.to_meta(), "velocity_scale": self.velocity_scale,
            "torque_scale": self.torque_scale, "torque_headroom": self.torque_headroom,
            "range_headroom_rad": self.range_headroom_rad,
            "solver": self.solver,
            "hessian": "limited-memory" if self.baseline else self.hessian,
            "baseline": self.baseline, "max_iter": int(self.max_iter), "tol": self.tol,
            "integrator": self.integrator, "smoothing": self.smoothing,
            "one_sided": self.one_sided_margins,
            "objective_both_sides": self.objective_both_sides,
        }
