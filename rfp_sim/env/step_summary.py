r"""What one environment step reads off its loop's rows, in one pass.

For the block of physics rows :math:`k_0 \le k < k_1` an action period ran: each row's EE
error :math:`e_k = \lVert p_{planned,k} - p_k \rVert` [m], whether any joint's command left
:math:`[\tau_{lo}, \tau_{hi}]` at each row and at each joint, the count of saturated
(row, joint) cells, :math:`\sum_k e_k` (as ``np.add.reduce`` sums), :math:`\max_k e_k` (NaN if
one is) and the first row whose error is not within the failure bound; and at the observed
row, the observation (:mod:`rfp_sim.env.observation`: its flat vector clipped into the space's
bounds as float32) with the norms of its EE error and of :math:`q_{ref} - q`.

:class:`NumpyStepRows` computes them with NumPy (the reference); :class:`CompiledStepRows`
in ``_step_summary.c`` (built with the package where a C compiler is present; ``RFP_SIM_KERNEL=0``
keeps NumPy), where one step's dozen NumPy calls on 10-row arrays cost more than the arithmetic.
:mod:`rfp_sim.env.group_summary` does the same for a vector environment's sub-environments.
Their values are equal (the same operations in the same order; tested), except the two norms,
which NumPy leaves to BLAS's dot product and may round in the last bit.
"""

from __future__ import annotations

import ctypes
import functools
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from rfp_sim.env.observation import Observer
from rfp_sim.errors import RfpSimError
from rfp_sim.process.compiled import MAX_JOINTS, compiled_allowed, load_compiled
from rfp_sim.sim.buffers import RunBuffers

#: the summary's numbers per step (RFP_SUMMARY_WIDTH in C): the errors' sum and maximum, the
#: first row over the bound, the saturated cells, the EE error norm and the joint error norm
SUMMARY_WIDTH = 6


class SummaryError(RfpSimError):
    """Rows a summary cannot read: outside the run's, or a layout the compiled code does not
    take."""


class StepSummary(NamedTuple):
    """One step's rows (module docstring); the arrays are the summariser's own buffers,
    valid until its next call, except ``values``, which is new."""

    err_ee_m: np.ndarray  # (B,) [m]
    saturated_step: np.ndarray  # (B,) bool
    saturated_joint: np.ndarray  # (n,) bool
    err_sum_m: float  # Σ e_k [m] (0 for B = 0)
    err_max_m: float  # max e_k [m], NaN if one is (0 for B = 0)
    first_over: int  # first row of the block with e_k not <= the bound, -1 if none
    saturated_cells: int  # (row, joint) pairs saturated
    values: np.ndarray  # (D,) float32, the observation's flat vector
    err_ee_norm_m: float  # ‖FK(q_ref) − p_EE‖ at the observed row [m]
    err_joint_rad: float  # ‖q_ref − q‖ at the observed row [rad]

    @property
    def cells(self) -> int:
        """The (row, joint) pairs of the block."""
        return self.saturated_step.shape[0] * self.saturated_joint.shape[0]


def _check_rows(rows: int, k0: int, k1: int, row: int) -> None:
    if not (0 <= k0 <= k1 <= rows and 0 <= row < rows):
        raise SummaryError(f"rows {k0}:{k1} observed at {row} are not rows of a run of {rows}")


