"""A best-effort on-disk cache of plans, keyed on the planning problem.

:func:`cached_plan` builds the :class:`~rfp_sim.planners.problem.PlanningProblem` that
:func:`rfp_sim.planners.plan` would solve and hashes all of its fields (``dataclasses.asdict``, so a
field added to the problem is part of the key without touching this module), together with
the composed model (its MJCF text, payload and scene parts included), the package version and
a digest of the source of the code that computes a plan (:func:`planning_code_digest`: the
``planners`` package and the parts of ``rfp_sim`` it may import, :data:`PLANNING_PARTS`), so an
edited or upgraded planner never reuses a plan of the old one, while an edit to the
applications above it (the command line, the report) keeps every plan. A plan is reused only
when all of them match.

The cache never fails a run: an entry that does not load (truncated, corrupt, for another
robot) is planned again and replaced, and a cache folder that cannot be read or written
(read-only, a file in the way) is skipped with one warning per folder
(:class:`~rfp_sim.errors.RfpSimWarning`; the command line prints it as one line).
Entries live in ``$XDG_CACHE_HOME/rfp-sim/plans`` (default ``~/.cache/rfp-sim/plans``).

With ``remember_failure=True`` a solve that does not converge is remembered too: its last
iterate (marked failed) is stored beside the key as ``<entry>.failed.npz``, and the next call
raises the same :class:`~rfp_sim.errors.PlanningFailed` from it without solving (a report's
re-run). An interrupted solve raises ``Interrupted`` and is never remembered.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import warnings
from pathlib import Path
from typing import Any

import rfp_sim.planners
import rfp_sim
from rfp_sim.planners.api import planning_problem
from rfp_sim.planners.problem import PlanningProblem
from rfp_sim.planners.solve import solve
from rfp_sim import __version__
from rfp_sim.errors import PlanningFailed, RfpSimError, RfpSimWarning
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.process.files import OutputError, json_ready

_warned: set[Path] = set()  # folders already reported as unusable in this process


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/rfp-sim/plans`` or ``~/.cache/rfp-sim/plans``."""
    root = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(root) / "rfp-sim" / "plans"


#: The parts of ``rfp_sim`` a plan's computation may import: the modules and subpackages at or
#: below ``planners`` in the import-layer contract (pyproject ``[tool.importlinter]``).
PLANNING_PARTS = ("__init__.py", "errors.py", "registration.py", "disturbance", "process",
                  "model", "polytope", "plan", "sim")


def source_digest(roots: list[Path]) -> str:
    """SHA-256 of the ``.py`` files ``roots`` and those under the package folders among them,
    with their paths."""
    digest = hashlib.sha256()
    for root in roots:
        for path in [root] if root.is_file() else sorted(root.rglob("*.py")):
            digest.update(path.relative_to(root.parent).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


@functools.cache
def planning_code_digest() -> str:
    """:func:`source_digest` of the ``planners`` package and of :data:`PLANNING_PARTS` of
    ``rfp_sim`` (once a process)."""
    return source_digest(planning_code_roots())


def planning_code_roots() -> list[Path]:
    """The files and folders :func:`planning_code_digest` reads."""
    base = Path(str(rfp_sim.__file__)).parent
    return [Path(str(planners.__file__)).parent, *(base / part for part in PLANNING_PARTS)]


def cache_key(robot: Robot, problem: PlanningProblem) -> str:
    """Hex digest of every field of ``problem``, the composed model, the package version and
    the planning code."""
    key = {"problem": json_ready(dataclasses.asdict(problem)),
           "model_sha256": robot.sha256, "source": robot.source, "version": __version__,
           "code": planning_code_digest()}
    return hashlib.sha256(json.dumps(key, sort_keys=True, default=repr).encode()).hexdigest()


def cache_path(robot: Robot, problem: PlanningProblem, folder: Path | None = None) -> Path:
    """Where the plan of ``problem`` on ``robot`` is cached."""
    digest = cache_key(robot, problem)[:16]
    return (folder or cache_dir()) / f"{robot.name}-{problem.objective}-{digest}.npz"


def _warn(folder: Path, what: str, err: BaseException) -> None:
    if folder not in _warned:
        _warned.add(folder)
        warnings.warn(f"plan cache {folder} {what} ({err}); planning without it",
                      RfpSimWarning, stacklevel=3)


def failed_path(path: Path) -> Path:
    """Where the failed solve of the entry ``path`` is remembered."""
    return path.with_name(f"{path.stem}.failed.npz")


def _remembered_failure(path: Path, robot: Robot, problem: PlanningProblem,
                        history: bool) -> PlanningFailed | None:
    """The failure stored at ``failed_path(path)``, or None (none, broken, or no history)."""
    try:
        stored = Trajectory.load(failed_path(path), robot=robot)
    except (RfpSimError, OSError):
        return None
    meta = stored.meta
    if history and meta.history is None:
        return None
    return PlanningFailed(
        f"planning {problem.objective} on {robot.name} did not converge: status {meta.status} "
        f"after {meta.iterations} iterations (a failure remembered by the plan cache; plan "
        "without the cache to solve again)", problem=problem,
        stats={"status": meta.status, "iterations": meta.iterations, "trajectory": stored})


def cached_plan(robot: Robot, objective: str, *, use_cache: bool = True,
                remember_failure: bool = False, **plan_kwargs: Any) -> Trajectory:
    """:func:`rfp_sim.planners.plan` ``(robot, objective, **plan_kwargs)``, reusing a cached plan.

    With ``use_cache=False`` it plans and neither reads nor writes the cache. A
    ``warm_start`` changes where the solver starts, not the problem, so a call with one
    always plans (and does not store its result). ``history=True`` asks for the solver's
    iterations in ``meta.history``: recording them does not change the plan, so it is not
    part of the key, but an entry stored without them is planned again (and replaced by the
    same plan with its history). ``remember_failure`` also stores and replays a solve that
    did not converge (module docstring).
    """
    warm_start = plan_kwargs.pop("warm_start", None)
    progress = bool(plan_kwargs.pop("progress", False))
    history = bool(plan_kwargs.pop("history", False))
    robot, problem = planning_problem(robot, objective, **plan_kwargs)
    if warm_start is not None and not isinstance(warm_start, Trajectory):
        warm_start = Trajectory.load(warm_start)  # checked as a guess by warm_start_guess
    if not use_cache or warm_start is not None:
        return solve(problem, robot, warm_start=warm_start, progress=progress, history=history)
    path = cache_path(robot, problem)
    try:
        if path.is_file():
            stored = Trajectory.load(path, robot=robot)
            if stored.meta.history is not None or not history:
                return stored
    except RfpSimError:
        pass  # a broken or stale entry: plan again and replace it below
    except OSError as e:
        _warn(path.parent, "cannot be read", e)
    if remember_failure:
        failure = _remembered_failure(path, robot, problem, history)
        if failure is not None:
            raise failure
    try:
        traj = solve(problem, robot, progress=progress, history=history)
    except PlanningFailed as e:
        last = e.stats.get("trajectory")
        if remember_failure and isinstance(last, Trajectory):
            try:
                last.save(failed_path(path))
            except (OSError, OutputError) as err:
                _warn(path.parent, "cannot be written", err)
        raise
    try:
        traj.save(path)
    except (OSError, OutputError) as e:
        _warn(path.parent, "cannot be written", e)
    return traj
