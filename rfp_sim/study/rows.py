"""A study's rows: one per episode, in the study's task order, as a ``pyarrow.Table``.

Columns: ``study`` (the study's fingerprint, :meth:`~rfp_sim.study.spec.StudySpec.fingerprint`),
``key`` ("<trajectory>/<setting>/<replicate>"), ``trajectory``, ``setting`` (index into the
sweep grid), ``replicate``, ``seed`` (the episode's seed), ``disturbance`` and each of its
parameters (and any swept setting) by name; then ``failed``, ``failure_kind`` (a category, one of
:data:`~rfp_sim.sim.failure.FAILURE_KINDS`), ``failure_reason`` (the same in words; empty if
it did not fail), ``failure_time_s``, ``diverged``, ``steps_completed``, ``saturated_pct`` (% of
steps with some joint saturated), ``max_err_ee_m``, ``rms_err_ee_m``, ``max_err_joint_rad``,
``min_margin_exact_n``, ``min_margin_pinv_n``, ``max_f_ext_n``, ``time_outside_exact_s`` (time
with f_ext outside the exact admissible set) and ``margin_at_first_saturation_n`` (NaN where it
does not exist); then the onset columns of :mod:`rfp_sim.study.onsets` (``predicted_onset_n``,
``predicted_onset_flags``, ``predicted_onset_reason``, ``measured_onset_n``).

Units: a quantity's name ends in its unit (``_s``, ``_m``, ``_rad``, ``_n`` for newtons,
``_pct``), and every field of the Arrow schema — so of ``episodes.parquet`` — carries it as
metadata ``{"unit": ...}``: SI symbols (``"N"``, ``"m"``, ``"s"``, ``"rad"``, ``"%"``), ``"1"``
for a dimensionless number (a count, a ratio), ``""`` for text, flags and indices. A
parameter column's unit is the disturbance parameter table's
(:mod:`rfp_sim.disturbance.parameters`: ``peak`` [N], ``direction`` [deg], ``width`` [s²], ...)
or the swept setting's (:data:`~rfp_sim.study.spec.SETTING_UNITS`).

:func:`row_problem` checks a row read back from disk against this schema and against the
episode it claims to be.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import pyarrow as pa

from rfp_sim.disturbance.parameters import disturbance_kind
from rfp_sim.errors import DisturbanceError
from rfp_sim.sim.failure import FAILURE_KINDS
from rfp_sim.study.spec import SETTING_UNITS

#: Text, flags and indices: no unit.
NO_UNIT = ""
#: A number without dimension (a count, a ratio).
DIMENSIONLESS = "1"

#: The category type of ``failure_kind``: its dictionary is always every kind, in order.
FAILURE_KIND_TYPE = pa.dictionary(pa.int8(), pa.string())

_FIXED: tuple[tuple[str, pa.DataType, str], ...] = (
    ("study", pa.string(), NO_UNIT), ("key", pa.string(), NO_UNIT),
    ("trajectory", pa.string(), NO_UNIT), ("setting", pa.int64(), NO_UNIT),
    ("replicate", pa.int64(), NO_UNIT), ("seed", pa.int64(), NO_UNIT),
    ("disturbance", pa.string(), NO_UNIT))
_RESULTS: tuple[tuple[str, pa.DataType, str], ...] = (
    ("failed", pa.bool_(), NO_UNIT), ("failure_kind", FAILURE_KIND_TYPE, NO_UNIT),
    ("failure_reason", pa.string(), NO_UNIT), ("failure_time_s", pa.float64(), "s"),
    ("diverged", pa.bool_(), NO_UNIT), ("steps_completed", pa.int64(), DIMENSIONLESS),
    ("saturated_pct", pa.float64(), "%"), ("max_err_ee_m", pa.float64(), "m"),
    ("rms_err_ee_m", pa.float64(), "m"), ("max_err_joint_rad", pa.float64(), "rad"),
    ("min_margin_exact_n", pa.float64(), "N"), ("min_margin_pinv_n", pa.float64(), "N"),
    ("max_f_ext_n", pa.float64(), "N"), ("time_outside_exact_s", pa.float64(), "s"),
    ("margin_at_first_saturation_n", pa.float64(), "N"),
    ("predicted_onset_n", pa.float64(), "N"), ("predicted_onset_flags", pa.string(), NO_UNIT),
    ("predicted_onset_reason", pa.string(), NO_UNIT), ("measured_onset_n", pa.float64(), "N"))
_KNOWN = {name for name, _, _ in (*_FIXED, *_RESULTS)}
_PYTHON_TYPES = {pa.string(): (str,), pa.int64(): (int,), pa.bool_(): (bool,),
                 pa.float64(): (float, int), FAILURE_KIND_TYPE: (str,)}
_TYPE_NAMES = {pa.string(): "string", pa.int64(): "integer", pa.bool_(): "boolean",
               pa.float64(): "number",
               FAILURE_KIND_TYPE: f"failure kind ({', '.join(FAILURE_KINDS)})"}


def parameter_unit(disturbance: str, name: str) -> str:
    """The unit of a parameter column: the disturbance parameter table's, or a swept
    setting's (:data:`~rfp_sim.study.spec.SETTING_UNITS`); dimensionless where the table has
    none (a count, a flag)."""
    if name in SETTING_UNITS:
        return SETTING_UNITS[name]
    try:
        unit = disturbance_kind(disturbance).parameter(name).unit
    except DisturbanceError:
        return DIMENSIONLESS  # a column this study's disturbance does not name
    return unit or DIMENSIONLESS


def _field(name: str, dtype: pa.DataType, unit: str) -> pa.Field:
    return pa.field(name, dtype, metadata={"unit": unit})


def _has_type(value: object, dtype: pa.DataType) -> bool:
    if isinstance(value, bool):
        return dtype == pa.bool_()
    if dtype == FAILURE_KIND_TYPE:
        return value in FAILURE_KINDS
    return isinstance(value, _PYTHON_TYPES[dtype])


def row_problem(row: object, identity: Mapping[str, Any]) -> str | None:
    """What is wrong with ``row`` as the row of the episode whose :func:`row_identity
    <rfp_sim.study.episode.row_identity>` is ``identity`` (None: nothing): every identity
    column with the episode's value, every result column with its type, no other column."""
    if not isinstance(row, Mapping):
        return f"not a JSON object but {type(row).__name__}"
    for name, value in identity.items():
        if name not in row:
            return f"no column {name!r}"
        if row[name] != value or type(row[name]) is bool:
            return f"{name} is {row[name]!r}, not the episode's {value!r}"
    for name, dtype, _ in _RESULTS:
        if name not in row:
            return f"no column {name!r}"
        if not _has_type(row[name], dtype):
            return f"{name} is {row[name]!r}, not a {_TYPE_NAMES[dtype]}"
    extra = sorted(set(row) - set(identity) - {name for name, _, _ in _RESULTS})
    if extra:
        return f"unknown column {extra[0]!r}"
    return None


