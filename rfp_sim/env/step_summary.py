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
from typing import Any, NamedTuple

import numpy as np

from rfp_sim.env.observation import Observer
from rfp_sim.process.compiled import MAX_JOINTS, compiled_allowed, load_compiled
from rfp_sim.sim.buffers import RunBuffers

_OUT = 6  # sum, max, first over, saturated cells, EE error norm, joint error norm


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
    ee_error_m: np.ndarray  # (3,) [m] FK(q_ref) − p_EE at the observed row, not clipped
    err_ee_norm_m: float  # ‖ee_error_m‖ [m]
    err_joint_rad: float  # ‖q_ref − q‖ at the observed row [rad]


class NumpyStepRows:
    """:class:`StepSummary` of ``run``'s rows with NumPy; ``ee_planned`` (rows, 3) [m],
    ``bound_m`` the EE error that fails."""

    def __init__(self, run: RunBuffers, ee_planned: np.ndarray, observer: Observer,
                 bound_m: float) -> None:
        self.run, self.ee_planned, self.observer, self.bound_m = run, ee_planned, observer, \
            bound_m
        self._flat = np.empty(observer.low.shape[0])
        self._sl = list(observer.slices.values())

    def __call__(self, k0: int, k1: int, row: int, f_last: np.ndarray, phase: float,
                 exact: float, pinv: float) -> StepSummary:
        """The block ``k0:k1``, the observation at ``row`` under ``f_last`` (3,) [N] with the
        margins ``exact``, ``pinv`` [N] at the ``phase`` t / T."""
        run, flat, sl = self.run, self._flat, self.observer.slices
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
        flat[sl["f_ext_n"]] = f_last
        ee_error = flat[sl["ee_error_m"]]
        return StepSummary(
            err, np.logical_or.reduce(sat, axis=1), np.logical_or.reduce(sat, axis=0),
            float(np.add.reduce(err)), float(np.maximum.reduce(err)) if err.size else 0.0,
            int(over[0]) if over.size else -1, int(np.count_nonzero(sat)),
            self.observer.clipped(flat), ee_error, _norm(ee_error),
            _norm(run.q_ref[row] - run.q[row]))


def _norm(x: np.ndarray) -> float:
    """Euclidean norm of a vector."""
    return math.sqrt(float(x.dot(x)))


_POINTERS = ("ee_planned", "ee", "tau", "q", "v", "q_ref", "v_ref", "f_ext", "tau_lo", "tau_hi",
             "low", "high", "err", "sat_row", "sat_joint", "flat", "values", "out")
_STRIDES = ("ee_stride", "tau_stride", "q_stride", "v_stride", "q_ref_stride", "v_ref_stride",
            "f_ext_stride")


class _Rows(ctypes.Structure):
    _fields_ = [*((name, ctypes.c_void_p) for name in _POINTERS),
                *((name, ctypes.c_longlong) for name in _STRIDES),
                ("n", ctypes.c_int), ("dim", ctypes.c_int), ("bound_m", ctypes.c_double)]


@functools.cache
def _function() -> Any:
    fn = load_compiled("rfp_sim.env._step_summary", "rfp_step_summary", (_Rows,))
    if fn is not None:
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_void_p, *[ctypes.c_int] * 4, *[ctypes.c_double] * 3]
    return fn


def _rows_of(x: np.ndarray, width: int) -> int | None:
    """The row stride of ``x`` (rows, width) float64 in doubles, or None where its rows are
    not contiguous."""
    if x.dtype != np.float64 or x.ndim != 2 or x.shape[1] != width or \
            (width > 1 and x.strides[1] != 8) or x.strides[0] % 8:
        return None
    return x.strides[0] // 8


