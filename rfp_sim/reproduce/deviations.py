"""Section — every difference between the paper's setup and this reproduction, with its
measured effect where one can be measured.

Each row is one choice. Where the choice can be changed here, its effect is measured by
re-planning with that one choice changed from a base and comparing the report's headline
number, the g_E − g_D improvement (node mean of the difference of the largest-ball margins,
each variant evaluated with its own polytope; :mod:`.improvement`), at both payloads. The
base is the paper pipeline with exact derivatives (:data:`~.pipelines.PAPER` with
``finite_differences`` off): its finite-difference solves take minutes each, so only the
derivative choice itself is measured against the paper pipeline proper. Where a choice
cannot be changed here (Knitro, the paper's whiteboard, its inertials) the row says so; a
stated alternative stands in for the unknown whiteboard (the board 5 cm nearer the robot) to
show how much the number depends on that geometry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.model.scene import Whiteboard
from rfp_sim.plan.margins import node_margins
from rfp_sim.reproduce.pipelines import OURS, PAPER, Pipeline
from rfp_sim.reproduce.plans import plan_of, settings
from rfp_sim.reproduce.section import Cell, Context, SectionResult, Table

#: The stand-in for the paper's unknown whiteboard: ours moved this far towards the base [m].
BOARD_SHIFT_M = 0.05


class Variant(NamedTuple):
    """One choice changed from the base: a pipeline and how to load the robot."""

    choice: str
    paper: str
    ours: str
    pipeline: Pipeline
    robot: Callable[[str, float], Robot]


def _load(name: str, kg: float) -> Robot:
    return Robot.load(name, payload_kg=kg)


def _nearer_board(name: str, kg: float) -> Robot:
    board = Whiteboard()
    x, y, z = board.center_m
    return Robot.load(name, payload_kg=kg,
                      whiteboard=replace(board, center_m=(x - BOARD_SHIFT_M, y, z)))


def _isir(name: str, kg: float) -> Robot:
    return _load("kuka_lwr4_isir" if name == "kuka_lwr4" else name, kg)


def variants(base: Pipeline) -> list[Variant]:
    """The measurable choices, each changed alone from ``base``."""
    return [
        Variant("kinematic defect", "explicit Euler (eq. 9)", "trapezoidal, one-sided margins",
                replace(base, integrator=OURS.integrator), _load),
        Variant("polytope (objective and evaluation)", "pinv, J^{+T} (eq. 2)",
                "exact admissible set", replace(base, polytope=OURS.polytope), _load),
        Variant("smoothing tie-break", "none", f"ε = {OURS.smoothing:g}",
                replace(base, smoothing=OURS.smoothing), _load),
        Variant("torque and joint-range headroom", "none (eqs. 11, 13)",
                f"{OURS.torque_headroom:g} of τ_lim, {OURS.range_headroom_rad:g} rad",
                replace(base, torque_headroom=OURS.torque_headroom,
                        range_headroom_rad=OURS.range_headroom_rad), _load),
        Variant("LWR4+ link inertials", "the paper's (not published)",
                "our estimate (kuka_lwr4); CAD values of the ISIR description measured",
                base, _isir),
        Variant("whiteboard geometry", "not given", "ours (x = 0.55 m); stand-in: "
                f"{BOARD_SHIFT_M:g} m nearer", base, _nearer_board),
    ]


def gain(ctx: Context, pipeline: Pipeline, robot: Robot) -> float:
    """g_E − g_D node mean [N] of ``pipeline``'s plans on ``robot``, its own polytope."""
    cfg = settings(ctx.quick)
    margins = [np.asarray(node_margins(plan_of(robot, o, pipeline, cfg.intervals,
                                               use_cache=ctx.use_cache),
                                       robot, pipeline.polytope).radius_n)
               for o in ("gD", "gE")]
    return float(np.mean(margins[1] - margins[0]))


