"""A study's rows: one per episode, in the study's task order, as a ``pyarrow.Table``.

Columns: ``study`` (the study's fingerprint, :meth:`~rfp_sim.study.spec.StudySpec.fingerprint`),
``key`` ("<trajectory>/<setting>/<replicate>"), ``trajectory``, ``setting`` (index into the
sweep grid), ``replicate``, ``seed`` (the episode's seed), ``disturbance`` and each of its
parameters (and any swept setting) by name; then ``failed``, ``failure_reason`` (empty if it did
not fail), ``failure_time_s``, ``diverged``, ``steps_completed``, ``saturated_pct`` (% of steps
with some joint saturated), ``max_err_ee_m``, ``rms_err_ee_m``, ``max_err_joint_rad``,
``min_margin_exact_n``, ``min_margin_pinv_n``, ``max_f_ext_n``, ``time_outside_exact_s`` (time
with f_ext outside the exact admissible set) and ``margin_at_first_saturation_n`` (NaN where it
does not exist); then the onset columns of :mod:`rfp_sim.study.onsets` (``predicted_onset_n``,
``predicted_onset_flags``, ``predicted_onset_reason``, ``measured_onset_n``).

:func:`row_problem` checks a row read back from disk against this schema and against the
episode it claims to be.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import pyarrow as pa

_FIXED: tuple[tuple[str, pa.DataType], ...] = (
    ("study", pa.string()), ("key", pa.string()), ("trajectory", pa.string()),
    ("setting", pa.int64()), ("replicate", pa.int64()), ("seed", pa.int64()),
    ("disturbance", pa.string()))
_RESULTS: tuple[tuple[str, pa.DataType], ...] = (
    ("failed", pa.bool_()), ("failure_reason", pa.string()), ("failure_time_s", pa.float64()),
    ("diverged", pa.bool_()), ("steps_completed", pa.int64()),
    ("saturated_pct", pa.float64()), ("max_err_ee_m", pa.float64()),
    ("rms_err_ee_m", pa.float64()), ("max_err_joint_rad", pa.float64()),
    ("min_margin_exact_n", pa.float64()), ("min_margin_pinv_n", pa.float64()),
    ("max_f_ext_n", pa.float64()), ("time_outside_exact_s", pa.float64()),
    ("margin_at_first_saturation_n", pa.float64()),
    ("predicted_onset_n", pa.float64()), ("predicted_onset_flags", pa.string()),
    ("predicted_onset_reason", pa.string()), ("measured_onset_n", pa.float64()))
_KNOWN = {name for name, _ in (*_FIXED, *_RESULTS)}
_PYTHON_TYPES = {pa.string(): (str,), pa.int64(): (int,), pa.bool_(): (bool,),
                 pa.float64(): (float, int)}
_TYPE_NAMES = {pa.string(): "string", pa.int64(): "integer", pa.bool_(): "boolean",
               pa.float64(): "number"}


def _has_type(value: object, dtype: pa.DataType) -> bool:
    if isinstance(value, bool):
        return dtype == pa.bool_()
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
    for name, dtype in _RESULTS:
        if name not in row:
            return f"no column {name!r}"
        if not _has_type(row[name], dtype):
            return f"{name} is {row[name]!r}, not a {_TYPE_NAMES[dtype]}"
    extra = sorted(set(row) - set(identity) - {name for name, _ in _RESULTS})
    if extra:
        return f"unknown column {extra[0]!r}"
    return None


def schema(rows: Sequence[Mapping[str, Any]]) -> pa.Schema:
    """Fixed columns, then the parameter columns (float64) in first-seen order, then results."""
    params: list[str] = []
    for row in rows:
        params.extend(k for k in row if k not in _KNOWN and k not in params)
    return pa.schema([*_FIXED, *((p, pa.float64()) for p in params), *_RESULTS])


def to_table(rows: Sequence[Mapping[str, Any]], order: Sequence[str]) -> pa.Table:
    """The rows whose keys are in ``order``, sorted by it, as a table."""
    by_key = {row["key"]: row for row in rows}
    ordered = [by_key[k] for k in order if k in by_key]
    sch = schema(ordered)
    columns = {f.name: [row.get(f.name) for row in ordered] for f in sch}
    return pa.table(columns, schema=sch)