class CompiledStepRows:
    """:class:`NumpyStepRows` in the compiled code, ``run``'s arrays bound once."""

    def __init__(self, run: RunBuffers, ee_planned: np.ndarray, observer: Observer,
                 bound_m: float) -> None:
        fn = _function()
        assert fn is not None  # step_rows checked it
        n, rows = run.q.shape[1], run.q.shape[0]
        self.run, self.ee_planned, self.observer = run, ee_planned, observer
        self._planned = np.ascontiguousarray(ee_planned, dtype=float)
        self._bounds = (np.ascontiguousarray(observer.low), np.ascontiguousarray(observer.high),
                        np.ascontiguousarray(run.tau_lo, dtype=float),
                        np.ascontiguousarray(run.tau_hi, dtype=float))
        self._err = np.zeros(rows)
        self._sat_row = np.zeros(rows, dtype=bool)
        self._sat_joint = np.zeros(n, dtype=bool)
        self._flat = np.zeros(observer.low.shape[0])
        self._values = np.zeros(observer.low.shape[0], dtype=np.float32)
        self._out = np.zeros(_OUT)
        self._ee_error = self._flat[observer.slices["ee_error_m"]]
        strides = {name: _rows_of(getattr(run, attr), width) for name, attr, width in (
            ("ee_stride", "ee", 3), ("tau_stride", "tau_cmd", n), ("q_stride", "q", n),
            ("v_stride", "v", n), ("q_ref_stride", "q_ref", n), ("v_ref_stride", "v_ref", n),
            ("f_ext_stride", "f_ext", 3))}
        c = self._c = _Rows(**{k: int(v) for k, v in strides.items() if v is not None})
        c.ee_planned = self._planned.ctypes.data
        c.ee, c.tau, c.q, c.v = (x.ctypes.data for x in (run.ee, run.tau_cmd, run.q, run.v))
        c.q_ref, c.v_ref, c.f_ext = (x.ctypes.data for x in (run.q_ref, run.v_ref, run.f_ext))
        c.low, c.high, c.tau_lo, c.tau_hi = (x.ctypes.data for x in self._bounds)
        c.err, c.sat_row, c.sat_joint = (x.ctypes.data for x in (self._err, self._sat_row,
                                                                   self._sat_joint))
        c.flat, c.values, c.out = (x.ctypes.data for x in (self._flat, self._values,
                                                            self._out))
        c.n, c.dim, c.bound_m = n, self._flat.shape[0], float(bound_m)
        self._call = functools.partial(fn, ctypes.addressof(c))

    @property
    def address(self) -> int:
        """The address of the bound rows (the C struct ``RfpStepRows``)."""
        return ctypes.addressof(self._c)

    def __call__(self, k0: int, k1: int, row: int, f_last: np.ndarray, phase: float,
                 exact: float, pinv: float) -> StepSummary:
        """:meth:`NumpyStepRows.__call__`; ``f_last`` must be row k1 − 1 of the run's f_ext
        (zero when k1 = k0)."""
        if self._call(k0, k1, row, k1 - 1 if k1 > k0 else -1, phase, exact, pinv):
            raise AssertionError("the compiled step summary refused its layout")  # checked
        count = k1 - k0
        total, top, first, cells, ee_norm, joint_norm = self._out.tolist()
        return StepSummary(self._err[:count], self._sat_row[:count], self._sat_joint, total,
                           top, int(first), int(cells), self._values.copy(), self._ee_error,
                           ee_norm, joint_norm)


def compiled_layout(run: RunBuffers, ee_planned: np.ndarray, observer: Observer) -> bool:
    """The compiled summary takes ``run``'s rows: rows of contiguous float64, n ≤ 64 joints,
    the observation's layout for n, a planned EE path for every row."""
    n = run.q.shape[1]
    return n <= MAX_JOINTS and observer.low.shape[0] == 4 * n + 9 and ee_planned.ndim == 2 \
        and ee_planned.shape[1] == 3 and ee_planned.shape[0] >= run.q.shape[0] and \
        all(_rows_of(getattr(run, a), w) is not None for a, w in (
            ("ee", 3), ("tau_cmd", n), ("q", n), ("v", n), ("q_ref", n), ("v_ref", n),
            ("f_ext", 3)))


def step_rows(run: RunBuffers, ee_planned: np.ndarray, observer: Observer,
              bound_m: float) -> NumpyStepRows | CompiledStepRows:
    """The compiled summariser of ``run``'s rows where it is built and takes their layout
    (:func:`compiled_layout`), else the NumPy one."""
    compiled = compiled_allowed() and _function() is not None and \
        compiled_layout(run, ee_planned, observer)
    return (CompiledStepRows if compiled else NumpyStepRows)(run, ee_planned, observer,
                                                             bound_m)
