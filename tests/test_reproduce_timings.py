"""The report's §7.4 section on a small configuration: its polytopes are the ones an independent
vertex enumeration and scipy's ConvexHull give on the same Jacobians, and the objectives it
times evaluate to the plan's values. No timing is asserted."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from rfp_sim.plan.margins import node_torques
from rfp_sim.reproduce.polytope_timing import CONE, OPERATIONS
from rfp_sim.reproduce.section import Context
from rfp_sim.reproduce.solver_runs import SolverSettings, section_plan
from rfp_sim.reproduce.timings import TimingSettings, section

PLANS = SolverSettings(intervals=3, payloads_kg=(0.0,), objectives=("gA", "gF"),
                       solvers=("ipopt",), max_iter=300, paper_objectives=(),
                       paper_solvers=(), paper_max_iter=1)
SMALL = TimingSettings(PLANS, objective_repeats=2, operation_repeats=1)


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    root = tmp_path_factory.mktemp("timings")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_CACHE_HOME", str(root / "cache"))
        yield section(Context(out_dir=root, quick=True, robot="kuka_lwr4"), settings=SMALL), root


def _brute_vertices(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Every feasible intersection of three planes of A f <= b (no qhull)."""
    points = []
    for rows in itertools.combinations(range(len(b)), 3):
        sub = A[list(rows)]
        if abs(np.linalg.det(sub)) < 1e-12:
            continue
        f = np.linalg.solve(sub, b[list(rows)])
        if np.all(A @ f <= b + 1e-6 * (1.0 + np.abs(b))):
            points.append(f)
    return np.unique(np.round(np.array(points), 6), axis=0)


def _independent(J, tau, lo, hi):
    """(vertices, volume) of P' and volume of P' ∩ C, per method, by scipy ConvexHull."""
    A = np.vstack([J.T, -J.T])
    b = np.concatenate([tau - lo, hi - tau])
    exact = ConvexHull(_brute_vertices(A, b))
    cone_A, cone_b = CONE.halfspaces()
    exact_cone = ConvexHull(_brute_vertices(np.vstack([A, cone_A]), np.concatenate([b, cone_b])))
    corners = np.array(list(itertools.product(*zip(lo, hi, strict=True))))  # (2ⁿ, n)
    pinv = ConvexHull((tau - corners) @ np.linalg.pinv(J))  # J^{+T}(τ − t) as rows
    return {"exact": (len(exact.vertices), exact.volume, exact_cone.volume),
            "pinv": (len(pinv.vertices), pinv.volume, None)}


def test_polytopes_agree_with_an_independent_hull(result, lwr, monkeypatch):
    res, root = result
    monkeypatch.setenv("XDG_CACHE_HOME", str(root / "cache"))
    lim = lwr.limits
    nodes = {(n["node"], n["method"]): n for n in res.data["nodes"]}
    checked = 0
    for objective in PLANS.objectives:
        traj = section_plan(lwr, objective, "ipopt", "exact", PLANS)  # from the cache
        tau = node_torques(traj, lwr)
        for k in (0, len(traj.q) - 1):
            expected = _independent(lwr.ee_jacobian(traj.q[k]), tau[k], lim.tau_min,
                                    lim.tau_max)
            for method, (vertices, volume, cone_volume) in expected.items():
                got = nodes[(f"{objective} 0 kg k={k}", method)]
                assert got["vertices"] == vertices
                assert got["volume_n3"] == pytest.approx(volume, rel=1e-6)
                if cone_volume is not None:
                    assert got["cone_volume_n3"] == pytest.approx(cone_volume, rel=1e-6)
                checked += 1
    assert checked == 2 * 2 * 2


def test_tables_count_every_sample_and_the_timed_objectives_are_the_plans(result, lwr,
                                                                         monkeypatch):
    res, root = result
    monkeypatch.setenv("XDG_CACHE_HOME", str(root / "cache"))
    operations = next(t for t in res.tables if t.key == "table4_polytope_operations")
    nodes = len(res.data["nodes"]) // 2
    assert [r[0] for r in operations.rows[:len(OPERATIONS)]] == list(OPERATIONS)
    for row in operations.rows:
        assert row[4] + row[5] == nodes * SMALL.operation_repeats  # samples + errors
    values = {o["objective"]: o for o in res.data["objectives"]}
    traj = section_plan(lwr, "gA", "ipopt", "exact", PLANS)
    assert values["gA"]["value"] == pytest.approx(float(np.sum(traj.tau ** 2)), rel=1e-9)
    # g_F by its qhull callbacks (what the solver calls) and by the V-rep pipeline
    assert values["gF"]["value"] == pytest.approx(values["gF"]["pipeline_value"], rel=1e-6)
    gf = section_plan(lwr, "gF", "ipopt", "exact", PLANS)
    assert values["gF"]["value"] == pytest.approx(gf.meta.objective_value, rel=1e-6)
