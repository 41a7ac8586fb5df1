r"""Node times of a plan on exact multiples of the interval, and step times on the nodes.

A transcription with N intervals over [0, T] has nodes :math:`t_k = kT/N`. Computed as
``k * (T / N)`` or with ``np.linspace`` they carry rounding (0.30000000000000004 for k = 3,
T = 1, N = 10), so a simulation time 300 · 1 ms = 0.3 falls *before* the stored node and the
reference at that node would take the previous interval's acceleration. Here

- :func:`uniform_node_times` gives :math:`t_k = (k\,T)/N`, one correctly rounded division per
  node, so every node is the float nearest its exact value;
- :func:`snap_uniform` puts the nodes of a grid that is uniform to within :data:`SNAP_RTOL` of
  its interval back on those values (for files written before, and for a plan cut at a node:
  a grid starting at :math:`t_0 = i_0 h` continues the multiples of h);
- :func:`snap_to_nodes` puts times that are a node up to rounding on the node: the
  simulation's step times t_0 + k·Δt, which can fall an ulp short of a node (0.3 + 0.6 <
  0.9), so that at a node the reference is the interval starting there. (An explicit time an
  ulp before a node, as a caller asking for the limit from the left may pass, is left alone
  by :meth:`~rfp_sim.plan.trajectory.Trajectory.sample`.)

The tolerance is far above rounding (1e-16 relative) and far below any step a simulation takes
(a 1 ms step is 1e-2 of a 0.1 s interval), so it decides only times that are a node up to
rounding.
"""

from __future__ import annotations

import numpy as np

#: Relative tolerance (of the interval) within which a time is a node.
SNAP_RTOL = 1e-9


def uniform_node_times(duration_s: float, intervals: int, start_s: float = 0.0) -> np.ndarray:
    """(N + 1,) node times [s]: t_k = start + (k · T) / N."""
    k = np.arange(intervals + 1, dtype=float)
    return start_s + (k * duration_s) / intervals


def snap_uniform(t: np.ndarray) -> np.ndarray:
    """``t`` (M,) [s] on exact multiples of its interval if it is uniform to rounding, else
    unchanged.

    With h = (t_M − t_1)/(M − 1): when t_1 is within :data:`SNAP_RTOL`·h of i_0·h for an
    integer i_0 (0 for a plan starting at 0), t_k = ((i_0 + k) t_M)/(i_0 + M − 1), the grid of
    the whole plan the piece was cut from; otherwise t_k = t_1 + (k (t_M − t_1))/(M − 1).
    """
    t = np.asarray(t, dtype=float)
    m = t.shape[0]
    if t.ndim != 1 or m < 3:
        return t
    span = float(t[-1] - t[0])
    h = span / (m - 1)
    if not h > 0 or np.max(np.abs(np.diff(t) - h)) > SNAP_RTOL * h:
        return t
    k = np.arange(m, dtype=float)
    start = float(t[0]) / h
    i0 = round(start)
    if i0 >= 0 and abs(start - i0) <= SNAP_RTOL and t[-1] != 0.0:
        exact = ((i0 + k) * float(t[-1])) / (i0 + m - 1)
    else:
        exact = float(t[0]) + (k * span) / (m - 1)
    exact[-1] = t[-1]
    return exact


def snap_to_nodes(ts: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """``ts`` (K,) [s] with each time within :data:`SNAP_RTOL` of the shorter interval next to
    a node of ``nodes`` (M,) replaced by that node; other times unchanged."""
    ts = np.asarray(ts, dtype=float)
    m = nodes.shape[0]
    if m < 2:
        return ts.copy()
    h = np.diff(nodes)  # (M − 1,)
    tol = SNAP_RTOL * np.minimum(np.concatenate([h[:1], h]), np.concatenate([h, h[-1:]]))  # (M,)
    above = np.clip(np.searchsorted(nodes, ts), 0, m - 1)  # (K,) first node ≥ t
    out = ts.copy()
    for cand in (above, np.maximum(above - 1, 0)):
        hit = np.abs(ts - nodes[cand]) <= tol[cand]
        out[hit] = nodes[cand][hit]
    return out
