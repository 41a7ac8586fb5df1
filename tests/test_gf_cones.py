"""g_F for any 3-D force direction and a time-varying cone C(t_k): converges, and counts the
volume of the cone it was given (checked with ``cone_volume``, independent of the planner)."""

from __future__ import annotations

import numpy as np
import pytest

from rfp_sim.planners import plan
from rfp_sim.planners.cone_spec import ConeError, ConeSpec, swept_vectors
from rfp_sim.planners.objectives.ball_rows import active_columns
from rfp_sim.cli import main
from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import node_torques
from rfp_sim.polytope import Cone, cone_volume


def _volumes(robot: Robot, traj, vectors: np.ndarray) -> np.ndarray:
    """vol(P'(q_k, τ̄_k) ∩ C(t_k)) per node [N³] around the given force vectors (M, 3)."""
    cols = list(active_columns(robot))
    lim = robot.limits
    tau = node_torques(traj, robot)[:, cols]
    return np.array([cone_volume(robot.ee_jacobian(q)[:, cols], t, lim.tau_min[cols],
                                 lim.tau_max[cols], Cone.from_vector(v, 30.0),
                                 traj.meta.polytope)
                     for q, t, v in zip(traj.q, tau, vectors, strict=True)])


@pytest.mark.parametrize(("payload", "kwargs"), [
    (0.0, {"cone_direction_deg": 90.0, "integrator": "euler"}),
    (2.0, {"cone_vectors": [0.0, 0.0, -1.0], "polytope": "pinv"}),
])
def test_gf_converges_for_any_direction(payload, kwargs):
    robot = Robot.load("kuka_lwr4", payload=payload)
    traj = plan(robot, "gF", intervals=4, one_sided=False, **kwargs)
    assert traj.meta.success, traj.meta.status
    axes = ConeSpec(**{k: v for k, v in (("direction_deg", kwargs.get("cone_direction_deg", 0.0)),
                                          ("vectors", kwargs.get("cone_vectors", ())))}
                    ).axes(traj.num_nodes)
    reference = float(np.sum(_volumes(robot, traj, axes)))
    if traj.meta.polytope == "exact":
        assert traj.meta.objective_value == pytest.approx(reference, rel=1e-6)
    else:  # the planner's pinv rows smooth |D| from below: a slightly smaller, safe volume
        assert reference * (1 - 5e-3) <= traj.meta.objective_value <= reference * (1 + 1e-9)


def test_time_varying_cone_is_the_one_planned():
    """A cone turning from a push from the front to a downward load over the motion."""
    robot = Robot.load("kuka_lwr4")
    vectors = np.asarray(swept_vectors([-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], 5))
    assert np.allclose(np.linalg.norm(vectors, axis=1), 1.0) and vectors[2, 0] < 0 > vectors[2, 2]
    traj = plan(robot, "gF", intervals=4, cone_vectors=vectors, one_sided=False)
    assert traj.meta.success and len(traj.meta.cone.vectors) == 5
    planned = _volumes(robot, traj, vectors)
    assert traj.meta.objective_value == pytest.approx(float(planned.sum()), rel=1e-6)
    fixed = _volumes(robot, traj, np.tile(vectors[0], (5, 1)))  # the same plan, another cone
    assert not np.allclose(planned[1:], fixed[1:], rtol=1e-3)


def test_bad_cones_are_refused(tmp_path, capsys):
    with pytest.raises(ConeError, match="one vector per node"):
        plan(Robot.load("kuka_lwr4"), "gF", intervals=4, cone_vectors=np.ones((3, 3)))
    with pytest.raises(ConeError, match="opposite"):
        swept_vectors([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 5)
    rows = tmp_path / "dirs.txt"
    rows.write_text("0 0 -1\n0 0 -1\n")
    out = tmp_path / "gf.npz"
    code = main(["plan", "--objective", "gF", "--intervals", "4", "--direction-file",
                 str(rows), "--out", str(out)])
    assert code == 2 and not out.exists()
    assert "expected 5 rows" in capsys.readouterr().err