class NumpyStepRows:
    """:class:`StepSummary` of ``run``'s rows with NumPy; ``ee_planned`` (≥ rows, 3) [m],
    ``bound_m`` the EE error that fails."""

    def __init__(self, run: RunBuffers, ee_planned: np.ndarray, observer: Observer,
                 bound_m: float) -> None:
        self.run, self.ee_planned, self.observer = run, ee_planned, observer
        self.bound_m = bound_m
        self._flat = np.empty(observer.low.shape[0])

    def __call__(self, k0: int, k1: int, row: int, phase: float, exact: float, pinv: float
                 ) -> StepSummary:
        """The block ``k0:k1``, and the observation at ``row`` under row k1 − 1's force (zero
        when k1 = k0) with the margins ``exact``, ``pinv`` [N] at the ``phase`` t / T."""
        run, flat, sl = self.run, self._flat, self.observer.slices
        _check_rows(run.q.shape[0], k0, k1, row)
        diff = self.ee_planned[k0:k1] - run.ee[k0:k1]  # (B, 3) [m]
        err = np.sqrt(np.add.reduce(diff * diff, axis=1))  # (B,) [m]
        tau = run.tau_cmd[k0:k1]  # (B, n)
        sat = (tau < run.tau_lo) | (tau > run.tau_hi)  # (B, n)
        over = np.flatnonzero(~(err <= self.bound_m))  # NaN is over
        np.concatenate((run.q[row], run.v[row], run.q_ref[row], run.v_ref[row]),
                       out=flat[:sl["phase"].start])
        flat[sl["phase"].start] = phase
        np.subtract(self.ee_planned[row], run.ee[row], out=flat[sl["ee_error_m"]])
        flat[sl["margin_exact_n"].start], flat[sl["margin_pinv_n"].start] = exact, pinv
        flat[sl["f_ext_n"]] = run.f_ext[k1 - 1] if k1 > k0 else 0.0
        return StepSummary(
            err, np.logical_or.reduce(sat, axis=1), np.logical_or.reduce(sat, axis=0),
            float(np.add.reduce(err)), float(np.maximum.reduce(err)) if err.size else 0.0,
            int(over[0]) if over.size else -1, int(np.count_nonzero(sat)),
            self.observer.clipped(flat), _norm(flat[sl["ee_error_m"]]),
            _norm(run.q_ref[row] - run.q[row]))


def _norm(x: np.ndarray) -> float:
    """Euclidean norm of a vector."""
    return math.sqrt(float(x.dot(x)))


_POINTERS = ("ee_planned", "ee", "tau", "q", "v", "q_ref", "v_ref", "f_ext", "tau_lo", "tau_hi",
             "low", "high", "err", "sat_row", "sat_joint", "flat", "values", "out")
#: the run's arrays of rows the C code reads, by its name for their stride, and their width
_RUN_ROWS = {"ee_stride": ("ee", 3), "tau_stride": ("tau_cmd", 0), "q_stride": ("q", 0),
             "v_stride": ("v", 0), "q_ref_stride": ("q_ref", 0), "v_ref_stride": ("v_ref", 0),
             "f_ext_stride": ("f_ext", 3)}  # width 0: n


class StepRowsStruct(ctypes.Structure):
    """``RfpStepRows`` of ``_step_summary.c``: a run's rows and the summary's buffers."""

    _fields_ = [*((name, ctypes.c_void_p) for name in _POINTERS),
                *((name, ctypes.c_longlong) for name in _RUN_ROWS),
                ("rows", ctypes.c_int), ("n", ctypes.c_int), ("dim", ctypes.c_int),
                ("bound_m", ctypes.c_double)]


def load_summary(entry: str, argtypes: list[Any]) -> Callable[..., int] | None:
    """The compiled function ``entry`` of ``_step_summary.c`` with its ``argtypes`` set (it
    returns an int status), or None where the module is not built or is stale."""
    fn = load_compiled("rfp_sim.env._step_summary", entry, (StepRowsStruct,))
    if fn is not None:
        fn.restype = ctypes.c_int
        fn.argtypes = argtypes
    return fn


@functools.cache
def _function() -> Callable[..., int] | None:
    return load_summary("rfp_step_summary",
                        [ctypes.c_void_p, *[ctypes.c_int] * 4, *[ctypes.c_double] * 3])


def compiled() -> bool:
    """The compiled summaries are built and not switched off (``RFP_SIM_KERNEL=0``)."""
    return compiled_allowed() and _function() is not None


def _row_stride(x: np.ndarray, width: int) -> int | None:
    """The row stride of ``x`` (rows, width) float64 in doubles, or None where its rows are
    not contiguous."""
    if x.dtype != np.float64 or x.ndim != 2 or x.shape[1] != width or \
            (width > 1 and x.strides[1] != 8) or x.strides[0] % 8:
        return None
    return x.strides[0] // 8


