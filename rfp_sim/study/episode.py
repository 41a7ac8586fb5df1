"""One episode of a study: the task a worker gets and the row it returns.

:func:`run_episode` builds (or reuses, per worker process) the plant, controller and
:class:`~rfp_sim.sim.ClosedLoop` of the task's settings, runs the whole trajectory, judges it
with :class:`~rfp_sim.sim.failure.FailureCriteria` and returns one row (:mod:`rfp_sim.study.rows`)
that starts with :func:`row_identity`: the study's fingerprint and what the episode is, and ends
with the onset columns of its push (:mod:`rfp_sim.study.onsets`). A physical outcome — the arm
thrown off its path, a joint saturated too long, divergence — is a result and becomes a row. An
error — an :class:`~rfp_sim.errors.RfpSimError` (a disturbance that cannot be drawn, a plan that
does not fit), a floating-point or linear-algebra error — is not: the episode returns an *error
record* ``{"key": ..., "error": "episode K (seed S) could not run: ..."}`` instead, which the
study never stores and turns into :class:`~rfp_sim.errors.EpisodeError` (a value rather than
an exception, so that it crosses every backend the same way, without a worker logging a
traceback).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rfp_sim.disturbance.specs import DisturbanceSpec
from rfp_sim.env.settings import EpisodeSettings
from rfp_sim.env.setup import EpisodeParts, build
from rfp_sim.errors import RfpSimError
from rfp_sim.sim import SimLog, summarize
from rfp_sim.sim.failure import Failure, FailureKind, FailureMonitor
from rfp_sim.study.onsets import onset_columns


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


#: The column of an error record (module docstring): the only other column is ``key``.
ERROR = "error"
#: What an episode that cannot run raises (module docstring): it gets an error record.
EPISODE_ERRORS = (RfpSimError, FloatingPointError, np.linalg.LinAlgError)

#: A task's slot: its study, plan and setting, which fix everything of its loop but the seed.
Slot = tuple[str, str, int]

_parts: dict[Slot, EpisodeParts] = {}  # per worker process: built loops


def slot_of(task: EpisodeTask) -> Slot:
    """The slot of ``task``: tasks of one slot differ only in their replicate and seed."""
    return (task.study, task.trajectory, task.setting)


def _parts_for(task: EpisodeTask) -> EpisodeParts:
    """The loop of this task's trajectory and setting (whose disturbance it draws from the
    episode's seed at reset), built once per worker process."""
    slot = slot_of(task)
    if slot not in _parts:
        if len(_parts) > 32:
            _parts.clear()
        _parts[slot] = build(task.settings.replace(disturbance=task.disturbance,
                                                   disturbance_params={}))
    return _parts[slot]


def warm_up(tasks: Sequence[EpisodeTask]) -> None:
    """Build the first task's loop in this process: every module an episode needs is then
    imported and the robot composed, so processes forked from this one start warm instead of
    paying the imports again each (python-control and scipy.signal among them)."""
    if tasks:
        _parts_for(tasks[0])


def row_identity(task: EpisodeTask) -> dict[str, Any]:
    """The columns of ``task``'s row that say which episode it is (before its results)."""
    return {"study": task.study, "key": task.key, "trajectory": task.trajectory,
            "setting": task.setting, "replicate": task.replicate, "seed": task.seed,
            "disturbance": task.disturbance.name,
            **{k: v for k, v in task.disturbance.params.items()
               if isinstance(v, float)},  # all scalars (StudySpec checks)
            **{k: float(v) for k, v in task.sweep.items()}}


def run_episode(task: EpisodeTask) -> dict[str, Any]:
    """The row of ``task``, or its error record (see the module docstring)."""
    try:
        parts = _parts_for(task)
        loop = parts.loop
        loop.reset(task.seed)
        loop.step(steps=loop.steps_planned)
        log = loop.log()
        failure = FailureMonitor(parts.criteria, log.dt_s).check(log)
    except EPISODE_ERRORS as err:
        return error_record(task, err)
    return episode_row(task, parts, log, failure)


def error_record(task: EpisodeTask, err: BaseException) -> dict[str, Any]:
    """The error record of ``task``, which could not run because of ``err``."""
    return {"key": task.key, ERROR: f"episode {task.key} (seed {task.seed}) could not "
                                    f"run: {type(err).__name__}: {err}"}


def episode_row(task: EpisodeTask, parts: EpisodeParts, log: SimLog,
                failure: Failure | None) -> dict[str, Any]:
    """The row of ``task`` from its run's ``log`` and how it failed (``parts``: its slot's,
    for the onset columns)."""
    onsets = onset_columns(_onset_key(task), parts, task.disturbance,
                           measure=task.measure_onset)
    return {**row_identity(task), **metrics(log), "failed": failure is not None,
            "failure_kind": (failure.kind if failure else FailureKind.NONE).value,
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
