r"""Section 5 — do the margins mean what they claim? Saturation onset in the closed loop.

At instants along each plan (both sides of the nodes and the middle of the intervals,
:func:`rfp_sim.prediction.instants.plan_instants`, spread evenly) and along the worst direction
of the exact set there plus random unit directions, the smallest push peaking at the instant
that makes the closed loop command a torque outside the limits is bisected to 0.5 %
(:func:`rfp_sim.prediction.onset.saturation_onset`) and put beside the onset predicted by the
``exact`` set and by the ``pinv`` zonotope over the push
(:func:`rfp_sim.prediction.predict_onset`, methods ``static`` and ``pinv``). Two regimes:

* **quasi-static** — a stiff computed-torque loop (ω = 200 rad/s, critically damped, integral
  action) under a slowly ramped push (raised cosine over 150 ms): the feedback balances the
  push almost statically, so the exact set should predict the onset within 2 %;
* **impulse** — the scenarios' default controller (ω = 50 rad/s) under the paper's Gaussian
  impulse profile (w = 0.02 s²) peaking at the instant.

On a moving plan the push is near its peak for a while around t* as the margin changes, so
the prediction is over the push's whole run, :math:`\min_t s^*(t)/p(t)` at the loop's control
steps (the reference motion at t, the rest after the plan's end): the quasi-static prediction
for the whole push. Instants start at :data:`MIN_T_S`, where the push's window fits after the
plan's start (the run starts at rest there).

The relative error is (predicted − measured) / measured: > 0 where the margin promises more
than the loop delivers. For computed torque the error dynamics under a force are a critically
damped second-order system driven by :math:`M^{-1}J^T f`; a ramped force makes its feedback
torque overshoot the static balance by up to :math:`e^{-2}` ≈ 13.5 % of the ramp's increment
over :math:`2/\omega` and the arm deflects, so a soft loop under a fast push saturates below the
quasi-static prediction; the pinv zonotope contains the exact set and over-predicts.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from rfp_sim.model.robot import cached_robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.prediction import OnsetPredictor
from rfp_sim.prediction.instants import Instant, plan_instants, reference_at, worst_direction
from rfp_sim.prediction.onset import MeasuredOnset, saturation_onset
from rfp_sim.prediction.pushes import ImpulsePush, RampPush
from rfp_sim.process.worker_pool import worker_pool
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.plans import report_plan, settings
from rfp_sim.reproduce.section import Context, SectionResult, Table, Verdict, outcome_of

REGIMES = ("quasi-static", "impulse")
METHODS = ("exact", "pinv")
#: Stiff loop of the quasi-static regime [rad/s].
STIFF_BANDWIDTH_RAD_S = 200.0
#: The issue's tolerance for the exact prediction in the quasi-static regime.
QUASI_STATIC_RTOL = 0.02
SEED = 0
#: Earliest instant probed [s]: the ramp (150 ms) and most of the impulse fit before it.
MIN_T_S = 0.3


class Probe(NamedTuple):
    """One bisection: a plan, an instant, a direction, a regime (self-contained for a worker)."""

    robot: str
    plan: str
    traj: Trajectory
    t_s: float
    side: str
    direction: np.ndarray  # (3,) unit force
    kind: str  # "worst" or "random"
    regime: str


def _controller(robot: Any, regime: str) -> Any:
    from controllers import ComputedTorque, default_controller, design_gains

    if regime == "quasi-static":
        return ComputedTorque(robot, design_gains(STIFF_BANDWIDTH_RAD_S, 1.0, robot.nq,
                                                  integral=True))
    return default_controller(robot)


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
    robot = cached_robot(probe.robot, 0.0)
    push = RampPush(rise_s=0.15) if probe.regime == "quasi-static" else ImpulsePush()
    controller = _controller(robot, probe.regime)
    onset = saturation_onset(robot, probe.traj, controller, probe.direction, probe.t_s,
                             push=push)
    predictor = OnsetPredictor(robot, probe.traj, controller, probe.t_s, push=push)
    exact, pinv = (predictor.predict(probe.direction, method).onset_n
                   for method in ("static", "pinv"))
    return Outcome(onset, exact, pinv)


def probes(ctx: Context) -> list[Probe]:
    """Every bisection of the run, in report order."""
    cfg = settings(ctx.quick)
    robot = cached_robot(ctx.robot, 0.0)
    rng = np.random.default_rng(SEED)
    out = []
    for name in cfg.validation_objectives:
        traj = report_plan(robot, name, cfg.intervals, use_cache=ctx.use_cache)
        for t_s, side in spread_instants(traj, cfg.validation_instants):
            dirs = [("worst", worst_direction(robot, reference_at(traj, t_s, side)))]
            for _ in range(cfg.validation_random_directions):
                u = rng.normal(size=3)
                dirs.append(("random", u / np.linalg.norm(u)))
            for regime in REGIMES:
                out += [Probe(ctx.robot, name, traj, t_s, side, u, kind, regime)
                        for kind, u in dirs]
    return out


def _run_all(ctx: Context, todo: list[Probe]) -> list[Outcome]:
    if ctx.workers == 1 or len(todo) <= 1:
        results = []
        for i, probe in enumerate(todo):
            ctx.progress(f"bisection {i + 1}/{len(todo)}")
            results.append(run_probe(probe))
        return results
    with worker_pool(min(ctx.workers, len(todo))) as pool:
        results = []
        for i, res in enumerate(pool.imap(run_probe, todo)):
            ctx.progress(f"bisection {i + 1}/{len(todo)}")
            results.append(res)
        return results


def section(ctx: Context) -> SectionResult:
    todo = probes(ctx)
    results = _run_all(ctx, todo)
    rows = tuple((p.regime, p.plan, r.onset.t_s, p.side, p.kind,
                  r.window_exact_n, r.window_pinv_n, r.onset.onset_n,
                  100.0 * (r.window_exact_n / r.onset.onset_n - 1.0),
                  100.0 * (r.window_pinv_n / r.onset.onset_n - 1.0), r.onset.simulations)
                 for p, r in zip(todo, results, strict=True))
    probes_table = Table("validation_onsets", "Predicted vs measured saturation onset [N]",
                         ("regime", "plan", "t* [s]", "side", "direction", "exact window [N]",
                          "pinv window [N]", "measured [N]", "exact error [%]",
                          "pinv error [%]", "simulations"),
                         rows, ("{}", "{}", "{:.3f}", "{}", "{}", "{:.1f}", "{:.1f}", "{:.1f}",
                                "{:+.2f}", "{:+.2f}", "{:d}"),
                         note="Window: the onset the exact set (or the pinv zonotope) predicts "
                              "over the push's run (module text); side: the one-sided motion "
                              "whose worst direction was probed. Errors = (prediction − "
                              "measured) / measured; the measured onset is the midpoint of a "
                              "0.5 % bracket.")
    stats = []
    for regime in REGIMES:
        for j, method in ((8, "exact"), (9, "pinv")):
            err = np.array([r[j] for r in rows if r[0] == regime])
            if err.size:
                stats.append((regime, method, err.size, float(err.mean()), float(err.std()),
                              float(np.abs(err).max())))
    stats_table = Table("validation_errors", "Prediction error per regime and method [%]",
                        ("regime", "method", "probes", "mean [%]", "std [%]", "max |err| [%]"),
                        tuple(stats), ("{}", "{}", "{:d}", "{:+.2f}", "{:.2f}", "{:.2f}"))
    cfg = settings(ctx.quick)
    text = (f"Plans {', '.join(cfg.validation_objectives)} (N = {cfg.intervals}), "
            f"{cfg.validation_instants} instants each, the worst exact direction and "
            f"{cfg.validation_random_directions} random directions per instant (seed {SEED}); "
            "quasi-static: stiff computed torque (ω = 200 rad/s) and a 150 ms raised-cosine "
            "ramp; impulse: default controller (ω = 50 rad/s) and the paper's impulse profile. "
            f"Instants at or after t* = {MIN_T_S:g} s, spread over the rest of the plan. "
            "Predictions over the push's run (module "
            "docstring of `rfp_sim.reproduce.onset_validation`). Under a changing force a "
            "critically damped computed-torque loop lags and its feedback overshoots the "
            "static balance — by up to e⁻² ≈ 13.5 % of the force's change over 2/ω (0.04 s "
            "at ω = 50 rad/s, 0.01 s at 200) — and the arm deflects, so the default loop "
            "under the impulse saturates below the quasi-static prediction by the impulse "
            "regime's mean error in the table.")
    return SectionResult(key="validation",
                         title="Margin validation against the closed loop (beyond the paper)",
                         text=text, tables=(stats_table, probes_table),
                         figures=(_scatter(ctx, rows),),
                         data={"directions": [p.direction for p in todo]},
                         verdicts=(_verdict(stats),))


def _verdict(stats: list[tuple]) -> Verdict:
    by = {(s[0], s[1]): s for s in stats}
    qs, imp = by[REGIMES[0], "exact"], by.get((REGIMES[1], "exact"))
    pinv = by[REGIMES[0], "pinv"]
    evidence = (f"quasi-static: exact max |err| {qs[5]:.2f} % (mean {qs[3]:+.2f} %) over "
                f"{qs[2]} onsets, pinv mean {pinv[3]:+.2f} % (max {pinv[5]:.2f} %)")
    if imp:
        evidence += (f"; impulse + default controller: exact mean {imp[3]:+.2f} % "
                     f"(max {imp[5]:.2f} %) — the loop's transient, not the set")
    return Verdict(CLAIMS["exact_margin"], outcome_of(
        qs[5] <= 100 * QUASI_STATIC_RTOL, qs[5] <= 10.0), evidence, key="exact_margin")


def _scatter(ctx: Context, rows: tuple[tuple, ...]) -> str:
    from rfp_sim.reproduce.figures import save, subplots

    fig, axes = subplots(1, len(REGIMES), width_in=4.0, height_in=3.8)
    for ax, regime in zip(axes[0], REGIMES, strict=True):
        mine = [r for r in rows if r[0] == regime]
        measured = np.array([r[7] for r in mine])
        for j, method, marker in ((5, "exact", "o"), (6, "pinv", "x")):
            ax.plot(measured, [r[j] for r in mine], marker, ls="", label=method)
        if measured.size:
            lim = [0.0, 1.1 * max(max(r[5], r[6], r[7]) for r in mine)]
            ax.plot(lim, lim, "k--", lw=0.8)
        ax.set_title(regime)
        ax.set_xlabel("measured onset [N]")
        ax.set_ylabel("predicted over the push window [N]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return save(fig, ctx.out_dir, "validation_scatter.png")
