r"""The demo's headline: what the simulation did to each plan, the prediction beside it, and the
range of peaks that separates the plans in the simulator.

Verdict rule (:mod:`rfp_sim.sim.verdict`): a plan **resists** the push when no joint saturates
and the EE tracking error stays within the failure bound (50 mm); otherwise it *saturated but
held its path*, *failed* (thrown off its path: EE error above the bound or a runaway; or
saturated 100 ms in a row), or the simulation *diverged* numerically. The headline prints, for
each plan, that simulated verdict, then — labelled ``prediction:`` — the exact directional
margin over the push at the reference (the ``static`` prediction of the onset,
:func:`rfp_sim.prediction.predict_onset`) with its error against the simulated onset and, where
the prediction's validity check flags it, the flag and its reason.

Simulated onset: the smallest impulse peak [N] at which the closed loop commands a torque
outside the limits at some step, by bisection in MuJoCo
(:func:`rfp_sim.prediction.saturation_onset`, relative bracket
:data:`~rfp_sim.prediction.ONSET_RTOL`) with
the demo's own push shape, controller, step and horizon (the bisection window runs to the
plan's end, as the demo's runs do). With the first plan seen to saturate at a and the second
seen not to at b > a (the ends of their brackets), the simulation shows the first plan
saturating and the second not for peaks in [a, b] — assuming saturation is monotone in the
peak, which the bisection assumes too; printed as whole newtons inside [a, b]. There is no such
range when the first plan's onset is not below the second's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from rfp_sim.errors import RfpSimError
from rfp_sim.prediction import ONSET_RTOL, OnsetPrediction
from rfp_sim.sim.shown import shown_pair

if TYPE_CHECKING:
    from rfp_sim.model.robot import Robot
    from rfp_sim.plan.trajectory import Trajectory
    from rfp_sim.sim.verdict import RunVerdict

class Onset(NamedTuple):
    """A plan's simulated saturation onset [N]: the final bracket, or why there is none."""

    low_n: float  # largest peak tried that did not saturate (nan if none)
    high_n: float  # smallest peak tried that saturated (nan if none)
    simulations: int
    problem: str  # "" if found

    @property
    def found(self) -> bool:
        return not self.problem

    @property
    def onset_n(self) -> float:
        return 0.5 * (self.low_n + self.high_n)


def simulated_onset(robot: Robot, traj: Trajectory, u: np.ndarray,
                    center_s: float, width_s2: float) -> Onset:
    """Bisection in MuJoCo of the impulse peak along unit ``u`` (3,) at which ``traj``
    saturates under the default controller (module docstring)."""
    from rfp_sim.controllers import default_controller
    from rfp_sim.prediction import ImpulsePush, saturation_onset
    from rfp_sim.sim import SimConfig

    push = ImpulsePush(width_s2)
    tail_s = max(float(traj.t[-1]) - (center_s + push.window()[1]), 0.0)
    try:
        res = saturation_onset(robot, traj, default_controller(robot), u, center_s, push=push,
                               rtol=ONSET_RTOL, tail_s=tail_s, config=SimConfig())
    except RfpSimError as e:
        return Onset(float("nan"), float("nan"), 0, str(e))
    return Onset(res.onset_low_n, res.onset_high_n, res.simulations, "")


def separating_range(onsets: Mapping[str, Onset]) -> tuple[int, int] | None:
    """[a, b] [N], whole newtons, over which the first of two plans was seen to saturate and
    the second not (module docstring), or None."""
    first, second = list(onsets.values())[:2]
    if not (first.found and second.found):
        return None
    lo, hi = math.ceil(first.high_n), math.floor(second.low_n)
    return (lo, hi) if lo <= hi else None


def headline(peak_n: float, u: np.ndarray, verdicts: Mapping[str, RunVerdict],
             predictions: Mapping[str, OnsetPrediction], onsets: Mapping[str, Onset]) -> str:
    """The lines printed under the demo's table (module docstring)."""
    lines = [f"\n{peak_n:g} N impulse along ({', '.join(f'{x:.2f}' for x in u)}) — what the "
             "simulation did:"]
    for name, verdict in verdicts.items():
        prediction, onset = predictions[name], onsets[name]
        margin = prediction.onset_n
        says = "saturates" if margin < peak_n else "does not saturate"
        margin_text, peak_text = shown_pair(margin, peak_n)
        if onset.found:
            rel = margin / onset.onset_n - 1.0
            side = "optimistic" if rel > 0 else "conservative"
            error = (f"; simulated onset {onset.onset_n:.0f} N, prediction error "
                     f"{100.0 * rel:+.1f} % ({side})")
        else:
            error = f"; no simulated onset ({onset.problem})"
        lines += [f"  {name}: {verdict.headline()}",
                  f"  {' ' * len(name)}  prediction: exact margin over the push at the "
                  f"reference {margin_text} N -> {says} at {peak_text} N{error}"
                  + ("" if prediction.reliable else
                     f" [flagged: {prediction.validity.reason}]")]
    names = list(verdicts)[:2]
    span = separating_range(onsets)
    bisect = f"bisection in MuJoCo to {100 * ONSET_RTOL:g} %"
    if span is None:
        lines.append(f"Simulated onsets ({bisect}): "
                     + ", ".join(f"{n} {o.onset_n:.0f} N" if o.found else f"{n} none"
                                 for n, o in onsets.items())
                     + f" -> no peak at which {names[0]} saturates and {names[1]} holds")
    else:
        lo, hi = span
        where = "inside" if lo <= peak_n <= hi else "outside"
        first, second = onsets[names[0]], onsets[names[1]]
        lines.append(f"Simulated onsets ({bisect}): {names[0]} {first.onset_n:.0f} N, "
                     f"{names[1]} {second.onset_n:.0f} N -> for peaks in [{lo}, {hi}] N the "
                     f"simulation shows {names[0]} saturating and {names[1]} not "
                     f"({peak_n:g} N is {where} that range)")
    return "\n".join(lines)