def compiled_layout(run: RunBuffers, ee_planned: np.ndarray, observer: Observer) -> bool:
    """The compiled summary takes ``run``'s rows: rows of contiguous float64, n ≤ 64 joints,
    the observation's layout for n, a planned EE path for every row."""
    n = run.q.shape[1]
    return n <= MAX_JOINTS and observer.low.shape[0] == 4 * n + 9 and \
        ee_planned.ndim == 2 and ee_planned.shape[1] == 3 and \
        ee_planned.shape[0] >= run.q.shape[0] and \
        all(_row_stride(getattr(run, name), width or n) is not None
            for name, width in _RUN_ROWS.values())


class CompiledStepRows:
    """:class:`NumpyStepRows` in the compiled code, ``run``'s arrays bound once (they are
    kept here, so the addresses stay valid)."""

    def __init__(self, run: RunBuffers, ee_planned: np.ndarray, observer: Observer,
                 bound_m: float) -> None:
        fn = _function()
        if fn is None or not compiled_layout(run, ee_planned, observer):
            raise SummaryError("the compiled step summary is not built or does not take these "
                               "rows; use step_rows(), which falls back to NumPy")
        n, rows = run.q.shape[1], run.q.shape[0]
        self.run, self.ee_planned, self.observer = run, ee_planned, observer
        read = {name: getattr(run, attr) for name, (attr, _) in _RUN_ROWS.items()}
        planned = np.ascontiguousarray(ee_planned, dtype=float)
        bounds = [np.ascontiguousarray(x, dtype=float) for x in (
            observer.low, observer.high, run.tau_lo, run.tau_hi)]
        self._err, self._sat_row = np.zeros(rows), np.zeros(rows, dtype=bool)
        self._sat_joint = np.zeros(n, dtype=bool)
        self._flat = np.zeros(observer.low.shape[0])
        self._values = np.zeros(observer.low.shape[0], dtype=np.float32)
        self._out = np.zeros(SUMMARY_WIDTH)
        self._keep = (read, planned, bounds)  # every array whose address the struct holds
        c = self._c = StepRowsStruct(**{name: _row_stride(x, x.shape[1]) for name, x in
                                        read.items()})
        c.ee_planned = planned.ctypes.data
        c.ee, c.tau, c.q, c.v = (read[k].ctypes.data for k in ("ee_stride", "tau_stride",
                                                                "q_stride", "v_stride"))
        c.q_ref, c.v_ref, c.f_ext = (read[k].ctypes.data for k in ("q_ref_stride",
                                                                   "v_ref_stride",
                                                                   "f_ext_stride"))
        c.low, c.high, c.tau_lo, c.tau_hi = (x.ctypes.data for x in bounds)
        c.err, c.sat_row, c.sat_joint = (x.ctypes.data for x in (self._err, self._sat_row,
                                                                   self._sat_joint))
        c.flat, c.values, c.out = (x.ctypes.data for x in (self._flat, self._values,
                                                            self._out))
        c.rows, c.n, c.dim, c.bound_m = rows, n, self._flat.shape[0], float(bound_m)
        self._call = functools.partial(fn, ctypes.addressof(c))

    @property
    def address(self) -> int:
        """The address of the bound rows (the C struct ``RfpStepRows``)."""
        return ctypes.addressof(self._c)

    def __call__(self, k0: int, k1: int, row: int, phase: float, exact: float, pinv: float
                 ) -> StepSummary:
        """:meth:`NumpyStepRows.__call__`."""
        status = self._call(k0, k1, row, k1 - 1 if k1 > k0 else -1, phase, exact, pinv)
        if status or k1 < k0:
            _check_rows(self._c.rows, k0, k1, row)  # raises for rows outside the run's
            raise SummaryError(f"the compiled step summary refused its layout ({status})")
        count = k1 - k0
        total, top, first, cells, ee_norm, joint_norm = self._out.tolist()
        return StepSummary(self._err[:count], self._sat_row[:count], self._sat_joint, total,
                           top, int(first), int(cells), self._values.copy(), ee_norm,
                           joint_norm)


def step_rows(run: RunBuffers, ee_planned: np.ndarray, observer: Observer,
              bound_m: float) -> NumpyStepRows | CompiledStepRows:
    """The compiled summariser of ``run``'s rows where it is built and takes their layout
    (:func:`compiled_layout`), else the NumPy one."""
    if compiled() and compiled_layout(run, ee_planned, observer):
        return CompiledStepRows(run, ee_planned, observer, bound_m)
    return NumpyStepRows(run, ee_planned, observer, bound_m)
