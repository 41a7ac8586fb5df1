r"""Section 5 — do the predictions mean what they claim? Saturation onset in the closed loop.

Every case is a plan (g_A, g_D, g_E: :attr:`~rfp_sim.reproduce.plans.Settings.
validation_objectives`), a horizontal push direction (the side it comes from, every
360°/:attr:`~rfp_sim.reproduce.plans.Settings.validation_directions`), a controller and a push
profile peaking at t* = :data:`T_STAR_S` (the paper's impulse centre):

* controllers (:data:`CONTROLLERS`) — the scenarios' default computed torque (error poles at
  ω = 50 rad/s, critically damped, with ∫e) and a stiff one (ω = 150 rad/s, the same form);
* pushes (:data:`PUSHES`) — the paper's Gaussian impulse (w = 0.02 s²) and a slow
  raised-cosine ramp (150 ms up to the peak and 150 ms down).

For each, the *measured onset* — the smallest peak at which the closed loop commands a torque
outside the limits, bisected in MuJoCo to 0.5 % (:func:`rfp_sim.prediction.saturation_onset`)
— is put beside the three predictions of :class:`rfp_sim.prediction.OnsetPredictor`:
``static`` (the exact residual set over the push's run), ``pinv`` (the paper's zonotope) and
``linear`` (the loop's linearised response), each with its error (predicted / measured − 1:
> 0 promises more than the loop holds) and the checks that flag it
(:mod:`rfp_sim.prediction.validity`: ``range``, ``deflection``, ``deflected``, ``zonotope``,
``unassessed``).

The verdicts' rules, fixed before any number is computed:

* **every optimistic prediction is flagged** (key ``prediction_flags``) — holds when every
  prediction more than :data:`~rfp_sim.prediction.CLAIMED_RTOL` (2 %) optimistic, of every
  method, carries a flag; fails otherwise, and the evidence counts the unflagged ones per
  method;
* **the exact margin is the onset under a quasi-static push** (claim ``exact_margin``) — over
  the quasi-static cases (stiff loop, slow ramp) the ``static`` predictions the checks leave
  unflagged are all within 2 % of the measured onset: holds; all within 10 %: partly;
  otherwise fails. The evidence says how many were flagged, and by which checks.

Each plan's range headroom (:func:`rfp_sim.prediction.range_headroom`) is reported beside:
a plan that rides within a few hundredths of a radian of a joint's range limit lets a push
drive that joint into its stop, which no prediction models (the ``range`` flag).

The bisections run on ``ctx.workers`` processes, one task per (plan, controller, push) cell.
:class:`Probe` / :func:`run_probe` bisect one push at any instant of a plan (the model
dependence section's check).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any, NamedTuple

import numpy as np

from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.directions import force_direction_from_angle
from rfp_sim.model.robot import Robot, cached_robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.prediction import (
    CLAIMED_RTOL,
    OnsetPrediction,
    OnsetPredictor,
    range_headroom,
)
from rfp_sim.prediction.instants import Instant, plan_instants
from rfp_sim.prediction.onset import MeasuredOnset, saturation_onset
from rfp_sim.prediction.pushes import ImpulsePush, PushProfile, RampPush
from rfp_sim.process.worker_pool import worker_pool
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.figures import save, subplots
from rfp_sim.reproduce.plans import report_plan, settings
from rfp_sim.reproduce.section import Context, SectionResult, Table, Verdict, outcome_of

#: Controllers of the validation: bandwidth ω [rad/s] of computed torque (ζ = 1, with ∫e).
CONTROLLERS: dict[str, float] = {"default": 50.0, "stiff": 150.0}
PUSHES = ("impulse", "ramp")
METHODS = ("static", "pinv", "linear")
#: The push's peak [s] from the plan's start (the paper's impulse centre).
T_STAR_S = 0.5
#: Ramp rise (and fall) time of the slow push [s].
RAMP_RISE_S = 0.15
#: The exact_margin verdict's tolerance for the quasi-static cases (holds), and for "partly".
QUASI_STATIC_RTOL, PARTLY_RTOL = CLAIMED_RTOL, 0.10
#: Earliest instant a :class:`Probe` is placed at [s]: the ramp (150 ms) and most of the
#: impulse fit before it.
MIN_T_S = 0.3
#: :class:`Probe` regimes: the controller and push of each.
REGIMES = {"quasi-static": ("stiff", "ramp"), "impulse": ("default", "impulse")}


def push_profile(name: str) -> PushProfile:
    """The push of :data:`PUSHES` named ``name``."""
    return ImpulsePush() if name == "impulse" else RampPush(rise_s=RAMP_RISE_S)


def controller_for(robot: Robot, name: str) -> Any:
    """The computed-torque controller of :data:`CONTROLLERS` named ``name`` on ``robot``."""

    return default_controller(robot, bandwidth_rad_s=CONTROLLERS[name], damping=1.0,
                              integral=True)


def angles_deg(count: int) -> np.ndarray:
    """``count`` push directions [deg] (the side a push comes from), evenly from 0°."""
    return 360.0 / count * np.arange(count)


class Cell(NamedTuple):
    """One plan, controller and push, and the directions to bisect (a worker's task)."""

    robot: str
    plan: str
    traj: Trajectory
    controller: str  # a key of CONTROLLERS
    push: str  # one of PUSHES
    angles_deg: tuple[float, ...]


class Case(NamedTuple):
    """One direction of a cell: the measured onset and the three predictions."""

    plan: str
    controller: str
    push: str
    angle_deg: float
    measured: MeasuredOnset
    predictions: tuple[OnsetPrediction, ...]  # in METHODS order

    def error(self, method: str) -> float:
        """Relative error of ``method``'s prediction, predicted / measured − 1."""
        return self.predictions[METHODS.index(method)].relative_error(self.measured.onset_n)


def run_cell(cell: Cell) -> list[Case]:
    """Bisect and predict every direction of ``cell``."""
    robot = cached_robot(cell.robot, 0.0)
    controller = controller_for(robot, cell.controller)
    push = push_profile(cell.push)
    t_s = float(cell.traj.t[0] + T_STAR_S)
    predictor = OnsetPredictor(robot, cell.traj, controller, t_s, push=push)
    out = []
    for angle in cell.angles_deg:
        u = force_direction_from_angle(angle)
        predictions = tuple(predictor.predict(u, method) for method in METHODS)
        measured = saturation_onset(robot, cell.traj, controller, u, t_s, push=push,
                                    guess_n=_guess(predictions))
        out.append(Case(cell.plan, cell.controller, cell.push, float(angle), measured,
                        predictions))
    return out


def _guess(predictions: Sequence[OnsetPrediction]) -> float | None:
    """The bisection's first guess: the linear prediction (as saturation_onset's default)."""
    onset = predictions[METHODS.index("linear")].onset_n
    return onset if np.isfinite(onset) and onset > 0 else None


def cells(ctx: Context) -> tuple[list[Cell], dict[str, Trajectory]]:
    """Every cell of the run in report order, and the plans by name."""
    cfg = settings(ctx.quick)
    robot = cached_robot(ctx.robot, 0.0)
    angles = tuple(float(a) for a in angles_deg(cfg.validation_directions))
    todo, plans = [], {}
    for name in cfg.validation_objectives:
        ctx.progress(f"validation: plan {name}")
        plans[name] = report_plan(robot, name, cfg.intervals, use_cache=ctx.use_cache)
        todo += [Cell(ctx.robot, name, plans[name], c, p, angles)
                 for c in CONTROLLERS for p in PUSHES]
    return todo, plans


def run_parallel(ctx: Context, func: Callable[[Any], Any], tasks: Sequence[Any],
                 label: str) -> list[Any]:
    """``func`` over ``tasks`` in order, on ``ctx.workers`` processes, one progress line each."""
    if ctx.workers == 1 or len(tasks) <= 1:
        results = []
        for i, task in enumerate(tasks):
            ctx.progress(f"{label} {i + 1}/{len(tasks)}")
            results.append(func(task))
        return results
    with worker_pool(min(ctx.workers, len(tasks))) as pool:
        results = []
        for i, res in enumerate(pool.imap(func, tasks)):
            ctx.progress(f"{label} {i + 1}/{len(tasks)}")
            results.append(res)
        return results


def section(ctx: Context) -> SectionResult:
    todo, plans = cells(ctx)
    cases = [case for done in run_parallel(ctx, run_cell, todo, "validation cell")
             for case in done]
    robot = cached_robot(ctx.robot, 0.0)
    headroom = {name: range_headroom(robot, traj) for name, traj in plans.items()}
    cfg = settings(ctx.quick)
    text = (f"Plans {', '.join(plans)} (N = {cfg.intervals}), {cfg.validation_directions} "
            f"horizontal push directions each (every {360 / cfg.validation_directions:g}°, "
            "the side the push comes from), peaking at "
            f"t* = {T_STAR_S:g} s; controllers: default (computed torque, ω = "
            f"{CONTROLLERS['default']:g} rad/s, ζ = 1, with ∫e) and stiff (ω = "
            f"{CONTROLLERS['stiff']:g} rad/s); pushes: the paper's impulse (w = 0.02 s²) and "
            f"a slow ramp (raised cosine, {1e3 * RAMP_RISE_S:g} ms up and down). Measured: the "
            "bisected onset in MuJoCo (0.5 % bracket, its midpoint); predicted: static, pinv "
            "and linear (`rfp_sim.prediction`), each with its error (predicted / measured − 1; "
            "> 0 is optimistic, the unsafe side) and its flags. The verdicts' rules were fixed "
            "before the numbers (module docstring of `rfp_sim.reproduce.onset_validation`): "
            "every prediction more than 2 % optimistic must carry a flag; the quasi-static "
            "cases (stiff loop, slow ramp) decide the exact-margin claim.")
    return SectionResult(
        key="validation", title="Margin validation against the closed loop (beyond the paper)",
        text=text,
        tables=(_summary_table(cases), _flag_table(cases), _headroom_table(headroom),
                _case_table(cases)),
        figures=(_scatter(ctx, cases),),
        data={"cases": [_case_record(c) for c in cases],
              "range_headroom": {k: h._asdict() for k, h in headroom.items()}},
        verdicts=(_flags_verdict(cases), _exact_margin_verdict(cases)))


def _num(x: float) -> float | None:
    """A finite number, or None (an empty cell; JSON has no infinity)."""
    return float(x) if np.isfinite(x) else None


def _flag_text(p: OnsetPrediction) -> str:
    return ", ".join(p.validity.flags) if p.validity.flags else "ok"


def _case_table(cases: Sequence[Case]) -> Table:
    rows = []
    for c in cases:
        row: list[Any] = [c.plan, c.controller, c.push, c.angle_deg, c.measured.onset_n,
                          "diverged" if c.measured.diverged else c.measured.joint]
        for p in c.predictions:
            row += [_num(p.onset_n), _num(100.0 * p.relative_error(c.measured.onset_n)),
                    _flag_text(p)]
        rows.append(tuple(row))
    columns = ["plan", "controller", "push", "from [deg]", "measured [N]", "joint"]
    formats = ["{}", "{}", "{}", "{:g}", "{:.1f}", "{}"]
    for method in METHODS:
        columns += [f"{method} [N]", f"{method} err [%]", f"{method} flags"]
        formats += ["{:.1f}", "{:+.1f}", "{}"]
    return Table("validation_onsets", "Measured saturation onset beside each prediction [N]",
                 tuple(columns), tuple(rows), tuple(formats),
                 note="Measured: bisection in MuJoCo (midpoint of a 0.5 % bracket) and the "
                      "joint that saturates first. Error = predicted / measured − 1. Flags "
                      "(`rfp_sim.prediction.validity`): range — a joint reaches its range "
                      "limit under the predicted push; deflection — the predicted deflection "
                      "exceeds 0.15 rad; deflected — the plant's torque at the deflected "
                      "state (linear response, inverse dynamics and Jacobian there) implies "
                      "an onset more than 2 % away; zonotope — pinv exceeds the exact set by "
                      "more than 2 %; ok — none fired. Each flag's reason is in results.json.")


class _Counts(NamedTuple):
    cases: int
    within: int  # |err| <= 2 %
    optimistic: int  # err > 2 %
    optimistic_unflagged: int
    conservative: int  # err < -2 %
    flagged: int
    flagged_within: int  # flagged although within 2 %
    median_unflagged_pct: float | None
    max_unflagged_pct: float | None


def _counts(cases: Iterable[Case], method: str) -> _Counts:
    err = np.array([c.error(method) for c in cases])  # (K,)
    flagged = np.array([not c.predictions[METHODS.index(method)].reliable for c in cases],
                       dtype=bool)
    tol = CLAIMED_RTOL
    opt, cons = err > tol, err < -tol
    within = ~opt & ~cons
    clean = np.abs(err[~flagged])
    return _Counts(int(err.size), int(within.sum()), int(opt.sum()), int((opt & ~flagged).sum()),
                   int(cons.sum()), int(flagged.sum()), int((within & flagged).sum()),
                   _num(float(100 * np.median(clean))) if clean.size else None,
                   _num(float(100 * clean.max())) if clean.size else None)


def _summary_table(cases: Sequence[Case]) -> Table:
    rows = []
    for method in METHODS:
        for controller in CONTROLLERS:
            for push in PUSHES:
                mine = [c for c in cases if (c.controller, c.push) == (controller, push)]
                if mine:
                    rows.append((method, controller, push, *_counts(mine, method)))
        rows.append((method, "all", "all", *_counts(cases, method)))
    return Table("validation_summary", "Prediction errors and flags per method, controller "
                 "and push (over plans and directions)",
                 ("method", "controller", "push", "cases", "within ±2 %", "optimistic > 2 %",
                  "of them unflagged", "conservative > 2 %", "flagged", "flagged within ±2 %",
                  "median abs. err unflagged [%]", "max abs. err unflagged [%]"), tuple(rows),
                 ("{}", "{}", "{}", "{:d}", "{:d}", "{:d}", "{:d}", "{:d}", "{:d}", "{:d}",
                  "{:.2f}", "{:.2f}"),
                 note="Optimistic: the prediction exceeds the measured onset by more than "
                      "2 % (it promises pushes the loop does not hold); 'of them unflagged' is "
                      "what the prediction_flags verdict counts.")


def _flag_table(cases: Sequence[Case]) -> Table:
    rows = []
    for method in METHODS:
        i = METHODS.index(method)
        seen = sorted({f for c in cases for f in c.predictions[i].validity.flags})
        for flag in seen:
            carry = [c for c in cases if flag in c.predictions[i].validity.flags]
            err = np.array([c.error(method) for c in carry])
            only = sum(c.predictions[i].validity.flags == (flag,) for c in carry)
            rows.append((method, flag, len(carry), int((err > CLAIMED_RTOL).sum()),
                         int((np.abs(err) <= CLAIMED_RTOL).sum()),
                         int((err < -CLAIMED_RTOL).sum()), only))
    return Table("validation_flags", "Which checks fired, and on what errors",
                 ("method", "flag", "cases", "optimistic > 2 %", "within ±2 %",
                  "conservative > 2 %", "the only flag"), tuple(rows),
                 ("{}", "{}", "{:d}", "{:d}", "{:d}", "{:d}", "{:d}"))


def _headroom_table(headroom: dict[str, Any]) -> Table:
    rows = tuple((name, _num(h.headroom_rad), h.joint, h.limit or None, _num(h.t_s))
                 for name, h in headroom.items())
    return Table("validation_range_headroom", "Each plan's range headroom (smallest distance "
                 "of the reference to a joint range limit)",
                 ("plan", "headroom [rad]", "joint", "limit", "t [s]"), rows,
                 ("{}", "{:.3f}", "{}", "{}", "{:.3f}"),
                 note="`rfp_sim.prediction.range_headroom`, sampled every 1 ms; joints from 1.")


def _case_record(c: Case) -> dict[str, Any]:
    m = c.measured
    return {"plan": c.plan, "controller": c.controller, "push": c.push,
            "angle_deg": c.angle_deg, "direction": m.direction,
            "measured": {"onset_n": m.onset_n, "low_n": m.onset_low_n, "high_n": m.onset_high_n,
                         "saturation_t_s": m.saturation_t_s, "joint": m.joint,
                         "diverged": m.diverged, "simulations": m.simulations},
            "predictions": {p.method: {
                "onset_n": p.onset_n, "error": p.relative_error(m.onset_n), "t_s": p.t_s,
                "joint": p.joint, "reliable": p.reliable, "flags": list(p.validity.flags),
                "reason": p.validity.reason, "deflection_rad": p.validity.deflection_rad,
                "deflected_onset_n": p.validity.deflected_onset_n} for p in c.predictions}}


def _flags_verdict(cases: Sequence[Case]) -> Verdict:
    per = {method: _counts(cases, method) for method in METHODS}
    unflagged = sum(k.optimistic_unflagged for k in per.values())
    evidence = "; ".join(f"{m}: {k.optimistic} of {k.cases} predictions more than 2 % "
                         f"optimistic, {k.optimistic_unflagged} of them unflagged "
                         f"({k.flagged_within} flagged although within 2 %)"
                         for m, k in per.items())
    return Verdict(CLAIMS["prediction_flags"], outcome_of(unflagged == 0, False), evidence,
                   key="prediction_flags", here=f"{unflagged} unflagged")


def _exact_margin_verdict(cases: Sequence[Case]) -> Verdict:
    quasi = [c for c in cases if (c.controller, c.push) == ("stiff", "ramp")]
    i = METHODS.index("static")
    clean = [c for c in quasi if c.predictions[i].reliable]
    worst = max((abs(c.error("static")) for c in clean), default=float("nan"))
    flags = sorted({f for c in quasi for f in c.predictions[i].validity.flags})
    every = max((abs(c.error("static")) for c in quasi), default=float("nan"))
    evidence = (f"stiff loop (ω = {CONTROLLERS['stiff']:g} rad/s) under the slow ramp: the "
                f"static prediction is within {100 * worst:.2f} % of the measured onset in "
                f"the {len(clean)} of {len(quasi)} cases no check flags"
                + (f"; {len(quasi) - len(clean)} flagged ({', '.join(flags)}), max |err| "
                   f"{100 * every:.1f} % with them" if len(clean) < len(quasi) else ""))
    return Verdict(CLAIMS["exact_margin"], outcome_of(
        bool(clean) and worst <= QUASI_STATIC_RTOL, bool(clean) and worst <= PARTLY_RTOL),
        evidence, key="exact_margin")


def _scatter(ctx: Context, cases: Sequence[Case]) -> str:
    fig, axes = subplots(len(CONTROLLERS), len(PUSHES), width_in=4.0, height_in=3.8)
    styles = {"static": ("o", "#4c72b0"), "pinv": ("s", "#dd8452"), "linear": ("^", "#55a868")}
    for row, controller in zip(axes, CONTROLLERS, strict=True):
        for ax, push in zip(row, PUSHES, strict=True):
            mine = [c for c in cases if (c.controller, c.push) == (controller, push)]
            measured = np.array([c.measured.onset_n for c in mine])
            top = 0.0
            for i, method in enumerate(METHODS):
                marker, color = styles[method]
                pred = np.array([c.predictions[i].onset_n for c in mine])
                flagged = np.array([not c.predictions[i].reliable for c in mine], dtype=bool)
                ok = np.isfinite(pred)
                ax.plot(measured[ok & ~flagged], pred[ok & ~flagged], marker, ls="",
                        color=color, ms=4, label=f"{method}")
                ax.plot(measured[ok & flagged], pred[ok & flagged], marker, ls="", ms=4,
                        mfc="none", color=color, label=f"{method} (flagged)")
                if ok.any():
                    top = max(top, float(pred[ok].max()), float(measured.max()))
            if top > 0:
                lim = np.array([0.0, 1.05 * top])
                ax.plot(lim, lim, "k-", lw=0.6)
                ax.fill_between(lim, lim * (1 - CLAIMED_RTOL), lim * (1 + CLAIMED_RTOL),
                                color="0.85", lw=0, label="±2 %")
            ax.set_title(f"{controller} loop ({CONTROLLERS[controller]:g} rad/s), {push}",
                         fontsize=9)
            ax.set_xlabel("measured onset [N]")
            ax.set_ylabel("predicted onset [N]")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=2)
    return save(fig, ctx.out_dir, "validation_scatter.png")


