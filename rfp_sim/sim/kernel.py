"""The compiled physics steps (``_kernel.c``) bound to a batch's arms through ctypes.

:class:`~rfp_sim.sim.batch.BatchLoop` runs its segments of physics steps in C where the
compiled module was built with the package (``pip install .`` compiles it when a C compiler
is present; without one the install goes on and the loop stays in Python) and the arms allow
it: every arm's controller is :class:`~rfp_sim.controllers.ComputedTorque` on the plant's own
inverse dynamics (:mod:`rfp_sim.sim.plant_dynamics`), and no arm has step hooks. The C code
makes the same MuJoCo calls and the same floating-point operations in the same order as the
Python loop, which stays the reference the tests compare it with; ``RFP_SIM_KERNEL=0`` in
the environment makes every loop take the Python path.

MuJoCo's functions are taken from the shared library the ``mujoco`` package loaded, and the
arms' MjData arrays are passed as the addresses of the package's persistent NumPy views, so
the kernel follows the installed MuJoCo without a header or a rebuild.

A MuJoCo fatal error (``mju_error``) inside a compiled call ends the process: the bindings
turn it into ``mujoco.FatalError`` only around their own calls (the Python loop raises it).
A signal is handled between calls, each of at most :data:`STEPS_PER_CALL` arm-steps.

ctypes, the compiled module and MuJoCo's library are loaded when the first batch asks for the
kernel, not at import.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
from collections.abc import Callable, Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from rfp_sim.errors import SimulationError
from rfp_sim.process.compiled import MAX_JOINTS as MAX_JOINTS
from rfp_sim.process.compiled import compiled_allowed, load_compiled

_c_int = ctypes.c_int

#: The most arms one compiled segment takes (``MAX_ARMS`` of ``_kernel.c``) and the longest
#: control or check period in steps (a batch beyond either, or beyond
#: :data:`~rfp_sim.process.compiled.MAX_JOINTS`, runs in Python).
MAX_ARMS, MAX_PERIOD = 4096, 2**31 - 1

#: Arm-steps of one call (about 0.2 s): a signal (Ctrl-C) is handled between calls.
STEPS_PER_CALL = 50_000


class _Api(ctypes.Structure):
    _fields_ = [("step1", ctypes.c_void_p), ("step2", ctypes.c_void_p),
                ("get_state", ctypes.c_void_p), ("jac_site", ctypes.c_void_p),
                ("mul_m", ctypes.c_void_p), ("mul_mat_t_vec", ctypes.c_void_p),
                ("state_spec", _c_int)]


class _Layout(ctypes.Structure):
    _fields_ = [(name, _c_int) for name in (
        "n", "width", "inp_width", "ee", "m_a", "bias", "jac", "tau", "margins",
        "control_every", "check_every", "warn_qpos", "warn_qvel", "warn_qacc", "warn_stride")]


class _Arm(ctypes.Structure):
    _fields_ = [
        ("model", ctypes.c_void_p), ("data", ctypes.c_void_p), ("now", ctypes.c_void_p),
        ("inp_now", ctypes.c_void_p), ("out", ctypes.c_void_p), ("inp", ctypes.c_void_p),
        ("site_xpos", ctypes.c_void_p), ("qfrc_bias", ctypes.c_void_p),
        ("qfrc_applied", ctypes.c_void_p), ("ctrl", ctypes.c_void_p), ("act", ctypes.c_void_p),
        ("gear", ctypes.c_void_p), ("push_jac", ctypes.c_void_p),
        ("push_rows", ctypes.c_void_p), ("pushed_last", ctypes.c_void_p),
        ("gains", ctypes.c_void_p), ("error_sum", ctypes.c_void_p), ("integrates", _c_int),
        ("extra", ctypes.c_void_p), ("lo", ctypes.c_void_p), ("hi", ctypes.c_void_p),
        ("speed_bound", ctypes.c_void_p), ("warnings", ctypes.c_void_p),
        ("warn_base", _c_int * 3), ("site", _c_int), ("row", _c_int), ("last", _c_int)]


class CompiledLaw(NamedTuple):
    """What the kernel needs of a batched computed-torque law: gains (K, 3, n) [K_p, K_d,
    K_i Δt], error sums Σe (K, n) (views into the law's arrays, C-contiguous rows), and per
    arm whether it integrates and whether its RNEA is the plant's own dynamics."""

    gains: np.ndarray
    error_sum: np.ndarray
    integrates: Sequence[bool]
    from_plant: Sequence[bool]


def _address(a: np.ndarray) -> int:
    return int(a.ctypes.data)


def _mujoco_library() -> str | None:
    """The shared library of the installed ``mujoco`` package (the one of its version first)."""
    here = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(here, "libmujoco.so*")) +
                   glob.glob(os.path.join(here, "libmujoco*.dylib")) +
                   glob.glob(os.path.join(here, "mujoco.dll")))
    same = [path for path in found if mujoco.__version__ in os.path.basename(path)]
    return (same or found)[0] if found else None


