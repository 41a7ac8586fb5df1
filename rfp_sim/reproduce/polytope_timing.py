"""Table 4 of the paper: the computational-geometry operations, timed one node at a time.

Each operation runs on the robot's own end-effector Jacobians J(q_k) (3, n) and node torques
τ̄_k along the report's plans, for both polytope methods (``exact``: the admissible set, 2n
halfspaces; ``pinv``: the paper's zonotope J^{+T}(τ − T)). A sample is one call on one node;
median and range are over nodes × repeats (the paper's spread is over its trajectories'
points):

* force polytope P(q) and residual force polytope P'(q, τ̄): the H-representation;
* largest inscribed ball: the closed form of :func:`rfp_sim.polytope.largest_ball`, and the
  LP of :func:`~rfp_sim.polytope.largest_ball_lp` (for ``pinv`` the paper's pipeline: 2ⁿ
  mapped box vertices, qhull hull, HiGHS LP);
* intersection with a cone: P' ∩ C stacked and its vertices by qhull (C: g_F's default cone,
  a push from the front, 30° half-angle, 8 planes);
* volume of P' ∩ C by qhull.

Each timed call builds its polytope value afresh, so no cached vertex set is reused. The
operations' results per node (vertex count and volume of P', volume of P' ∩ C) go with the
timings so that they can be checked against an independent hull.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope import (
    METHODS,
    Cone,
    HPolytope,
    cone_intersection,
    force_polytope,
    largest_ball,
    largest_ball_lp,
    residual_force_polytope,
)

#: The operations, in the order of the paper's Table 4 (ball by both routes).
OPERATIONS = ("force polytope", "residual force polytope", "largest inscribed ball",
              "largest inscribed ball, LP", "intersection with a cone", "volume of P' ∩ C")
CONE = Cone.from_angle(0.0, 30.0, 8)  # g_F's default: a push from the front


class NodeCase(NamedTuple):
    """One node of one plan: where the operations run."""

    label: str  # e.g. "gA 0 kg k=3"
    J: np.ndarray  # (3, n) EE linear Jacobian, world axes [m]
    tau: np.ndarray  # (n,) node torque [N m]


class OperationTiming(NamedTuple):
    """Median and range over nodes × repeats [µs], wall and CPU (``time.process_time``)."""

    operation: str
    method: str
    median_us: float
    min_us: float
    max_us: float
    cpu_median_us: float
    samples: int
    errors: int  # calls that raised a PolytopeError (flat / unbounded / qhull), not timed


def _calls(method: str, lo: np.ndarray, hi: np.ndarray) -> dict[str, Callable[[Any], object]]:
    """Operation → a call on a prepared node (NodeCase, or (A, b) of P' ∩ C for volume)."""
    return {
        "force polytope": lambda c: force_polytope(c.J, lo, hi, method),
        "residual force polytope": lambda c: residual_force_polytope(c.J, c.tau, lo, hi,
                                                                     method),
        "largest inscribed ball": lambda c: largest_ball(c.J, c.tau, lo, hi, method),
        "largest inscribed ball, LP": lambda c: largest_ball_lp(c.J, c.tau, lo, hi, method),
        "intersection with a cone": lambda p: cone_intersection(HPolytope(p.A, p.b),
                                                                CONE).vertices(),
        "volume of P' ∩ C": lambda ab: HPolytope(*ab).volume(),
    }


def _inputs(case: NodeCase, method: str, lo: np.ndarray, hi: np.ndarray) -> dict[str, Any]:
    residual = residual_force_polytope(case.J, case.tau, lo, hi, method)
    both = cone_intersection(residual, CONE)
    return {name: residual if name == "intersection with a cone" else
            (both.A, both.b) if name == "volume of P' ∩ C" else case for name in OPERATIONS}


def time_operations(cases: Sequence[NodeCase], lo: np.ndarray, hi: np.ndarray,
                    repeats: int, methods: Sequence[str] = METHODS) -> list[OperationTiming]:
    """Every operation × method on every node, ``repeats`` calls each [µs]."""
    out = []
    for method in methods:
        calls = _calls(method, lo, hi)
        prepared = [_inputs(c, method, lo, hi) for c in cases]
        for name in OPERATIONS:
            samples, cpu, errors = [], [], 0
            for inputs in prepared:
                for _ in range(repeats):
                    start, start_cpu = time.perf_counter(), time.process_time()
                    try:
                        calls[name](inputs[name])
                    except PolytopeError:
                        errors += 1
                        continue
                    cpu.append((time.process_time() - start_cpu) * 1e6)
                    samples.append((time.perf_counter() - start) * 1e6)
            nan = float("nan")
            out.append(OperationTiming(
                name, method, float(np.median(samples)) if samples else nan,
                float(min(samples)) if samples else nan, float(max(samples)) if samples else nan,
                float(np.median(cpu)) if cpu else nan, len(samples), errors))
    return out


def node_results(cases: Sequence[NodeCase], lo: np.ndarray, hi: np.ndarray) -> list[dict]:
    """Per node and method: vertex count and volume [N³] of P', volume of P' ∩ C (None where
    the set is flat or unbounded)."""
    rows = []
    for case in cases:
        for method in METHODS:
            residual = residual_force_polytope(case.J, case.tau, lo, hi, method)
            try:
                vertices: int | None = len(residual.vertices())
                volume: float | None = residual.volume()
            except PolytopeError:
                vertices, volume = None, None
            rows.append({"node": case.label, "method": method, "vertices": vertices,
                         "volume_n3": volume,
                         "cone_volume_n3": cone_intersection(residual, CONE).volume()})
    return rows
