"""Trajectory files (atomic, validated) and the reference sampler (consistent derivatives)."""

from __future__ import annotations

import io
import json
import os
import re
import zipfile

import numpy as np
import pytest
from helpers.oracles import mujoco_inverse_dynamics

from rfp_sim.errors import RfpSimError, TrajectoryError
from rfp_sim.plan.trajectory import Trajectory


def _plan(integrator: str = "euler", seed: int = 0, n: int = 7) -> Trajectory:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, 11)
    v = rng.normal(0.0, 0.5, (11, n))
    v[0] = v[-1] = 0.0
    q = np.zeros((11, n))
    for k in range(10):
        step = (v[k] + v[k + 1]) / 2 if integrator == "trapezoidal" else v[k]
        q[k + 1] = q[k] + 0.1 * step
    meta = {"robot": "kuka_lwr4", "integrator": integrator,
            "joint_names": ["a1", "a2", "a3", "a4", "a5", "a6", "a7"][:n]}
    return Trajectory(t, q, v, rng.normal(0, 10, (10, n)), meta)


def test_round_trip_and_no_temp_files(tmp_path):
    traj = _plan()
    path = traj.save(tmp_path / "plan.npz")
    back = Trajectory.load(path)
    for name in ("t", "q", "v", "tau"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    assert back.meta.robot == "kuka_lwr4" and back.meta.format_version == 1
    assert os.listdir(tmp_path) == ["plan.npz"]
    assert path.stat().st_mode & 0o777 == 0o644  # not the temporary file's 0o600


def test_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    path = _plan().save(tmp_path / "plan.npz")
    before = path.read_bytes()

    def half_written(f, **arrays):
        f.write(b"PK half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", half_written)
    with pytest.raises(RfpSimError, match=r"cannot write .*No space left on device"):
        _plan(seed=1).save(path)
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["plan.npz"]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda a: a.update(q=a["q"][:-1]), "q must have shape"),
        (lambda a: a.update(tau=a["tau"][:, :3]), "tau must have shape"),
        (lambda a: a["v"].__setitem__((4, 2), np.nan),
         "v holds a non-finite value at index (4, 2)"),
        (lambda a: a.update(t=a["t"][::-1].copy()), "strictly increasing"),
    ],
)
def test_invalid_arrays(tmp_path, change, message):
    traj = _plan()
    arrays = {k: getattr(traj, k).copy() for k in ("t", "q", "v", "tau")}
    change(arrays)
    path = tmp_path / "bad.npz"
    np.savez(path, meta=np.array(json.dumps(traj.meta.to_json())), **arrays)
    with pytest.raises(TrajectoryError, match=re.escape(message)):
        Trajectory.load(path)


