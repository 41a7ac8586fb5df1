""":mod:`rfp_sim.env.step_summary` for a group of a vector environment's sub-environments.

The G sub-environments of a group each ran the same B ≥ 1 physics rows of one action period
from their own row k0 and are observed at k1 = k0 + B under the last row's force. The summary
holds, per sub-environment, what :class:`~rfp_sim.env.step_summary.StepSummary` holds for one,
as (G, ·) arrays. :class:`NumpyGroupRows` stacks each sub-environment's
:class:`~rfp_sim.env.step_summary.NumpyStepRows` (the reference); :class:`CompiledGroupRows`
runs ``rfp_group_summary`` of ``_step_summary.c`` over the sub-environments' bound rows in one
call. The values are equal but for the two norms (as for one step).
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from rfp_sim.env.observation import Observer
from rfp_sim.env.step_summary import (
    SUMMARY_WIDTH,
    CompiledStepRows,
    NumpyStepRows,
    SummaryError,
    compiled,
    compiled_layout,
    load_summary,
)
from rfp_sim.sim.buffers import RunBuffers


class GroupSummary(NamedTuple):
    """G sub-environments' steps of B rows each (module docstring); new arrays."""

    err_ee_m: np.ndarray  # (G, B) [m]
    saturated_step: np.ndarray  # (G, B) bool
    saturated_joint: np.ndarray  # (G, n) bool
    err_sum_m: np.ndarray  # (G,) [m] Σ e_k, as np.add.reduce sums each row
    err_max_m: np.ndarray  # (G,) [m] NaN where an error is
    first_over: np.ndarray  # (G,) int, -1 where no error is over the bound
    saturated_cells: np.ndarray  # (G,) int
    values: np.ndarray  # (G, D) float32 flat observations
    err_ee_norm_m: np.ndarray  # (G,) [m]
    err_joint_rad: np.ndarray  # (G,) [rad]


def _check_group(arms: np.ndarray, k0: np.ndarray, steps: int, envs: int, rows: int) -> None:
    if not (steps >= 1 and arms.size and arms.shape == k0.shape and arms.min() >= 0 and
            arms.max() < envs and k0.min() >= 0 and k0.max() + steps < rows):
        raise SummaryError(f"a group of sub-environments {arms.tolist()} of {envs} stepping "
                           f"{steps} rows from {k0.tolist()} is not within runs of {rows} "
                           "rows")


class NumpyGroupRows:
    """:class:`GroupSummary` of the sub-environments' ``runs`` with NumPy: each one's
    :class:`~rfp_sim.env.step_summary.NumpyStepRows`, stacked; ``ee_planned`` (rows, 3) [m]
    is their common planned EE path."""

    def __init__(self, runs: Sequence[RunBuffers], ee_planned: np.ndarray, observer: Observer,
                 bound_m: float) -> None:
        self._each = [NumpyStepRows(run, ee_planned, observer, bound_m) for run in runs]
        self._rows = runs[0].q.shape[0]

    def __call__(self, arms: np.ndarray, k0: np.ndarray, steps: int, phase: np.ndarray,
                 exact: np.ndarray, pinv: np.ndarray) -> GroupSummary:
        """Arms ``arms`` (G,) of the batch from rows ``k0`` (G,), ``steps`` ≥ 1 rows each, with
        the phases t / T and margins [N] (G,) of their observed states."""
        _check_group(arms, k0, steps, len(self._each), self._rows)
        found = [self._each[i](k, k + steps, k + steps, *inputs) for i, k, *inputs in
                 zip(arms.tolist(), k0.tolist(), phase.tolist(), exact.tolist(), pinv.tolist(),
                     strict=True)]
        return GroupSummary(*(np.array([getattr(one, name) for one in found])
                              for name in GroupSummary._fields))


@functools.cache
def _function() -> Callable[..., int] | None:
    return load_summary("rfp_group_summary",
                        [ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p,
                         ctypes.c_int, ctypes.c_int, *[ctypes.c_void_p] * 8])


class CompiledGroupRows:
    """:class:`NumpyGroupRows` in the compiled code: each sub-environment's ``runs[i]`` bound
    once (:class:`~rfp_sim.env.step_summary.CompiledStepRows`)."""

    def __init__(self, runs: Sequence[RunBuffers], ee_planned: np.ndarray, observer: Observer,
                 bound_m: float) -> None:
        fn = _function()
        if fn is None:
            raise SummaryError("the compiled group summary is not built; use group_rows(), "
                               "which falls back to NumPy")
        self._fn = fn
        self._bound = [CompiledStepRows(run, ee_planned, observer, bound_m) for run in runs]
        self._addresses = np.array([b.address for b in self._bound], dtype=np.uintp)
        self._n, self._dim = runs[0].q.shape[1], observer.low.shape[0]
        self._rows = runs[0].q.shape[0]

    def __call__(self, arms: np.ndarray, k0: np.ndarray, steps: int, phase: np.ndarray,
                 exact: np.ndarray, pinv: np.ndarray) -> GroupSummary:
        """:meth:`NumpyGroupRows.__call__`."""
        big = len(arms)
        which, starts = (np.ascontiguousarray(x, dtype=np.intc) for x in (arms, k0))
        inputs = [np.ascontiguousarray(x, dtype=float) for x in (phase, exact, pinv)]
        if not (which.shape == starts.shape == (big,) and
                all(x.shape == (big,) for x in inputs)):
            raise SummaryError(f"a group of {big} sub-environments needs (G,) rows, phases and "
                               "margins")
        err, sat_row = np.empty((big, steps)), np.empty((big, steps), dtype=bool)
        sat_joint, out = np.empty((big, self._n), dtype=bool), np.empty((big, SUMMARY_WIDTH))
        values = np.empty((big, self._dim), dtype=np.float32)
        status = self._fn(self._addresses.ctypes.data, len(self._bound), which.ctypes.data,
                          starts.ctypes.data, big, steps,
                          *(x.ctypes.data for x in (*inputs, err, sat_row, sat_joint, out,
                                                    values)))
        if status:
            _check_group(np.asarray(arms), np.asarray(k0), steps, len(self._bound), self._rows)
            raise SummaryError(f"the compiled group summary refused its layout ({status})")
        return GroupSummary(err, sat_row, sat_joint, out[:, 0], out[:, 1],
                            out[:, 2].astype(np.int64), out[:, 3].astype(np.int64), values,
                            out[:, 4], out[:, 5])


def group_rows(runs: Sequence[RunBuffers], ee_planned: np.ndarray, observer: Observer,
               bound_m: float) -> NumpyGroupRows | CompiledGroupRows:
    """The compiled group summariser of the sub-environments' ``runs`` (the arms of a batch)
    where it is built and takes every run's layout, else NumPy's."""
    if compiled() and _function() is not None and \
            all(compiled_layout(run, ee_planned, observer) for run in runs):
        return CompiledGroupRows(runs, ee_planned, observer, bound_m)
    return NumpyGroupRows(runs, ee_planned, observer, bound_m)