@functools.cache
def _library() -> tuple[Callable[..., int], _Api] | None:
    """The compiled segment and MuJoCo's function pointers, or None where either is missing,
    cannot be loaded or does not match this binding (then the loop runs in Python)."""
    segment = load_compiled("rfp_sim.sim._kernel", "rfp_segment", (_Api, _Layout, _Arm))
    path = _mujoco_library()
    if segment is None or path is None:
        return None
    try:
        mj = ctypes.CDLL(path)
        pointers = [ctypes.cast(getattr(mj, name), ctypes.c_void_p).value for name in (
            "mj_step1", "mj_step2", "mj_getState", "mj_jacSite", "mj_mulM", "mju_mulMatTVec")]
    except (OSError, AttributeError):  # a library that does not load or export the names
        return None
    segment.restype = _c_int
    segment.argtypes = [ctypes.POINTER(_Api), ctypes.POINTER(_Layout), ctypes.POINTER(_Arm),
                        ctypes.c_void_p, ctypes.c_void_p, _c_int, _c_int, _c_int,
                        ctypes.c_void_p, ctypes.POINTER(_c_int)]
    spec = int(mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS
               | mujoco.mjtState.mjSTATE_QVEL)
    return segment, _Api(*pointers, spec)


def enabled() -> bool:
    """The kernel is built and not switched off (``RFP_SIM_KERNEL=0``)."""
    return compiled_allowed() and _library() is not None


class ArmArrays(NamedTuple):
    """One arm's arrays the kernel reads and writes (all persistent: addresses taken once)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    now: np.ndarray  # (W,)
    inp_now: np.ndarray  # (3n + 3,)
    out: np.ndarray  # (rows, W)
    inp: np.ndarray  # (rows, 3n + 3)
    act: np.ndarray  # (n,) int64
    gear: np.ndarray  # (n,)
    push_jac: np.ndarray  # (3n,)
    push_rows: np.ndarray  # (rows,) uint8
    gains: np.ndarray  # (3, n)
    error_sum: np.ndarray  # (n,)
    integrates: bool
    lo: np.ndarray  # (n,)
    hi: np.ndarray  # (n,)
    speed_bound: np.ndarray  # (n,)
    site: int
    last: int


class Kernel:
    """The compiled segment of a batch's arms (their arrays bound once)."""

    def __init__(self, arms: Sequence[ArmArrays], *, n: int, width: int,
                 columns: tuple[int, int, int, int, int], margins: bool, control_every: int,
                 check_every: int, pushed_last: np.ndarray) -> None:
        found = _library()
        assert found is not None  # callers check enabled()
        segment, self._api = found
        warn, counters = mujoco.mjtWarning, arms[0].data.warning.number  # a strided view
        if counters.dtype.itemsize != ctypes.sizeof(_c_int) or \
                counters.strides[0] % counters.dtype.itemsize:
            raise SimulationError("MuJoCo's warning counters are not int fields of structs")
        self._layout = _Layout(n, width, 3 * n + 3, *columns, int(margins), control_every,
                               check_every, int(warn.mjWARN_BADQPOS), int(warn.mjWARN_BADQVEL),
                               int(warn.mjWARN_BADQACC),
                               counters.strides[0] // counters.dtype.itemsize)
        self._keep = (arms, pushed_last)  # the arrays whose addresses the structs hold
        self._arms = (_Arm * len(arms))()
        for i, a in enumerate(arms):
            c = self._arms[i]
            c.model, c.data = a.model._address, a.data._address
            c.now, c.inp_now, c.out, c.inp = (_address(x) for x in (a.now, a.inp_now, a.out,
                                                                     a.inp))
            site_xpos = a.data.site_xpos[a.site]
            c.site_xpos, c.qfrc_bias = _address(site_xpos), _address(a.data.qfrc_bias)
            c.qfrc_applied, c.ctrl = _address(a.data.qfrc_applied), _address(a.data.ctrl)
            c.act, c.gear, c.push_jac = _address(a.act), _address(a.gear), _address(a.push_jac)
            c.push_rows, c.pushed_last = _address(a.push_rows), _address(pushed_last[i:])
            c.gains, c.error_sum, c.integrates = _address(a.gains), _address(a.error_sum), \
                int(a.integrates)
            c.lo, c.hi, c.speed_bound = _address(a.lo), _address(a.hi), _address(a.speed_bound)
            c.warnings = _address(a.data.warning.number)
            c.site, c.last = a.site, a.last
        self._stopped = _c_int(0)
        self._which = np.zeros(len(arms), dtype=np.intc)  # the arms of a segment
        self._rows = np.zeros(len(arms), dtype=np.intc)  # and their first rows
        self._which_address, self._rows_address = _address(self._which), _address(self._rows)
        self._call = functools.partial(segment, ctypes.byref(self._api),
                                       ctypes.byref(self._layout), self._arms)

    def rebase(self, arm: int, base: tuple[int, int, int]) -> None:
        """Take ``base``, MuJoCo's qpos, qvel and qacc instability counters at arm ``arm``'s
        reset (its :class:`~rfp_sim.sim.divergence.DivergenceMonitor`'s), as its base."""
        self._arms[arm].warn_base[:] = list(base)

    def segment(self, arms: list[int], rows: list[int], count: int, observe_first: bool,
                extra: np.ndarray | None) -> tuple[int, bool]:
        """``count`` steps of ``arms`` from ``rows``; ``extra`` (K, n) C-contiguous extra
        torques or None. Returns the steps done and whether a check flagged an arm after
        the last of them."""
        count_arms = len(arms)
        self._which[:count_arms] = arms
        self._rows[:count_arms] = rows
        done = self._call(self._which_address, self._rows_address, count_arms, count,
                          int(observe_first), None if extra is None else _address(extra),
                          ctypes.byref(self._stopped))
        if done < 0:
            raise SimulationError(f"the compiled segment refused its layout ({self._layout.n} "
                                  f"joints, {len(arms)} arms: at most 64 and 4096)")
        return done, bool(self._stopped.value)