def test_truncated_and_foreign_files(tmp_path):
    path = _plan().save(tmp_path / "plan.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(TrajectoryError, match="not a readable trajectory"):
        Trajectory.load(path)
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(TrajectoryError, match="not a readable trajectory"):
        Trajectory.load(tmp_path / "text.npz")
    with pytest.raises(TrajectoryError, match="not found"):
        Trajectory.load(tmp_path / "missing.npz")


def test_planned_for_another_robot(tmp_path, lwr, iiwa):
    path = _plan().save(tmp_path / "plan.npz")
    with pytest.raises(TrajectoryError, match="planned for robot 'kuka_lwr4', not 'kuka_iiwa14'"):
        Trajectory.load(path, robot=iiwa)
    Trajectory.load(path, robot=lwr)  # the right robot passes


def test_unknown_integrator():
    traj = _plan()
    with pytest.raises(TrajectoryError, match="unknown integrator 'rk4'"):
        Trajectory(traj.t, traj.q, traj.v, traj.tau, {"integrator": "rk4"})


@pytest.mark.parametrize("integrator", ["euler", "trapezoidal"])
def test_sampler_hits_the_nodes_and_its_derivatives_are_consistent(integrator):
    traj = _plan(integrator)
    ref = traj.sample(traj.t)
    np.testing.assert_allclose(ref.q, traj.q, atol=1e-12)
    if integrator == "euler":  # Hermite: v at the nodes is the plan's
        np.testing.assert_allclose(ref.v, traj.v, atol=1e-12)
    t = np.linspace(0.003, 0.997, 500)
    eps = 1e-6
    fine = traj.sample(t)
    dq = (traj.sample(t + eps).q - traj.sample(t - eps).q) / (2 * eps)
    dv = (traj.sample(t + eps).v - traj.sample(t - eps).v) / (2 * eps)
    away = np.min(np.abs(t[:, None] - traj.t[None, :]), axis=1) > 2 * eps  # a jumps at nodes
    np.testing.assert_allclose(dq, fine.v, atol=1e-6)
    np.testing.assert_allclose(dv[away], fine.a[away], atol=1e-5)
    held = traj.sample(np.array([-0.5, 1.5]))
    np.testing.assert_array_equal(held.q, traj.q[[0, -1]])
    assert not held.v.any() and not held.a.any()


def test_trapezoidal_reference_reproduces_planned_torque_at_nodes(lwr):
    """For a trapezoidal plan the reference at t_k is the node's (q_k, v_k) with the
    interval's constant acceleration, so its inverse dynamics (Pinocchio) is the τ_k that
    MuJoCo's inverse dynamics gives for the plan."""
    traj = _plan("trapezoidal", seed=2)
    accel = np.diff(traj.v, axis=0) / np.diff(traj.t)[:, None]  # (M−1, n), a_k = Δv / h
    ref = traj.sample(traj.t[:-1])  # a_ref is the interval's (right-continuous)
    np.testing.assert_allclose(ref.q, traj.q[:-1], atol=1e-12)
    np.testing.assert_allclose(ref.v, traj.v[:-1], atol=1e-12)
    np.testing.assert_allclose(ref.a, accel, atol=1e-9)
    for k in range(len(accel)):
        planned = mujoco_inverse_dynamics(lwr, traj.q[k], traj.v[k], accel[k])
        np.testing.assert_allclose(lwr.inverse_dynamics(ref.q[k], ref.v[k], ref.a[k]), planned,
                                   atol=1e-8)


def _write_members(path, traj: Trajectory, **members) -> None:
    arrays = {k: getattr(traj, k) for k in ("t", "q", "v", "tau")}
    arrays["meta"] = np.array(json.dumps(traj.meta.to_json()))
    arrays.update(members)
    np.savez(path, **arrays)


@pytest.mark.parametrize(("member", "value", "message"), [
    ("q", np.full((11, 7), "x"), "member 'q' must be a real numeric array"),
    ("v", np.zeros((11, 7), dtype=complex), "(complex)"),
    ("tau", np.zeros((10, 7), dtype=bool), "(bool)"),
    ("t", np.frombuffer(b"0123456789a", dtype="V1"), "(raw bytes)"),
    ("meta", np.array(b'{"robot": "kuka_lwr4"}'), "member 'meta' must be one unicode string"),
    ("meta", np.array("[1, 2]"), "meta must be a JSON object"),
    ("meta", np.array('{"payload_kg": "2"}'), "'payload_kg' must be a finite number, got '2'"),
    ("meta", np.array('{"payload_kg": -1}'), "meta field 'payload_kg' must be a number >= 0"),
    ("meta", np.array('{"payload_kg": NaN}'), "meta field 'payload_kg' must be a finite"),
    ("meta", np.array('{"task": "board"}'), "meta field 'task' must be an object"),
    ("meta", np.array('{"task": {"whiteboard": {"colour": 1}}}'),
     "meta field 'task.whiteboard' has unknown keys ['colour']"),
    ("meta", np.array('{"task": {"whiteboard": {"half_width_m": -1}}}'),
     "meta field 'task.whiteboard': whiteboard half sizes must be positive"),
    ("meta", np.array('{"joint_names": [1, 2]}'), "meta field 'joint_names[0]' must be a str"),
    ("meta", np.array('{"failed": "no"}'), "meta field 'failed' must be true or false"),
    ("meta", np.array('{"one_sided": 1}'), "meta field 'one_sided' must be true or false"),
    ("meta", np.array('{"cone": {"vectors": "up"}}'),
     "meta field 'cone.vectors' must be a list of any number of items, got 'up'"),
    ("meta", np.array('{"cone": {"vectors": [[0, 0]]}}'),
     "meta field 'cone.vectors[0]' must be a list of 3 items"),
    ("meta", np.array('{"cone": {"vectors": [[0, 0, "-1"]]}}'),
     "meta field 'cone.vectors[0][2]' must be a finite number, got '-1'"),
    ("meta", np.array('{"cone": {"vectors": [[0, 0, 0]]}}'),
     "meta field 'cone.vectors[0]' must be a nonzero (x, y, z) force direction"),
    ("meta", np.array('{"oops": 1}'), "meta has unknown fields ['oops']"),
    ("meta", np.array('{"format_version": 99}'), "upgrade rfp-sim"),
])
def test_bad_members_and_meta_fields_are_named(tmp_path, member, value, message):
    path = tmp_path / "bad.npz"
    _write_members(path, _plan(), **{member: value})
    with pytest.raises(TrajectoryError, match=re.escape(message)):
        Trajectory.load(path)


def test_absurd_header_is_refused_before_allocating(tmp_path):
    """A .npy header claiming 10¹² floats in a member of a few bytes is refused unread."""
    traj = _plan()
    members = {}
    for name in ("t", "q", "v", "tau"):
        buf = io.BytesIO()
        np.save(buf, getattr(traj, name))
        members[name] = buf.getvalue()
    buf = io.BytesIO()
    np.save(buf, np.array(json.dumps(traj.meta.to_json())))
    members["meta"] = buf.getvalue()
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False,
                                                  "shape": (10**12, 7)})
    members["q"] = header.getvalue() + b"\0" * 64
    path = tmp_path / "huge.npz"
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(f"{name}.npy", data)
    with pytest.raises(TrajectoryError, match=r"member 'q' claims shape \(1000000000000, 7\)"):
        Trajectory.load(path)


def test_fortran_ordered_members_read_back_equal(tmp_path):
    traj = _plan()
    fortran = Trajectory(traj.t, np.asfortranarray(traj.q), np.asfortranarray(traj.v),
                         np.asfortranarray(traj.tau), traj.meta)
    back = Trajectory.load(fortran.save(tmp_path / "f.npz"))
    for name in ("q", "v", "tau"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
