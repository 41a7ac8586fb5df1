"""A written .rrd read back with rerun.chunk.RrdReader holds the series equal to the arrays."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pyarrow as pa
import pytest
from helpers.trajectories import min_jerk
from rerun.chunk import RrdReader

from controllers import ComputedTorque, design_gains
from rfp_sim.disturbances import Impulse, Step
from rfp_sim.recording import RunRecord, write_recording
from rfp_sim.sim import simulate


def _read(path) -> tuple[dict, dict]:
    """Per entity: {column name: list of values}, in time order; and static columns."""
    timed: dict = defaultdict(lambda: defaultdict(list))
    static: dict = defaultdict(dict)
    for chunk in RrdReader(str(path)).stream():
        batch = chunk.to_record_batch()
        table = {name: (batch.column(name).cast(pa.int64()).to_pylist() if name == "sim_time"
                        else batch.column(name).to_pylist())
                 for name in batch.schema.names if name not in ("log_time", "log_tick")}
        if chunk.is_static:
            static[chunk.entity_path].update(table)
            continue
        for name, values in table.items():
            timed[chunk.entity_path][name].extend(values)
    for columns in timed.values():
        if "sim_time" in columns:
            order = np.argsort(columns["sim_time"], kind="stable")
            for name in list(columns):
                columns[name] = [columns[name][i] for i in order]
    return timed, static


@pytest.fixture(scope="module")
def runs(lwr):
    robot = lwr
    traj = min_jerk(robot)
    ctrl = ComputedTorque(robot, design_gains(50.0, 1.0, robot.nq, integral=True))
    ok = simulate(robot, traj, ctrl, Impulse(0.0, 120.0))
    bad = simulate(robot, traj, ctrl, Step([0, 0, 1.0], 1e5, onset_s=0.3))
    return robot, traj, ok, bad


def test_series_equal_the_arrays(runs, tmp_path):
    robot, traj, log, _ = runs
    path = write_recording(tmp_path / "run.rrd", robot, [RunRecord("run", log, traj)])
    assert [p.name for p in tmp_path.iterdir()] == ["run.rrd"]  # no temporary left behind
    timed, static = _read(path)
    for entity, array in (("margin/exact", log.margin_exact_n), ("margin/pinv", log.margin_pinv_n),
                          ("tracking/joint_rad", log.err_joint_rad),
                          ("tracking/ee_m", log.err_ee_m)):
        cols = timed[f"/run/{entity}"]
        values = np.array([v[0] for v in cols["Scalars:scalars"]])
        np.testing.assert_array_equal(values, array)
        times = 1e-9 * np.array(cols["sim_time"])  # [ns] -> [s]
        np.testing.assert_allclose(times, log.t, atol=1e-9)
    torque = np.array(timed["/run/torque/cmd"]["Scalars:scalars"])
    np.testing.assert_allclose(torque, log.tau_cmd / robot.limits.tau_max, atol=1e-12)
    assert len(timed["/run/margin/planned_exact"]["Scalars:scalars"]) == traj.num_nodes
    # 3-D: one transform per body and frame (50 Hz), force arrows, polytope meshes at 10 Hz
    assert len(timed["/run/world/robot/kuka_lwr4_link4"]["Transform3D:translation"]) == 50
    assert len(timed["/run/world/force"]["Arrows3D:vectors"]) == 50
    assert len(timed["/run/world/polytope"]["Mesh3D:vertex_positions"]) == 10
    meshes = timed["/run/world/polytope"]
    for verts, tris in zip(meshes["Mesh3D:vertex_positions"], meshes["Mesh3D:triangle_indices"],
                           strict=True):  # each frame's triangles index its own vertices
        tris = np.array(tris)
        assert len(verts) >= 4 and tris.min() >= 0 and tris.max() < len(verts)
        assert len(np.unique(tris)) == len(verts)  # every vertex of the hull is used
    assert any(p.startswith("/run/world/robot/world_body") for p in static)  # the whiteboard


def test_diverged_run_gives_a_marked_partial_recording(runs, tmp_path):
    robot, traj, ok, bad = runs
    assert bad.diverged
    path = write_recording(tmp_path / "two.rrd", robot,
                           [RunRecord("ok", ok, traj), RunRecord("bad", bad, traj)])
    timed, static = _read(path)
    assert len(timed["/bad/margin/exact"]["Scalars:scalars"]) == bad.steps_completed
    assert len(timed["/ok/margin/exact"]["Scalars:scalars"]) == 1000
    text = static["/bad/status"]["TextDocument:text"][0][0]
    assert "diverged" in text and str(bad.steps_completed) in text
