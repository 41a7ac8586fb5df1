"""Node times are exact multiples of the interval, and at a node the reference is that of the
interval starting there (from the left: the one ending there).

Every node of a trapezoidal and of an explicit-Euler plan is sampled at the times a node can
arrive as — the exact float, ``np.linspace``'s (0.30000000000000004), the simulation's k·dt,
and (through :func:`snap_to_nodes`, as the simulation does) one ulp on either side — and
compared with the acceleration written out from the interval index k the node starts
(trapezoidal a_k = (v_{k+1} − v_k)/h; Hermite's second derivative at s = 0 of interval k, or at
s = 1 of interval k − 1 from the left).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from helpers.trajectories import min_jerk

from rfp_sim.controllers import ComputedTorque, design_gains
from rfp_sim.plan.node_times import snap_to_nodes, snap_uniform, uniform_node_times
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim import ClosedLoop, SimConfig

N, T = 10, 1.0
H = T / N


def _trapezoidal(lwr) -> Trajectory:
    """A different constant acceleration on every interval (seeded), from rest."""
    rng = np.random.default_rng(7)
    a = rng.uniform(-1.0, 1.0, (N, lwr.nq))  # (N, n) [rad/s²]
    q, v = [np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.6, 0.0])], [np.zeros(lwr.nq)]
    for k in range(N):
        v.append(v[k] + H * a[k])
        q.append(q[k] + 0.5 * H * (v[k] + v[k + 1]))
    meta = {"robot": lwr.name, "joint_names": list(lwr.joint_names),
            "integrator": "trapezoidal"}
    return Trajectory(np.linspace(0.0, T, N + 1), np.array(q), np.array(v), np.zeros((N, 7)),
                      meta)


def _right_accel(traj: Trajectory, k: int) -> np.ndarray:
    """Acceleration at the start of interval k, written out from the nodes."""
    q0, q1, v0, v1 = traj.q[k], traj.q[k + 1], traj.v[k], traj.v[k + 1]
    if traj.integrator == "trapezoidal":
        return (v1 - v0) / H
    return (-6 * q0 - 4 * H * v0 + 6 * q1 - 2 * H * v1) / H**2


def _left_accel(traj: Trajectory, k: int) -> np.ndarray:
    """Acceleration at the end of interval k − 1."""
    q0, q1, v0, v1 = traj.q[k - 1], traj.q[k], traj.v[k - 1], traj.v[k]
    if traj.integrator == "trapezoidal":
        return (v1 - v0) / H
    return (6 * q0 + 2 * H * v0 - 6 * q1 + 4 * H * v1) / H**2


def _arrivals(k: int) -> list[float]:
    """The floats a time 'at node k' arrives as; the last two only through snap_to_nodes."""
    exact = float(Fraction(k, N))  # correctly rounded k/10
    return [exact, float(np.linspace(0.0, T, N + 1)[k]), float(1e-3 * np.arange(1001)[100 * k]),
            k * H, float(np.nextafter(exact, -1.0)), float(np.nextafter(exact, 2.0))]


def test_uniform_node_times_are_the_floats_nearest_k_over_n():
    expected = np.array([float(Fraction(k, N)) for k in range(N + 1)])
    np.testing.assert_array_equal(uniform_node_times(T, N), expected)
    assert np.linspace(0.0, T, N + 1)[3] != expected[3]  # what the planner wrote before


def test_a_grid_uniform_to_rounding_is_snapped_and_a_cut_keeps_the_multiples():
    exact = np.array([float(Fraction(k, N)) for k in range(N + 1)])
    np.testing.assert_array_equal(snap_uniform(np.linspace(0.0, T, N + 1)), exact)
    np.testing.assert_array_equal(snap_uniform(np.linspace(0.0, T, N + 1)[3:]), exact[3:])
    uneven = np.array([0.0, 0.1, 0.3, 0.35])
    np.testing.assert_array_equal(snap_uniform(uneven), uneven)


def test_an_old_file_with_linspace_times_loads_on_exact_nodes(lwr, tmp_path):
    traj = min_jerk(lwr)
    path = tmp_path / "old.npz"
    traj.save(path)
    with np.load(path) as f:
        members = {name: f[name] for name in f.files}
    members["t"] = np.linspace(0.0, T, N + 1)  # as files were written before
    np.savez(path, **members)
    loaded = Trajectory.load(path)
    np.testing.assert_array_equal(loaded.t, [float(Fraction(k, N)) for k in range(N + 1)])


@pytest.mark.parametrize("integrator", ["trapezoidal", "euler"])
def test_every_node_from_both_sides(lwr, integrator):
    traj = _trapezoidal(lwr) if integrator == "trapezoidal" else min_jerk(lwr)
    assert traj.integrator == integrator
    for k in range(N):
        arrivals = _arrivals(k)
        snapped = snap_to_nodes(np.array(arrivals), traj.t)
        np.testing.assert_array_equal(snapped, traj.t[k])
        for t in [*arrivals[:4], *snapped]:
            ref = traj.sample(t)
            # a few ulp of the q, v values (sums in another order); the intervals differ by O(1)
            np.testing.assert_allclose(ref.a, _right_accel(traj, k), rtol=1e-9, atol=1e-9,
                                       err_msg=f"node {k} at t = {t!r}, right")
            np.testing.assert_allclose(ref.q, traj.q[k], rtol=0, atol=1e-12)
            np.testing.assert_allclose(ref.v, traj.v[k], rtol=0, atol=1e-12)
        left = traj.sample(traj.t[k], side="left")  # linspace's 0.30000000000000004 is after
        expected = _left_accel(traj, k) if k else np.zeros(lwr.nq)  # rest before t_1
        np.testing.assert_allclose(left.a, expected, rtol=1e-9, atol=1e-9,
                                   err_msg=f"node {k}, left")
    assert not np.allclose(_right_accel(traj, 3), _left_accel(traj, 3))  # the test can tell


def test_snap_to_nodes_moves_only_times_that_are_a_node_up_to_rounding():
    nodes = uniform_node_times(T, N)
    inside = np.array([0.05, 0.2999, 0.3001, 0.3 - 1e-6])  # not a node: unchanged
    np.testing.assert_array_equal(snap_to_nodes(inside, nodes), inside)
    np.testing.assert_array_equal(snap_to_nodes(np.array([0.3 + 0.6]), nodes), [0.9])


def test_a_window_cut_at_a_node_samples_the_right_interval(lwr):
    """A run from node 3 (as the onset bisection cuts a plan) reaches node 9 at 0.3 + 600 ms,
    which is an ulp below 0.9 in floating point."""
    whole = _trapezoidal(lwr)
    part = Trajectory(whole.t[3:], whole.q[3:], whole.v[3:], whole.tau[3:], whole.meta)
    assert part.t[6] > 0.3 + 1e-3 * 600
    loop = ClosedLoop(lwr, part, ComputedTorque(lwr, design_gains(50.0, 1.0, lwr.nq)),
                      SimConfig())
    loop.reset()
    for k in range(3, N):
        np.testing.assert_allclose(loop.current().a_ref[100 * (k - 3)], _right_accel(whole, k),
                                   rtol=1e-9, atol=1e-9, err_msg=f"node {k}")


@pytest.mark.parametrize("integrator", ["trapezoidal", "euler"])
def test_the_simulation_uses_the_interval_starting_at_each_node(lwr, integrator):
    traj = _trapezoidal(lwr) if integrator == "trapezoidal" else min_jerk(lwr)
    loop = ClosedLoop(lwr, traj, ComputedTorque(lwr, design_gains(50.0, 1.0, lwr.nq)),
                      SimConfig())
    loop.reset()  # the reference of every step is evaluated here
    a_ref = loop.current().a_ref  # (K + 1, n)
    for k in range(N):
        np.testing.assert_allclose(a_ref[100 * k], _right_accel(traj, k), rtol=1e-9, atol=1e-9,
                                   err_msg=f"step {100 * k} (node {k})")
