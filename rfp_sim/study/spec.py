"""What a study runs: trajectories × settings (a sweep grid) × seeded episodes.

A :class:`StudySpec` expands into :class:`~rfp_sim.study.episode.EpisodeTask` s in one fixed
order — trajectory, then setting (the product of the sweep axes in the order given), then
replicate r = 0 … episodes − 1. Episode seeds come from ``numpy.random.SeedSequence(seed,
spawn_key=(setting, r))``: independent streams per setting and replicate, and the *same* pushes
for every trajectory (a paired comparison of plans). So a task's result depends only on the
task, never on which worker or backend ran it or in what order.

A sweep key is a parameter of the disturbance (:mod:`rfp_sim.disturbance.specs`) or one of
:data:`SWEEPABLE_SETTINGS` (controller gains, payload, failure bounds).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from rfp_sim.disturbance.parameters import check_order, disturbance_kind, shown
from rfp_sim.disturbance.specs import DisturbanceSpec, check_inside_run
from rfp_sim.env.settings import EpisodeSettings
from rfp_sim.errors import RfpSimError
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.study.episode import EpisodeTask

#: The episode settings a sweep may vary, with their units ("1": dimensionless).
SETTING_UNITS = {"payload_kg": "kg", "bandwidth_rad_s": "rad/s", "damping": "1",
                 "max_err_ee_m": "m", "max_saturated_s": "s"}
SWEEPABLE_SETTINGS = tuple(SETTING_UNITS)
MAX_EPISODES = 1_000_000
#: Default cap on a study's episodes (plans × sweep points × episodes). Every task is built in
#: memory before the first episode runs (a few hundred bytes and tens of microseconds each), so
#: the cap stops a sweep that multiplies into millions by mistake before it fills the memory;
#: ``max_tasks`` (``--max-tasks``) raises it.
MAX_TASKS = 100_000


def check_axes(disturbance: str, params: Mapping[str, float],
               sweep: Mapping[str, Sequence[float]]) -> None:
    """The disturbance name, its fixed parameters and every sweep value are valid, with the
    bounds of :mod:`rfp_sim.disturbance.parameters` (and :class:`EpisodeSettings`' for the
    swept settings), and every ordered pair holds at every sweep point."""
    base = DisturbanceSpec(disturbance, params)  # checks the name and the parameters
    for key, value in base.params.items():
        if isinstance(value, tuple):
            raise RfpSimError(f"study parameter {key} must be a number (directions are "
                              f"angles [deg]), got {value}")
    kind = disturbance_kind(disturbance)
    values: dict[str, list[float]] = {k: [float(v)] for k, v in base.params.items()
                                      if isinstance(v, float)}
    for key, axis in sweep.items():
        if key in params:
            raise RfpSimError(f"{key} is given both as a fixed parameter (--set) and as a "
                              "sweep axis (--sweep); give one")
        if key not in SWEEPABLE_SETTINGS and key not in base.params:
            valid = ", ".join([*base.params, *SWEEPABLE_SETTINGS])
            raise RfpSimError(f"cannot sweep {key!r} for disturbance {disturbance!r}; "
                              f"valid keys: {valid}")
        if len(axis) == 0:
            raise RfpSimError(f"sweep {key} has no values (an empty range)")
        for v in dict.fromkeys(axis):  # each distinct value once
            _check_sweep_value(kind.name, key, v)
        values[key] = [float(v) for v in axis]
    check_order(kind, values)


def _check_sweep_value(disturbance: str, key: str, value: object) -> None:
    """One sweep value: the setting's own checks, or the disturbance parameter's bounds."""
    try:
        if key in SWEEPABLE_SETTINGS:
            EpisodeSettings().replace(**{key: value})
        else:
            disturbance_kind(disturbance).parameter(key).check(value)
    except RfpSimError as err:
        raise RfpSimError(f"sweep {key}={shown(value)}: {err}") from None


def check_counts(episodes: int, seed: int) -> None:
    """Episodes per setting in [1, MAX_EPISODES] and a seed >= 0."""
    if not (isinstance(episodes, int) and 1 <= episodes <= MAX_EPISODES):
        raise RfpSimError(f"episodes must be an integer from 1 to {MAX_EPISODES}, "
                          f"got {episodes!r}")
    if not (isinstance(seed, int) and seed >= 0):
        raise RfpSimError(f"seed must be an integer >= 0, got {seed!r}")


def task_count(plans: int, sweep: Mapping[str, Sequence[float]], episodes: int) -> int:
    """The number of episodes of a study: plans × sweep points × ``episodes``."""
    return plans * math.prod(len(axis) for axis in sweep.values()) * episodes


def check_size(plans: int, sweep: Mapping[str, Sequence[float]], episodes: int,
               max_tasks: int) -> int:
    """The number of episodes, plans × sweep points × ``episodes``; raises above
    ``max_tasks``."""
    if not (isinstance(max_tasks, int) and max_tasks >= 1):
        raise RfpSimError(f"max_tasks must be an integer >= 1, got {max_tasks!r}")
    points = math.prod(len(axis) for axis in sweep.values())
    total = task_count(plans, sweep, episodes)
    if total > max_tasks:
        raise RfpSimError(
            f"the study has {total:,} episodes ({plans} plan{'s' if plans != 1 else ''} x "
            f"{points:,} sweep points x {episodes:,} episodes), more than the cap of "
            f"{max_tasks:,}; every episode's task "
            "is built in memory before the first runs: shrink the sweep or --episodes, or "
            "raise the cap with --max-tasks")
    return total


def check_inside_runs(disturbance: str, params: Mapping[str, float],
                      sweep: Mapping[str, Sequence[float]], durations_s: Sequence[float]
                      ) -> None:
    """The push acts within every plan's run at every sweep point
    (:func:`~rfp_sim.disturbance.specs.check_inside_run`)."""
    base = DisturbanceSpec(disturbance, params).params
    keys = [k for k in sweep if k in base]  # the swept disturbance parameters
    for point in itertools.product(*(dict.fromkeys(sweep[k]) for k in keys)):
        values = {**base, **dict(zip(keys, (float(v) for v in point), strict=True))}
        for duration in dict.fromkeys(durations_s):
            try:
                check_inside_run(disturbance, values, duration)
            except RfpSimError as err:
                where = ", ".join(f"{k}={shown(float(v))}" for k, v in zip(keys, point,
                                                                          strict=True))
                raise RfpSimError(f"sweep point {where}: {err}" if where else str(err)
                                  ) from None


@dataclass(frozen=True)
class TrajectorySource:
    """A labelled plan: the trajectory and where it came from (file path or objective)."""

    label: str
    trajectory: Trajectory
    origin: str


@dataclass(frozen=True, eq=False)
class StudySpec:
    """The study: plans, base settings, disturbance, sweep axes, replicates and root seed."""

    trajectories: Sequence[TrajectorySource]
    settings: EpisodeSettings
    disturbance: str
    params: Mapping[str, float] = field(default_factory=dict)
    sweep: Mapping[str, Sequence[float]] = field(default_factory=dict)
    episodes: int = 1
    seed: int = 0
    max_tasks: int = MAX_TASKS  # a guard, not part of the study (not in its fingerprint)
    measure_onset: bool = False  # rows carry the bisected onset (rfp_sim.study.onsets)

    def __post_init__(self) -> None:
        if not self.trajectories:
            raise RfpSimError("a study needs at least one trajectory or objective")
        labels = [t.label for t in self.trajectories]
        if len(set(labels)) != len(labels):
            raise RfpSimError(f"trajectory labels must be distinct, got {labels}")
        check_counts(self.episodes, self.seed)
        check_axes(self.disturbance, self.params, self.sweep)
        check_size(len(self.trajectories), self.sweep, self.episodes, self.max_tasks)
        check_inside_runs(self.disturbance, self.params, self.sweep,
                          [t.trajectory.duration for t in self.trajectories])

    @property
    def task_count(self) -> int:
        """The number of episodes, plans × sweep points × episodes."""
        return task_count(len(self.trajectories), self.sweep, self.episodes)

    def grid(self) -> list[dict[str, float]]:
        """The sweep's settings, one dict per grid point (one empty dict without a sweep)."""
        keys = list(self.sweep)
        return [dict(zip(keys, (float(v) for v in point), strict=True))
                for point in itertools.product(*(self.sweep[k] for k in keys))]

    def tasks(self) -> list[EpisodeTask]:
        """Every episode of the study, in the study's order (module docstring)."""
        out = []
        base = DisturbanceSpec(self.disturbance, self.params)
        study = self.fingerprint()
        for source in self.trajectories:
            for s, point in enumerate(self.grid()):
                params = {k: v for k, v in point.items() if k not in SWEEPABLE_SETTINGS}
                changes = {k: v for k, v in point.items() if k in SWEEPABLE_SETTINGS}
                settings = self.settings.replace(trajectory=source.trajectory, **changes)
                disturbance = base.with_params(**params)  # one per setting, shared
                for r in range(self.episodes):
                    seq = np.random.SeedSequence(self.seed, spawn_key=(s, r))
                    episode_seed = int(seq.generate_state(1, np.uint64)[0]) >> 1  # < 2**63
                    out.append(EpisodeTask(
                        study=study, key=f"{source.label}/{s}/{r}", trajectory=source.label,
                        setting=s, replicate=r, seed=episode_seed, settings=settings,
                        disturbance=disturbance, sweep=point,
                        measure_onset=self.measure_onset))
        return out

    def describe(self) -> dict[str, object]:
        """A JSON-ready description (what the summary records and resuming compares)."""
        s = self.settings
        return {
            "trajectories": {t.label: t.origin for t in self.trajectories},
            "trajectory_sha256": {t.label: _digest(t.trajectory) for t in self.trajectories},
            "robot": s.robot_name, "payload_kg": s.payload_kg, "unknown_payload": s.unknown_payload,
            "controller": {"bandwidth_rad_s": s.bandwidth_rad_s, "damping": s.damping,
                           "integral": s.integral, "control_period_s": s.control_period_s},
            "dt_s": s.dt_s, "failure": {"max_err_ee_m": s.max_err_ee_m,
                                        "max_saturated_s": s.max_saturated_s},
            "disturbance": self.disturbance,
            "params": dict(DisturbanceSpec(self.disturbance, self.params).params),
            "sweep": {k: [float(v) for v in vals] for k, vals in self.sweep.items()},
            "episodes": self.episodes, "seed": self.seed,
            **({"measure_onset": True} if self.measure_onset else {}),
        }

    def fingerprint(self) -> str:
        """SHA-256 of :meth:`describe` without the file paths (the plans' hashes stay): a study
        directory holds one study."""
        text = json.dumps({k: v for k, v in self.describe().items() if k != "trajectories"},
                          sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()


def _digest(traj: Trajectory) -> str:
    h = hashlib.sha256()
    for a in (traj.t, traj.q, traj.v, traj.tau):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()