class Probe(NamedTuple):
    """One bisection at an instant of a plan (self-contained for a worker)."""

    robot: str
    plan: str
    traj: Trajectory
    t_s: float
    side: str
    direction: np.ndarray  # (3,) unit force
    kind: str  # how the direction was chosen, e.g. "worst"
    regime: str  # a key of REGIMES


class Outcome(NamedTuple):
    onset: MeasuredOnset
    window_exact_n: float  # [N] predicted over the push's run, exact set (method "static")
    window_pinv_n: float  # [N] the same for the pinv zonotope


def spread_instants(traj: Trajectory, count: int, *,
                    interior: bool = False) -> list[Instant]:
    """``count`` instants of :func:`plan_instants` from :data:`MIN_T_S` on,
    spread evenly over them: the first and last included, or (``interior``) both left out."""
    instants = [i for i in plan_instants(traj) if i.t_s >= MIN_T_S]
    points = np.linspace(0, len(instants) - 1, count + 2 if interior else count)
    pick = np.unique((points[1:-1] if interior else points).round()).astype(int)
    return [instants[i] for i in pick]


def run_probe(probe: Probe) -> Outcome:
    """The measured onset of ``probe`` and its static and pinv predictions."""
    robot = cached_robot(probe.robot, 0.0)
    controller_name, push_name = REGIMES[probe.regime]
    controller, push = controller_for(robot, controller_name), push_profile(push_name)
    onset = saturation_onset(robot, probe.traj, controller, probe.direction, probe.t_s,
                             push=push)
    predictor = OnsetPredictor(robot, probe.traj, controller, probe.t_s, push=push)
    exact, pinv = (predictor.predict(probe.direction, method).onset_n
                   for method in ("static", "pinv"))
    return Outcome(onset, exact, pinv)
