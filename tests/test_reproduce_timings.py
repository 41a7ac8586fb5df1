"""The report's §7.4 section on a small configuration: its polytopes are the ones an independent
vertex enumeration and scipy's ConvexHull give on the same Jacobians, and the objectives it
times evaluate to the plan's values. No timing is asserted."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from rfp_sim.plan.margins import node_torques
from rfp_sim.reproduce import plans
from rfp_sim.reproduce.operation_share import OPERATIONS_OF, _node_calls
from rfp_sim.reproduce.polytope_timing import CONE, OPERATIONS
from rfp_sim.reproduce.section import Context
from rfp_sim.reproduce.timings import section

SMALL = replace(plans.QUICK, intervals=3, objectives=("gA", "gF"), payloads_kg=(0.0,),
                objective_repeats=2, operation_repeats=1)


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    root = tmp_path_factory.mktemp("timings")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_CACHE_HOME", str(root / "cache"))
        mp.setattr(plans, "QUICK", SMALL)
        yield section(Context(out_dir=root, quick=True, robot="kuka_lwr4")), root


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
    _, ours = SMALL.pipelines()
    for objective in SMALL.objectives:
        traj = plans.plan_of(lwr, objective, ours, 3)  # from the cache
        tau = node_torques(traj, lwr)
        for k in (0, len(traj.q) - 1):
            expected = _independent(lwr.ee_jacobian(traj.q[k]), tau[k], lim.tau_min,
                                    lim.tau_max)
            for method, (vertices, volume, cone_volume) in expected.items():
                got = nodes[(f"ours {objective} 0 kg k={k}", method)]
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
    cols = list(operations.columns)
    for pipeline in ("paper", "ours"):
        rows = [dict(zip(cols, r, strict=True)) for r in operations.rows if r[0] == pipeline]
        assert [r["operation"] for r in rows] == list(OPERATIONS)
        nodes = len(SMALL.objectives) * (SMALL.intervals + 1)
        for row in rows:
            assert row["samples"] + row["errors"] == nodes * SMALL.operation_repeats
    values = {(o["pipeline"], o["objective"]): o for o in res.data["objectives"]}
    paper, ours = SMALL.pipelines()
    for pipeline in (paper, ours):
        traj = plans.plan_of(lwr, "gA", pipeline, 3)
        assert values[pipeline.name, "gA"]["value"] == pytest.approx(
            float(np.sum(traj.tau ** 2)), rel=1e-9)
        # g_F by its CasADi form (what the solver calls) and by the V-rep pipeline; for pinv
        # the V-rep is qhull's hull of the 2ⁿ mapped box corners, which agrees with the
        # planner's generator form to ~2e-5 (1e-6 for the exact set's few vertices)
        gf = values[pipeline.name, "gF"]
        rel = 1e-4 if pipeline.polytope == "pinv" else 1e-6
        assert gf["value"] == pytest.approx(gf["pipeline_value"], rel=rel)
        assert gf["value"] == pytest.approx(plans.plan_of(lwr, "gF", pipeline, 3)
                                            .meta.objective_value, rel=1e-6)


def _origin_radius(A: np.ndarray, b: np.ndarray) -> float:
    """Radius [N] of the largest ball about the origin in A f <= b: min_i b_i / ||A_i||."""
    return float(np.min(b / np.linalg.norm(A, axis=1)))


def test_the_operations_of_an_objective_compute_its_route(lwr):
    """Run in a row, the Table 4 operations :data:`OPERATIONS_OF` names for g_D–g_F give the
    value the paper's route evaluates at a node, and that value is the one an independent hull
    gives (the ball is the margin's, about the origin): the §7.4 share times the route's own
    work, and no more (the pinv LP ball builds its polytope itself; g_F's route takes the volume
    of the stacked P' ∩ C once, so the intersection's separate vertex enumeration is not part
    of it)."""
    from rfp_sim.planners.objectives.paper_baseline import pipeline_radius, pipeline_volume
    from rfp_sim.polytope import (
        HPolytope,
        cone_intersection,
        largest_ball_lp,
        residual_force_polytope,
    )

    q = np.array([0.3, 0.8, -0.2, -1.2, 0.4, 0.9, 0.1])
    J = lwr.ee_jacobians(q[None])[0]
    lo, hi = lwr.limits.tau_min, lwr.limits.tau_max
    tau = 0.3 * hi
    assert OPERATIONS_OF == {"gD": ("largest inscribed ball, LP",),
                             "gE": ("largest inscribed ball, LP",),
                             "gF": ("residual force polytope", "volume of P' ∩ C")}
    corners = np.array(list(itertools.product(*zip(lo, hi, strict=True))))  # (2ⁿ, n)
    # 1e-7 relative: LP optima and qhull facets of the same sets, at the solvers' tolerances
    for torque in (np.zeros(7), tau):  # g_D (no torque), g_E
        hull = ConvexHull((torque - corners) @ np.linalg.pinv(J))
        radius = _origin_radius(hull.equations[:, :3], -hull.equations[:, 3])
        given = None if not torque.any() else torque
        assert largest_ball_lp(J, given, lo, hi, "pinv").radius_n == pytest.approx(radius,
                                                                                   rel=1e-7)
        assert pipeline_radius(J, given, lo, hi, "pinv") == pytest.approx(radius, rel=1e-7)
    hull = ConvexHull((tau - corners) @ np.linalg.pinv(J))
    cone_A, cone_b = CONE.halfspaces()
    A = np.vstack([hull.equations[:, :3], cone_A])
    b = np.concatenate([-hull.equations[:, 3], cone_b])
    volume = ConvexHull(_brute_vertices(A, b)).volume
    both = cone_intersection(residual_force_polytope(J, tau, lo, hi, "pinv"), CONE)
    assert HPolytope(both.A, both.b).volume() == pytest.approx(volume, rel=1e-7)
    assert pipeline_volume(J, tau, lo, hi, "pinv", CONE) == pytest.approx(volume, rel=1e-7)


def test_the_share_times_the_routes_operations_on_the_routes_inputs(lwr, monkeypatch):
    """The calls the §7.4 share times at each node of a motion give the values the paper's
    route of g_E and g_F sums there (radius; volume with the node's own cone), so the share
    compares the route with its own work: 1e-9 relative (the same computations, qhull and
    HiGHS)."""
    from helpers.trajectories import min_jerk

    from rfp_sim.plan.margins import node_torques
    from rfp_sim.planners.api import planning_problem
    from rfp_sim.planners.objectives.paper_baseline import pipeline_radius, pipeline_volume
    from rfp_sim.polytope import Ball

    for objective in ("gE", "gF"):
        _, problem = planning_problem(lwr, objective, intervals=3, polytope="pinv")
        traj = min_jerk(lwr)
        nodes = _node_calls(problem, lwr, traj)
        tau = node_torques(traj, lwr)
        jac = lwr.ee_jacobians(traj.q)
        lo, hi = lwr.limits.tau_min, lwr.limits.tau_max
        cones = problem.cone.cones(len(traj.q))
        for k, calls in enumerate(nodes):
            if objective == "gE":
                (ball,) = (c() for c in calls)
                assert isinstance(ball, Ball)
                assert ball.radius_n == pytest.approx(
                    pipeline_radius(jac[k], tau[k], lo, hi, "pinv"), rel=1e-9)
            else:
                _, volume = (c() for c in calls)
                assert volume == pytest.approx(
                    pipeline_volume(jac[k], tau[k], lo, hi, "pinv", cones[k]), rel=1e-9)
