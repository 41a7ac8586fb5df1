"""Per push direction of an impulse sweep: predicted onset, measured first saturation, failure.

For a study sweeping an ``impulse`` over ``direction`` and ``peak``, per plan and swept
direction (the side the push comes from [deg]):

- the **predicted onset** [N] and whether a check flags it — the rows' ``predicted_onset_n``
  and ``predicted_onset_flags`` (:mod:`rfp_sim.study.onsets`: the ``static`` prediction);
- the **measured first saturation** [N] — the rows' ``measured_onset_n`` where the study
  measured it, else bisected here with the same function for the episode's own plant,
  controller and push (never read off the sweep's peaks);
- the **failure threshold** [N] as the sweep brackets it: the smallest failing peak and the
  largest peak below it that did not fail (NaN where the sweep has none);

and the predicted onset every :data:`DENSE_STEP_DEG` for the curve between the swept
directions, with its flags. With further sweep axes (gains, payload) each direction shows the
first setting's onsets and pools the failures of all, as the rows do not separate them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pyarrow as pa

from rfp_sim.disturbance.directions import force_direction_from_angle
from rfp_sim.env.setup import EpisodeParts, build
from rfp_sim.errors import RfpSimError
from rfp_sim.prediction import ImpulsePush, OnsetPredictor
from rfp_sim.study.episode import EpisodeTask
from rfp_sim.study.onsets import onset_columns
from rfp_sim.study.spec import StudySpec

#: Spacing of the dense predicted curve [deg].
DENSE_STEP_DEG = 5.0


class DirectionOnsets(NamedTuple):
    """One plan's onsets per swept direction (D,) and the dense prediction (K,)."""

    angles_deg: np.ndarray  # (D,) swept directions [deg], ascending
    predicted_n: np.ndarray  # (D,) static prediction [N] (NaN: none)
    flagged: np.ndarray  # (D,) bool: a check flags the prediction
    measured_n: np.ndarray  # (D,) bisected first saturation [N] (NaN: none)
    failure_n: np.ndarray  # (D,) smallest failing peak of the sweep [N] (NaN: none failed)
    held_n: np.ndarray  # (D,) largest peak below it that did not fail [N] (NaN: none)
    top_peak_n: float  # largest peak of the sweep [N]
    dense_angles_deg: np.ndarray  # (K,) [deg]
    dense_predicted_n: np.ndarray  # (K,) [N]
    dense_flagged: np.ndarray  # (K,) bool

    def as_json(self) -> dict[str, object]:
        """The per-direction arrays (not the dense curve) as lists, for ``summary.json``."""
        return {"direction_deg": self.angles_deg, "predicted_onset_n": self.predicted_n,
                "predicted_flagged": self.flagged, "measured_onset_n": self.measured_n,
                "failure_peak_n": self.failure_n, "held_peak_n": self.held_n}


def is_direction_sweep(spec: StudySpec) -> bool:
    """An impulse swept over direction and peak (what the polar figure shows)."""
    return spec.disturbance == "impulse" and {"direction", "peak"} <= set(spec.sweep)


def sweep_onsets(spec: StudySpec, table: pa.Table) -> dict[str, DirectionOnsets]:
    """:class:`DirectionOnsets` per plan label (module docstring) of the rows in ``table``;
    empty unless :func:`is_direction_sweep` and the table has rows."""
    if not is_direction_sweep(spec) or not table.num_rows:
        return {}
    cols = table.to_pydict()
    tasks = {t.key: t for t in spec.tasks()}
    out = {}
    for label in dict.fromkeys(cols["trajectory"]):
        idx = [i for i, t in enumerate(cols["trajectory"]) if t == label]
        direction = np.array([cols["direction"][i] for i in idx], dtype=float)
        peak = np.array([cols["peak"][i] for i in idx], dtype=float)
        failed = np.array([cols["failed"][i] for i in idx], dtype=bool)
        angles = np.unique(direction)
        first = [idx[int(np.flatnonzero(direction == a)[0])] for a in angles]
        predicted = np.array([_float(cols["predicted_onset_n"][i]) for i in first])
        flagged = np.array([bool(cols["predicted_onset_flags"][i]) for i in first])
        measured = np.array([_float(cols["measured_onset_n"][i]) for i in first])
        for k, i in enumerate(first):
            if np.isnan(measured[k]):
                measured[k] = _measure(tasks[cols["key"][i]])
        failure, held = _failure_bracket(angles, direction, peak, failed)
        dense, dense_flags = _dense(tasks[cols["key"][first[0]]])
        out[label] = DirectionOnsets(angles, predicted, flagged, measured, failure, held,
                                     float(peak.max()), _dense_angles(), dense, dense_flags)
    return out


def _float(x: float | None) -> float:
    return float("nan") if x is None else float(x)


def _failure_bracket(angles: np.ndarray, direction: np.ndarray, peak: np.ndarray,
                     failed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest failing peak per direction and the largest non-failing peak below it."""
    failure, held = np.full(angles.size, np.nan), np.full(angles.size, np.nan)
    for k, a in enumerate(angles):
        here = direction == a
        bad = peak[here & failed]
        if bad.size:
            failure[k] = bad.min()
        good = peak[here & ~failed & (peak < (failure[k] if bad.size else np.inf))]
        if good.size:
            held[k] = good.max()
    return failure, held


def _parts(task: EpisodeTask) -> EpisodeParts:
    return build(task.settings.replace(disturbance=task.disturbance, disturbance_params={}))


def _measure(task: EpisodeTask) -> float:
    """The bisected onset of ``task``'s push (NaN where it has none)."""
    try:
        parts = _parts(task)
    except RfpSimError:
        return float("nan")
    cols = onset_columns(("figure", task.study, task.key), parts, task.disturbance,
                         measure=True)
    return float(cols["measured_onset_n"])


def _dense_angles() -> np.ndarray:
    return np.arange(0.0, 360.0, DENSE_STEP_DEG)


def _dense(task: EpisodeTask) -> tuple[np.ndarray, np.ndarray]:
    """The static prediction and its flag every DENSE_STEP_DEG for ``task``'s plant and push."""
    angles = _dense_angles()
    onset, flagged = np.full(angles.size, np.nan), np.ones(angles.size, dtype=bool)
    try:
        parts = _parts(task)
        p = task.disturbance.params
        loop = parts.loop
        predictor = OnsetPredictor(
            parts.robot, parts.trajectory, loop.controller,
            float(parts.trajectory.t[0] + float(p["center"])),  # type: ignore[arg-type]
            push=ImpulsePush(float(p["width"])), config=loop.config)  # type: ignore[arg-type]
    except RfpSimError:
        return onset, flagged
    axes = list(parts.robot.task_axes)
    for k, angle in enumerate(angles):
        u = force_direction_from_angle(float(angle), dim=3)
        if np.linalg.norm(u[axes]) > 1e-12:  # no component in the task space: NaN
            pred = predictor.predict(u, "static")
            onset[k], flagged[k] = pred.onset_n, not pred.reliable
    return onset, flagged
