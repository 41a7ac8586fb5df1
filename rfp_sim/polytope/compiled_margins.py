"""The margins of many states in compiled code where it is built, else (and off its generic
path) :func:`~rfp_sim.polytope.residual_margins.residual_margins`.

``_margins.c`` evaluates, state by state, the closed forms of the NumPy routines (both balls,
admissibility, both directional margins) for a task space of m = 3; states off their generic
path — a negligible Jacobian column, a near-singular J Jᵀ, a pinv radius that is not finite —
and every planar (m = 2) batch are left to the NumPy routines, which hold the rules for them.
The values agree with the NumPy routines' to rounding (the same formulas, sums in another
order; ``tests/test_polytope_compiled_margins.py``). ``pip install .`` builds the module where a
C compiler is present; ``RFP_SIM_KERNEL=0`` in the environment keeps every call in NumPy.
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope._checks import check_force, check_inputs
from rfp_sim.polytope.halfspaces import ZERO_ROW_RTOL
from rfp_sim.polytope.pinv_ball import GRAM_RTOL
from rfp_sim.polytope.residual_margins import residual_margins
from rfp_sim.polytope.zonotope import PARALLEL_RTOL
from rfp_sim.process.compiled import MAX_JOINTS, compiled_allowed, load_compiled


class _Tolerances(ctypes.Structure):
    _fields_ = [("zero_row_rtol", ctypes.c_double), ("parallel_rtol", ctypes.c_double),
                ("gram_rtol", ctypes.c_double), ("tol", ctypes.c_double)]


class StateMargins(NamedTuple):
    """Each (K,): margins [N] of both methods, whether the force is admissible (exact), and
    the directional margins along the force [N] (NaN where the force is zero or they were
    not asked for)."""

    margin_exact_n: np.ndarray
    margin_pinv_n: np.ndarray
    inside_exact: np.ndarray
    directional_margin_exact_n: np.ndarray
    directional_margin_pinv_n: np.ndarray

    @classmethod
    def undefined(cls, k: int) -> StateMargins:
        """K states without margins: NaN margins, ``inside_exact`` False."""
        nan = np.full(k, np.nan)
        return cls(nan, nan.copy(), np.zeros(k, dtype=bool), nan.copy(), nan.copy())


@functools.cache
def _function() -> Callable[..., int] | None:
    fn = load_compiled("rfp_sim.polytope._margins", "rfp_state_margins", (_Tolerances,))
    if fn is None:
        return None
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.c_int, ctypes.c_int, *[ctypes.c_void_p] * 5, ctypes.c_int,
                   ctypes.POINTER(_Tolerances), *[ctypes.c_void_p] * 6]
    return fn


def compiled() -> bool:
    """The compiled margins are built and not switched off (``RFP_SIM_KERNEL=0``)."""
    return compiled_allowed() and _function() is not None


def state_margin_arrays(J: np.ndarray, tau: np.ndarray, tau_min: np.ndarray,
                        tau_max: np.ndarray, force: np.ndarray, *, tol: float = 1e-9,
                        directional: bool = True) -> StateMargins:
    """The margins of M states: J (M, m, n), τ (M, n) [N·m], limits (n,) [N·m], force (M, m)
    [N] (see the module docstring); inputs checked as the NumPy routines check them."""
    jacobian, torque, lower, upper = check_inputs(J, tau, tau_min, tau_max)
    f = check_force(force, jacobian)
    fn = _function() if compiled() else None
    rows, m, n = jacobian.shape if jacobian.ndim == 3 else (0, 0, 0)
    if fn is None or m != 3 or n > MAX_JOINTS or rows == 0:
        return _numpy(jacobian, torque, lower, upper, f, tol, directional)
    jac, tq, fc = (np.ascontiguousarray(x, dtype=float) for x in (jacobian, torque, f))
    lo, hi = np.ascontiguousarray(lower, dtype=float), np.ascontiguousarray(upper, dtype=float)
    out = StateMargins(np.empty(rows), np.empty(rows), np.zeros(rows, dtype=bool),
                       np.empty(rows), np.empty(rows))
    fallback = np.zeros(rows, dtype=np.uint8)
    tolerances = _Tolerances(ZERO_ROW_RTOL, PARALLEL_RTOL, GRAM_RTOL, float(tol))
    left = fn(rows, n, *(x.ctypes.data for x in (jac, tq, lo, hi, fc)), int(directional),
              ctypes.byref(tolerances), *(x.ctypes.data for x in (*out, fallback)))
    if left:
        bad = fallback.astype(bool)
        rest = _numpy(jac[bad], tq[bad], lo, hi, fc[bad], tol, directional)
        for target, values in zip(out, rest, strict=True):
            target[bad] = values
    return out


def _numpy(J: np.ndarray, tau: np.ndarray, lower: np.ndarray, upper: np.ndarray,
           f: np.ndarray, tol: float, directional: bool) -> StateMargins:
    found = residual_margins(J, tau, lower, upper, f, tol=tol, directional=directional)
    balls = found.balls
    return StateMargins(np.asarray(balls.exact.radius_n, dtype=float),
                        np.asarray(balls.pinv.radius_n, dtype=float),
                        np.asarray(balls.admissible, dtype=bool), found.along_exact_n,
                        found.along_pinv_n)


class OneStateMargins:
    """Both radii [N] and admissibility of one state at a time for fixed limits (n,) [N·m],
    in the compiled code with its buffers bound once (an environment's observation needs one
    state per step, where the checks and allocations of :func:`state_margin_arrays` cost more
    than the closed forms). :meth:`__call__` returns None where the state is off the compiled
    generic path; the caller then takes the NumPy routines."""

    def __init__(self, tau_min: np.ndarray, tau_max: np.ndarray, tol: float = 1e-9) -> None:
        fn = _function()
        if fn is None:
            raise PolytopeError("the compiled margins are not built")  # callers check compiled()
        n = int(np.size(tau_min))
        self._jac, self._tau, self._force = np.zeros((3, n)), np.zeros(n), np.zeros(3)
        self._lo = np.ascontiguousarray(tau_min, dtype=float)
        self._hi = np.ascontiguousarray(tau_max, dtype=float)
        self._out = np.zeros(4)  # exact, pinv, and the two (unused) directional margins
        self._flags = np.zeros(2, dtype=np.uint8)  # inside, fallback
        self._tolerances = _Tolerances(ZERO_ROW_RTOL, PARALLEL_RTOL, GRAM_RTOL, float(tol))
        out, flags = self._out.ctypes.data, self._flags.ctypes.data
        self._call = functools.partial(
            fn, 1, n, self._jac.ctypes.data, self._tau.ctypes.data, self._lo.ctypes.data,
            self._hi.ctypes.data, self._force.ctypes.data, 0, ctypes.byref(self._tolerances),
            out, out + 8, flags, out + 16, out + 24, flags + 1)

    def __call__(self, J: np.ndarray, tau: np.ndarray, force: np.ndarray
                 ) -> tuple[float, float, bool] | None:
        """(r_exact [N], r_pinv [N], f admissible) of J (3, n), τ (n,) [N·m], f (3,) [N]."""
        self._jac[...] = J
        self._tau[...] = tau
        self._force[...] = force
        if self._call():
            return None
        exact, pinv = self._out[:2].tolist()
        return exact, pinv, bool(self._flags[0])
