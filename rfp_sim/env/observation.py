"""The environment's observation: a ``Dict`` of float32 boxes with finite bounds.

==================  =======  ===============================================================
key                 shape    value
==================  =======  ===============================================================
``q``, ``q_ref``    (n,)     joint positions, measured and planned [rad]
``v``, ``v_ref``    (n,)     joint velocities, measured and planned [rad/s]
``phase``           (1,)     t / T, the share of the trajectory's duration elapsed
``ee_error_m``      (3,)     FK(q_ref) − p_EE, world axes [m]
``margin_exact_n``  (1,)     largest-ball radius of the exact admissible set A(q, τ_req) [N]
``margin_pinv_n``   (1,)     same for the paper's pinv zonotope [N]
``f_ext_n``         (3,)     force on the EE during the last physics step, world axes [N]
==================  =======  ===============================================================

τ_req = M(q) a_ref + h(q, v) of the current state (:mod:`rfp_sim.plan.margins`). Bounds: q within
its joint range widened by π, v within the divergence speed bound (the loop stops beyond it),
EE error within ±:data:`EE_ERROR_BOUND_M`, margins within ±:data:`MARGIN_BOUND_N` and forces
within ±:data:`FORCE_BOUND_N`; values are clipped into the bounds (only a diverging or
extreme state reaches them). The table's order is not the space's: ``gymnasium.spaces.Dict``
sorts the keys, and ``gymnasium.wrappers.FlattenObservation`` concatenates them in that sorted
order; :func:`rfp_sim.env.observation_slices.observation_slices` names each key's slice of the
flat vector.
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np

from rfp_sim.model.robot import Robot
from rfp_sim.polytope.compiled_margins import OneStateMargins
from rfp_sim.polytope.compiled_margins import compiled as compiled_margins
from rfp_sim.polytope.state_balls import StateBall, StateBalls
from rfp_sim.sim import ClosedLoop

EE_ERROR_BOUND_M = 10.0
MARGIN_BOUND_N = 1e5
FORCE_BOUND_N = 1e6
KEYS = ("q", "v", "q_ref", "v_ref", "phase", "ee_error_m", "margin_exact_n", "margin_pinv_n",
        "f_ext_n")


def _box(low: np.ndarray | float, high: np.ndarray | float, shape: tuple[int, ...]
         ) -> gymnasium.spaces.Box:
    return gymnasium.spaces.Box(np.broadcast_to(np.float32(low), shape).astype(np.float32),
                                np.broadcast_to(np.float32(high), shape).astype(np.float32),
                                shape=shape, dtype=np.float32)


def observation_space(robot: Robot, speed_bound_rad_s: np.ndarray) -> gymnasium.spaces.Dict:
    """The space of :class:`Observer` for ``robot`` (n joints)."""
    lim, n = robot.limits, robot.nq
    q_lo = np.where(np.isfinite(lim.q_min), lim.q_min - np.pi, -4 * np.pi)
    q_hi = np.where(np.isfinite(lim.q_max), lim.q_max + np.pi, 4 * np.pi)
    v = np.asarray(speed_bound_rad_s, dtype=float)
    boxes = {"q": _box(q_lo, q_hi, (n,)), "v": _box(-v, v, (n,)),
             "q_ref": _box(q_lo, q_hi, (n,)), "v_ref": _box(-v, v, (n,)),
             "phase": _box(0.0, 1.0, (1,)),
             "ee_error_m": _box(-EE_ERROR_BOUND_M, EE_ERROR_BOUND_M, (3,)),
             "margin_exact_n": _box(-MARGIN_BOUND_N, MARGIN_BOUND_N, (1,)),
             "margin_pinv_n": _box(-MARGIN_BOUND_N, MARGIN_BOUND_N, (1,)),
             "f_ext_n": _box(-FORCE_BOUND_N, FORCE_BOUND_N, (3,))}
    return gymnasium.spaces.Dict({k: boxes[k] for k in KEYS})


class CurrentMargins:
    """Exact and pinv margins [N] of one state of a loop and whether a force is in its exact
    admissible set: :func:`rfp_sim.plan.margins.state_margins` of that row (the same closed forms:
    compiled where built, :class:`~rfp_sim.polytope.compiled_margins.OneStateMargins`, else and
    off its generic path :class:`~rfp_sim.polytope.state_balls.StateBalls`), from the Jacobian
    and τ_req the loop stored."""

    def __init__(self, robot: Robot) -> None:
        lim = robot.limits
        self._balls = StateBalls(lim.tau_min, lim.tau_max, robot.task_dim)
        self._n = robot.nq
        axes = list(robot.task_axes)
        self._axes = None if axes == [0, 1, 2] else axes
        #: the compiled closed forms for a 3-D task space (None: StateBalls alone)
        self._compiled = OneStateMargins(lim.tau_min, lim.tau_max) \
            if self._axes is None and compiled_margins() else None

    def __call__(self, loop: ClosedLoop, row: int, f_world: np.ndarray) -> StateBall:
        """The state at ``row`` of the loop's buffers under ``f_world`` (3,) [N]."""
        run, axes = loop.current(), self._axes
        jac = run.jac[row, :, :self._n]  # (3, n)
        tau = run.m_a[row] + run.bias[row] if run.with_margins else \
            run.tau_required(slice(row, row + 1))[0]  # (n,) [N·m] τ_req (NaN without margins)
        if axes is None:
            found = None if self._compiled is None else self._compiled(jac, tau, f_world)
            return self._balls(jac, tau, f_world) if found is None else StateBall(*found)
        return self._balls(jac[axes], tau, f_world[axes])


class Observer:
    """The flat layout of one space's observations (the table's order), its bounds, and how
    a flat vector becomes an observation: every value clipped at once, then split by key
    (:mod:`rfp_sim.env.step_summary` builds the vector)."""

    def __init__(self, space: gymnasium.spaces.Dict) -> None:
        self.space = space
        boxes = [space[k] for k in KEYS]
        assert all(isinstance(b, gymnasium.spaces.Box) for b in boxes)
        low = [np.ravel(b.low) for b in boxes]  # type: ignore[attr-defined]
        high = [np.ravel(b.high) for b in boxes]  # type: ignore[attr-defined]
        ends = np.cumsum([x.size for x in low])
        self._slices = [slice(int(e - x.size), int(e)) for e, x in zip(ends, low, strict=True)]
        #: each key's slice of the flat observation
        self.slices = dict(zip(KEYS, self._slices, strict=True))
        self.low = np.concatenate(low).astype(float)  # (D,) bounds of the flat observation
        self.high = np.concatenate(high).astype(float)  # (D,)
        self._ones = np.ones(int(ends[-1]))

    def split(self, values: np.ndarray) -> dict[str, np.ndarray]:
        """The observation (a dict of views) of a clipped flat vector ``values`` (D,)."""
        return {key: values[s] for key, s in zip(KEYS, self._slices, strict=True)}

    def clipped(self, flat: np.ndarray) -> np.ndarray:
        """Flat observations (D,) or (G, D) as the space holds them: NaN → 0, clipped into
        the bounds in float64, then rounded to float32."""
        total = flat.dot(self._ones)  # NaN if a NaN (or inf − inf) is somewhere
        if math.isnan(total) if flat.ndim == 1 else np.isnan(total).any():
            flat = np.where(np.isnan(flat), 0.0, flat)
        values = np.empty(flat.shape, dtype=np.float32)
        np.minimum(np.maximum(flat, self.low), self.high, out=values)
        return values
