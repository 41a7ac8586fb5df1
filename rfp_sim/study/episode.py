"""One episode of a study: the task a worker gets and the row it returns.

:func:`run_episode` builds (or reuses, per worker process) the plant, controller and
:class:`~rfp_sim.sim.ClosedLoop` of the task's settings, runs the whole trajectory, judges it
with :class:`~rfp_sim.sim.failure.FailureCriteria` and returns one row (:mod:`rfp_sim.study.rows`),
with the onset columns of its push (:mod:`rfp_sim.study.onsets`).
It never raises for a bad episode: an :class:`~rfp_sim.errors.RfpSimError` (for example a
disturbance that cannot be drawn) or a numerical error becomes a row marked failed with the
error as its reason.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rfp_sim.disturbance.specs import DisturbanceSpec
from rfp_sim.env.settings import EpisodeSettings
from rfp_sim.env.setup import EpisodeParts, build
from rfp_sim.errors import RfpSimError
from rfp_sim.sim import SimLog, summarize
from rfp_sim.sim.failure import FailureMonitor
from rfp_sim.study.onsets import no_onset, onset_columns


@dataclass(frozen=True, eq=False)
class EpisodeTask:
    """One episode: its key, plan label, sweep point index, replicate, seed and inputs."""

    study: str  # the study's fingerprint
    key: str  # "<trajectory>/<setting>/<replicate>"
    trajectory: str
    setting: int
    replicate: int
    seed: int
    settings: EpisodeSettings  # with the trajectory itself
    disturbance: DisturbanceSpec
    sweep: Mapping[str, float]
    measure_onset: bool = False  # bisect the push's onset for the row (rfp_sim.study.onsets)


_parts: dict[tuple[str, str, int], EpisodeParts] = {}  # per worker process: built loops


def _parts_for(task: EpisodeTask) -> EpisodeParts:
    """The loop of this task's trajectory and setting (whose disturbance it draws from the
    episode's seed at reset), built once per worker process."""
    slot = (task.study, task.trajectory, task.setting)
    if slot not in _parts:
        if len(_parts) > 32:
            _parts.clear()
        _parts[slot] = build(task.settings.replace(disturbance=task.disturbance,
                                                   disturbance_params={}))
    return _parts[slot]


def run_episode(task: EpisodeTask) -> dict[str, Any]:
    """The row of ``task`` (see the module docstring)."""
    row: dict[str, Any] = {"key": task.key, "trajectory": task.trajectory,
                           "setting": task.setting, "replicate": task.replicate,
                           "seed": task.seed, "disturbance": task.disturbance.name,
                           **{k: v for k, v in task.disturbance.params.items()
                              if isinstance(v, float)},  # all scalars (StudySpec checks)
                           **{k: float(v) for k, v in task.sweep.items()}}
    try:
        parts = _parts_for(task)
        loop = parts.loop
        loop.reset(task.seed)
        loop.step(steps=loop.steps_planned)
        log = loop.log()
        failure = FailureMonitor(parts.criteria, log.dt_s).check(log)
    except (RfpSimError, FloatingPointError, np.linalg.LinAlgError) as err:
        return {**row, **_empty(), **no_onset(), "failed": True,
                "failure_reason": f"error: {err}"}
    onsets = onset_columns(_onset_key(task), parts, task.disturbance,
                           measure=task.measure_onset)
    return {**row, **metrics(log), "failed": failure is not None,
            "failure_reason": failure.reason if failure else "",
            "failure_time_s": failure.step * log.dt_s if failure else float("nan"), **onsets}


def _onset_key(task: EpisodeTask) -> tuple:
    """What a row's onset columns depend on: the study, plan and setting, without the peak."""
    return (task.study, task.trajectory,
            tuple(sorted((k, v) for k, v in task.sweep.items() if k != "peak")))


def metrics(log: SimLog) -> dict[str, Any]:
    """The per-episode numbers of a study row."""
    s = summarize(log)
    sat_any = log.saturated.any(axis=1)  # (K,)
    first_sat = int(np.argmax(sat_any)) if sat_any.any() else -1
    nan = float("nan")

    def num(x: float | None) -> float:
        return nan if x is None else float(x)

    return {"diverged": log.diverged, "steps_completed": log.steps_completed,
            "saturated_pct": float(100.0 * sat_any.mean()) if sat_any.size else 0.0,
            "max_err_ee_m": num(s.max_err_ee_m), "rms_err_ee_m": num(s.rms_err_ee_m),
            "max_err_joint_rad": num(s.max_err_joint_rad),
            "min_margin_exact_n": num(s.min_margin_exact_n),
            "min_margin_pinv_n": num(s.min_margin_pinv_n),
            "max_f_ext_n": num(s.max_f_ext_n), "time_outside_exact_s": s.time_outside_exact_s,
            "margin_at_first_saturation_n":
                float(log.margin_exact_n[first_sat]) if first_sat >= 0 else nan}


def _empty() -> dict[str, Any]:
    nan = float("nan")
    return {"diverged": False, "steps_completed": 0, "saturated_pct": nan,
            "max_err_ee_m": nan, "rms_err_ee_m": nan, "max_err_joint_rad": nan,
            "min_margin_exact_n": nan, "min_margin_pinv_n": nan, "max_f_ext_n": nan,
            "time_outside_exact_s": nan, "margin_at_first_saturation_n": nan,
            "failure_time_s": nan}
