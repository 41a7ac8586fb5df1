"""A study row's onset columns: the predicted onset of its push, and optionally the measured one.

For an ``impulse`` episode — a Gaussian push of known direction, centre and width and a peak
that only scales it — the row carries

- ``predicted_onset_n`` [N]: the ``static`` prediction of :mod:`rfp_sim.prediction` (the exact
  residual set over the push's run) for the episode's plant, plan, controller and push;
- ``predicted_onset_flags``: the checks that flag it (comma-separated names from
  :data:`rfp_sim.prediction.FLAGS`; empty when none fired) and ``predicted_onset_reason``,
  their reasons;
- ``measured_onset_n`` [N]: the smallest peak at which the same closed loop saturates,
  bisected in MuJoCo to 0.5 % (:func:`rfp_sim.prediction.saturation_onset`) — only when the
  study asks for it (``measure_onset``: a bisection runs the closed loop once per halving of
  its bracket, per direction); NaN otherwise.

None of them depends on the peak or the replicate, so each process computes them once per
plan and setting of everything else (:func:`onset_columns` keeps them). Other disturbances
have no single push to predict: NaN and empty strings. A prediction or bisection that cannot
be made (a push outside the plan) gives NaN with the error as the reason, a bisection that
finds no bracket (a reference that saturates unpushed) a NaN measured onset; the episode
itself is unaffected.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import numpy as np

from rfp_sim.disturbance.profiles import resolve_direction
from rfp_sim.disturbance.specs import DisturbanceSpec
from rfp_sim.env.setup import EpisodeParts
from rfp_sim.errors import RfpSimError
from rfp_sim.prediction import ImpulsePush, OnsetPredictor, saturation_onset

#: The columns this module fills, in schema order.
COLUMNS = ("predicted_onset_n", "predicted_onset_flags", "predicted_onset_reason",
           "measured_onset_n")

_done: dict[Hashable, dict[str, Any]] = {}  # per process: the columns of a key


def no_onset() -> dict[str, Any]:
    """The columns of a row without a push to predict."""
    nan = float("nan")
    return {"predicted_onset_n": nan, "predicted_onset_flags": "",
            "predicted_onset_reason": "", "measured_onset_n": nan}


def onset_columns(key: Hashable, parts: EpisodeParts, disturbance: DisturbanceSpec, *,
                  measure: bool) -> dict[str, Any]:
    """The onset columns (module docstring) of an episode with ``parts`` and ``disturbance``;
    ``key`` names everything they depend on but the peak (computed once per key)."""
    if disturbance.name != "impulse":
        return no_onset()
    slot = (key, measure)
    if slot not in _done:
        if len(_done) > 256:
            _done.clear()
        _done[slot] = _compute(parts, disturbance, measure)
    return dict(_done[slot])


def _compute(parts: EpisodeParts, disturbance: DisturbanceSpec, measure: bool
             ) -> dict[str, Any]:
    p = disturbance.params
    push = ImpulsePush(float(p["width"]))  # type: ignore[arg-type]
    traj, loop = parts.trajectory, parts.loop
    t_s = float(traj.t[0] + float(p["center"]))  # type: ignore[arg-type]
    out = no_onset()
    try:
        u = resolve_direction(p["direction"])
        predictor = OnsetPredictor(parts.robot, traj, loop.controller, t_s, push=push,
                                   config=loop.config)
        static = predictor.predict(u, "static")
    except (RfpSimError, np.linalg.LinAlgError) as err:
        return {**out, "predicted_onset_reason": f"error: {err}"}
    out.update(predicted_onset_n=static.onset_n,
               predicted_onset_flags=",".join(static.validity.flags),
               predicted_onset_reason=static.validity.reason)
    if measure:
        try:
            measured = saturation_onset(parts.robot, traj, loop.controller, u, t_s, push=push,
                                        config=loop.config)
        except RfpSimError:  # no bracket (e.g. saturated unpushed): no measured onset
            return out
        out["measured_onset_n"] = measured.onset_n
    return out