def _measured(ctx: Context, base: Pipeline, other: Pipeline,
              robots: tuple[Callable[[str, float], Robot], Callable[[str, float], Robot]]
              ) -> list[Cell]:
    cfg = settings(ctx.quick)
    cells: list[Cell] = []
    for kg in cfg.payloads_kg:
        try:
            a = gain(ctx, base, robots[0](ctx.robot, kg))
            b = gain(ctx, other, robots[1](ctx.robot, kg))
        except RfpSimError:
            cells += [None, None, None]
            continue
        cells += [a, b, b - a]
    return cells


def section(ctx: Context) -> SectionResult:
    cfg = settings(ctx.quick)
    paper, _ = cfg.pipelines()
    base = replace(paper, finite_differences=False, label="paper pipeline, exact derivatives")
    rows: list[tuple[Cell, ...]] = []
    blank: list[Cell] = [None] * (3 * len(cfg.payloads_kg))
    if paper.finite_differences:
        ctx.progress("deviations: finite differences")
        rows.append(("derivatives of g_D–g_F", "finite differences + L-BFGS (10 pairs)",
                     "exact (CasADi)", "measured: the paper pipeline against its exact-"
                     "derivative base", *_measured(ctx, paper, base, (_load, _load))))
    for v in variants(base):
        ctx.progress(f"deviations: {v.choice}")
        rows.append((v.choice, v.paper, v.ours, "measured: base with this choice changed",
                     *_measured(ctx, base, v.pipeline, (_load, v.robot))))
    rows += [
        ("g_B", "eq. 15 as written (maximises |τ_lim − τ|²)",
         "gB_sym: normalised distance to both limits", "not in g_E − g_D; Fig. 7 shows both "
         "pipelines' g_B", *blank),
        ("Hessian of g_A–g_C", "L-BFGS (10 pairs)", "exact (CasADi)", "not in g_E − g_D; "
         "our IPOPT L-BFGS needs far more iterations on them than the gradient evaluations "
         "of Table 2, so it would time our L-BFGS, not the paper's", *blank),
        ("NLP solver", "Knitro (interior point, active set; version not given)",
         "IPOPT + MUMPS and sqpmethod + daqp, through CasADi 3.8",
         "not measurable (no Knitro here)", *blank),
        ("solver stop", "Knitro's defaults (not stated)",
         "tol 1e-6; paper pipeline's L-BFGS runs: stagnation stop (PAPER_STOP), ≤ "
         f"{PAPER.max_iter} iterations", "not measurable", *blank),
        ("payload", "2 kg cylinder, size and mounting not given",
         "2 kg solid cylinder at the EE point (rfp_sim.model.scene.Payload)",
         "not measurable against the paper", *blank),
        ("area under the curve", "curve through the nodes (Fig. 7)",
         "continuous motion, both sides of each node", "Fig. 7's table gives both", *blank),
        ("horizon and mesh", "T = 1 s, N = 10", f"T = 1 s, N = {cfg.intervals}",
         "same" if cfg.intervals == 10 else "--quick: N differs", *blank),
        ("machine", "i7-6700K 4.0 GHz, one thread, Julia", "this machine, shared, Python + "
         "CasADi (load printed with every timing)", "not measurable; compare ratios", *blank),
    ]
    columns = ("choice", "paper", "ours", "effect", *(
        f"{what} {kg:g} kg [N]" for kg in cfg.payloads_kg
        for what in ("g_E − g_D base", "g_E − g_D changed", "effect")))
    table = Table("deviations", "Every difference from the paper, with its effect on g_E − g_D",
                  columns, tuple(rows),
                  ("{}", "{}", "{}", "{}", *("{:.1f}" for _ in range(3 * len(cfg.payloads_kg)))),
                  note="Base: the paper pipeline with exact derivatives ("
                       + base.describe() + "); each measured row changes that one choice "
                       "(the derivatives row compares the paper pipeline proper with the "
                       "base). g_E − g_D is the node mean of the largest-ball margins' "
                       "difference, by each variant's own polytope, interior point.")
    text = ("What the reproduction does differently from the paper, and how much each "
            "difference moves the headline number (module docstring of "
            "`rfp_sim.reproduce.deviations`). Effects are not additive: each is one change "
            "from the same base.")
    return SectionResult(key="deviations", title="Deviations from the paper", text=text,
                         tables=(table,))
