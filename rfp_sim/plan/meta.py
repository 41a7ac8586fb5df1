"""The typed metadata of a plan (the ``meta`` member of a trajectory file).

:meth:`PlanMeta.from_json` is the one place that reads the JSON object: every field is checked
for its type (a payload given as a string, a whiteboard with unknown keys, a task that is not an
object, an unknown field are a :class:`~rfp_sim.errors.TrajectoryError` naming the field).
:meth:`PlanMeta.to_json` writes it back. Fields a planner did not fill are None.

The model identity (``model_source``, ``model_sha256``, ``ee_site``) says which composed model
the plan was made for: the bundled name or the absolute path of the MJCF, and the SHA-256 of the
composed model (robot, payload and whiteboard, :attr:`rfp_sim.model.compose.ComposedModel.sha256`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from rfp_sim.errors import ModelError, TrajectoryError
from rfp_sim.model.scene import Whiteboard

#: Version of the file format; a newer file is refused.
FORMAT_VERSION = 1
#: Field names of older files and the field they now fill.
_RENAMED = {"nodes": "intervals"}
_BOARD_SIZES = ("half_width_m", "half_height_m", "thickness_m")

Parse = Callable[[object, str], Any]


def _fail(name: str, expected: str, value: object) -> TrajectoryError:
    shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:37] + "..."
    return TrajectoryError(f"meta field {name!r} must be {expected}, got {shown}")


def _str(value: object, name: str) -> str:
    if not isinstance(value, str):
        raise _fail(name, "a string", value)
    return value


def _bool(value: object, name: str) -> bool:
    if not isinstance(value, bool):
        raise _fail(name, "true or false", value)
    return value


def _int(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _fail(name, "an integer", value)
    return value


def _float(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _fail(name, "a finite number", value)
    return float(value)


def _non_negative(value: object, name: str) -> float:
    number = _float(value, name)
    if number < 0:
        raise _fail(name, "a number >= 0", value)
    return number


def _optional(parse: Parse) -> Parse:
    return lambda value, name: None if value is None else parse(value, name)


def _tuple(parse: Parse, length: int | None = None) -> Parse:
    def check(value: object, name: str) -> tuple:
        if not isinstance(value, list | tuple) or (length is not None and len(value) != length):
            raise _fail(name, f"a list of {length or 'any number of'} items", value)
        return tuple(parse(x, f"{name}[{i}]") for i, x in enumerate(value))
    return check


def _direction(value: object, name: str) -> tuple[float, float, float]:
    x, y, z = _tuple(_float, 3)(value, name)
    if x == y == z == 0.0:
        raise _fail(name, "a nonzero (x, y, z) force direction", value)
    return x, y, z


def _object(value: object, name: str, known: tuple[str, ...]) -> Mapping[str, object]:
    if not isinstance(value, Mapping):
        raise (TrajectoryError(f"meta must be a JSON object, got {type(value).__name__}")
               if name == "meta" else _fail(name, "an object", value))
    unknown = sorted(set(value) - set(known))
    if unknown:
        where = "meta has unknown fields" if name == "meta" else f"meta field {name!r} has " \
            "unknown keys"
        raise TrajectoryError(f"{where} {unknown}; known: {', '.join(known)}")
    return value


def _counts(value: object, name: str) -> dict[str, int]:
    obj = _object(value, name, tuple(str(k) for k in value) if isinstance(value, Mapping) else ())
    return {str(k): _int(v, f"{name}.{k}") for k, v in obj.items()}


def _whiteboard(value: object, name: str) -> Whiteboard:
    known = tuple(f.name for f in fields(Whiteboard))
    obj = dict(_object(value, name, (*known, "rgba")))
    obj.pop("rgba", None)
    kwargs: dict[str, object] = {}
    for key, item in obj.items():
        parse = (_bool if key == "visible" else _float if key in _BOARD_SIZES
                 else _tuple(_float, 3))
        kwargs[key] = parse(item, f"{name}.{key}")
    try:
        return Whiteboard(**kwargs)  # type: ignore[arg-type]
    except ModelError as e:
        raise TrajectoryError(f"meta field {name!r}: {e}") from e


def _spec(parse: Parse, default: object = None) -> Any:
    return field(default=default, metadata={"parse": parse})


@dataclass(frozen=True)
class TaskMeta:
    """The whiteboard task: the board R and p_I, p_F in its coordinates (s, t) [m]."""

    whiteboard: Whiteboard = _spec(_whiteboard, Whiteboard())  # noqa: RUF009
    start_st_m: tuple[float, float] | None = _spec(_optional(_tuple(_float, 2)))
    end_st_m: tuple[float, float] | None = _spec(_optional(_tuple(_float, 2)))
    p_start_m: tuple[float, float, float] | None = _spec(_optional(_tuple(_float, 3)))
    p_end_m: tuple[float, float, float] | None = _spec(_optional(_tuple(_float, 3)))


@dataclass(frozen=True)
class ConeMeta:
    """g_F's cone of expected forces: the side a push comes from [deg], half-angle, planes and
    the unit force vectors of its axis (one for all nodes or one per node; empty: the axis is
    the push from ``direction_deg``)."""

    direction_deg: float = _spec(_float, 0.0)
    half_angle_deg: float = _spec(_float, 30.0)
    planes: int = _spec(_int, 8)
    vectors: tuple[tuple[float, float, float], ...] = _spec(_tuple(_direction), ())


@dataclass(frozen=True)
class HistoryMeta:
    """The solver's iterates (paper's Fig. 6), one entry per call of the iteration callback:
    the objective in the paper's units and sign, the largest bound or constraint violation,
    and which attempt (0, or 1 for the SQP retry); None where a value was not finite."""

    objective: tuple[float | None, ...] = _spec(_tuple(_optional(_float)), ())
    infeasibility: tuple[float | None, ...] = _spec(_tuple(_optional(_float)), ())
    attempt: tuple[int, ...] = _spec(_tuple(_int), ())

    def __post_init__(self) -> None:
        if not len(self.objective) == len(self.infeasibility) == len(self.attempt):
            raise TrajectoryError(
                f"meta field 'history' has {len(self.objective)} objective, "
                f"{len(self.infeasibility)} infeasibility and {len(self.attempt)} attempt "
                "entries; they must be equally long")


def _nested(cls: type) -> Parse:
    def parse(value: object, name: str) -> object:
        return _from_json(cls, value, name)
    return parse


@dataclass(frozen=True)
class PlanMeta:
    """What a trajectory file says about its plan: robot identity, problem, solver outcome."""

    format_version: int = _spec(_int, FORMAT_VERSION)
    # which robot: name, joints, task space, composed-model identity
    robot: str | None = _spec(_optional(_str))
    joint_names: tuple[str, ...] | None = _spec(_optional(_tuple(_str)))
    task_axes: tuple[int, ...] | None = _spec(_optional(_tuple(_int)))
    payload_kg: float = _spec(_non_negative, 0.0)
    ee_site: str = _spec(_str, "ee")
    model_source: str | None = _spec(_optional(_str))
    model_sha256: str | None = _spec(_optional(_str))
    # the planning problem
    objective: str | None = _spec(_optional(_str))
    integrator: str = _spec(_str, "euler")
    intervals: int | None = _spec(_optional(_int))
    duration_s: float | None = _spec(_optional(_float))
    task: TaskMeta | None = _spec(_optional(_nested(TaskMeta)))  # noqa: RUF009
    polytope: str | None = _spec(_optional(_str))
    cone: ConeMeta | None = _spec(_optional(_nested(ConeMeta)))  # noqa: RUF009
    velocity_scale: float | None = _spec(_optional(_float))
    torque_scale: float | None = _spec(_optional(_float))
    torque_headroom: float | None = _spec(_optional(_float))  # fraction of τ_lim left to feedback
    range_headroom_rad: float | None = _spec(_optional(_float))  # q kept inside the range by it
    smoothing: float | None = _spec(_optional(_float))
    # the motion's torque on both sides of each node (where a trapezoidal plan's acceleration
    # jumps) kept within the limits, for every objective (None: the file does not say)
    one_sided: bool | None = _spec(_optional(_bool))
    # g_E / g_F: the objective counts both sides of each node; None for other objectives
    objective_both_sides: bool | None = _spec(_optional(_bool))
    solver: str | None = _spec(_optional(_str))
    hessian: str | None = _spec(_optional(_str))
    baseline: str | None = _spec(_optional(_str))
    max_iter: int | None = _spec(_optional(_int))
    tol: float | None = _spec(_optional(_float))
    node_torque_at_end: str | None = _spec(_optional(_str))
    dynamics: str | None = _spec(_optional(_str))
    # the solver's outcome
    failed: bool = _spec(_bool, False)
    success: bool | None = _spec(_optional(_bool))
    status: str | None = _spec(_optional(_str))
    iterations: int | None = _spec(_optional(_int))
    attempts: int | None = _spec(_optional(_int))  # solver runs (SQP retries once)
    n_evals: dict[str, int] | None = _spec(_optional(_counts))  # noqa: RUF009
    solve_time_s: float | None = _spec(_optional(_float))
    build_time_s: float | None = _spec(_optional(_float))
    objective_value: float | None = _spec(_optional(_float))
    objective_scale: float | None = _spec(_optional(_float))
    max_constraint_violation: float | None = _spec(_optional(_float))
    history: HistoryMeta | None = _spec(_optional(_nested(HistoryMeta)))  # noqa: RUF009

    @classmethod
    def from_json(cls, obj: object) -> PlanMeta:
        """Check and convert a parsed ``meta`` object; raises TrajectoryError naming a field."""
        meta = _from_json(cls, obj, "meta")
        if meta.format_version > FORMAT_VERSION:
            raise TrajectoryError(f"meta format_version {meta.format_version} is newer than "
                                  f"this rfp-sim reads ({FORMAT_VERSION}); upgrade rfp-sim")
        return meta

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (tuples as lists) that :meth:`from_json` reads back."""
        return _plain(asdict(self))

    @property
    def whiteboard(self) -> Whiteboard | None:
        """The board of the task, if the plan had one."""
        return self.task.whiteboard if self.task is not None else None


def _from_json(cls: type, obj: object, name: str) -> Any:
    spec = {f.name: f.metadata["parse"] for f in fields(cls)}
    data = dict(_object(obj, name, (*spec, *(_RENAMED if cls is PlanMeta else ()))))
    if cls is PlanMeta:
        for old, new in _RENAMED.items():
            if old in data:
                data.setdefault(new, data.pop(old))
                data.pop(old, None)
    prefix = "" if name == "meta" else f"{name}."
    return cls(**{key: spec[key](value, prefix + key) for key, value in data.items()})


def _plain(obj: object) -> Any:
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    return obj