def schema(rows: Sequence[Mapping[str, Any]]) -> pa.Schema:
    """Fixed columns, then the parameter columns (float64) in first-seen order, then results;
    each field's metadata ``{"unit": ...}`` says its unit (module docstring)."""
    params: dict[str, str] = {}  # name -> unit
    for row in rows:
        for k in row:
            if k not in _KNOWN and k not in params:
                params[k] = parameter_unit(str(row["disturbance"]), k)
    return pa.schema([*(_field(*column) for column in _FIXED),
                      *(_field(p, pa.float64(), unit) for p, unit in params.items()),
                      *(_field(*column) for column in _RESULTS)])


def _column(values: list[Any], dtype: pa.DataType) -> pa.Array:
    """A column; ``failure_kind`` with every kind in its dictionary, used or not (a category
    column has the same categories in every study)."""
    if dtype != FAILURE_KIND_TYPE:
        return pa.array(values, type=dtype)
    index = {kind: i for i, kind in enumerate(FAILURE_KINDS)}
    return pa.DictionaryArray.from_arrays(pa.array([index[v] for v in values], pa.int8()),
                                          pa.array(FAILURE_KINDS, pa.string()))


def to_table(rows: Sequence[Mapping[str, Any]], order: Sequence[str]) -> pa.Table:
    """The rows whose keys are in ``order``, sorted by it, as a table."""
    by_key = {row["key"]: row for row in rows}
    ordered = [by_key[k] for k in order if k in by_key]
    sch = schema(ordered)
    columns = [_column([row.get(f.name) for row in ordered], f.type) for f in sch]
    return pa.Table.from_arrays(columns, schema=sch)
