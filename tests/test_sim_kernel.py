"""The compiled physics steps (rfp_sim/sim/_kernel.c) against the Python loop they repeat.

The Python loop is the reference: the same batch is run twice, with the kernel and with
``RFP_SIM_KERNEL=0``, and every logged array is compared. The kernel makes the same MuJoCo
calls and the same floating-point operations in the same order (compiled without fused
multiply-adds), so the runs agree to rounding: 1e-12 of each array's scale; how each run
ended (its step count and reasons) compares exactly. The cases cover what the kernel does
itself (control at a period, integral and no integral term, margins on and off, extra torques
and forces, arms at different rows and with plans of different lengths, check periods, short
calls, an arm thrown off its path, a state MuJoCo rejects, a NaN torque) and robots with other
actuators (iiwa, geared motors in another order) and joints (a planar arm); the batches it
cannot run are shown to take the Python loop.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers.trajectories import min_jerk

from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.profiles import Constant, Impulse
from rfp_sim.sim import SimConfig
from rfp_sim.sim.batch import Arm, BatchLoop
from rfp_sim.sim.kernel import _library
from rfp_sim.sim.log import SimLog

pytestmark = pytest.mark.skipif(_library() is None,
                                reason="the compiled kernel is not built (no C compiler)")
RTOL = 1e-12  # see the module docstring
FIELDS = [f.name for f in dataclasses.fields(SimLog)]


def _both(monkeypatch, build, drive):
    """The logs of ``drive(batch)`` on ``build()`` with the kernel and in Python."""
    logs = {}
    for flag in ("1", "0"):
        monkeypatch.setenv("RFP_SIM_KERNEL", flag)
        batch = build()
        assert batch.compiled == (flag == "1")
        drive(batch)
        logs[flag] = batch.logs()
    return logs["1"], logs["0"]


def _same_logs(compiled, python) -> None:
    assert len(compiled) == len(python)
    for i, (a, b) in enumerate(zip(compiled, python, strict=True)):
        assert (a.steps_completed, a.divergence_reason, a.thrown_off_reason) == \
            (b.steps_completed, b.divergence_reason, b.thrown_off_reason), f"arm {i}"
        for name in FIELDS:
            x, y = getattr(a, name), getattr(b, name)
            if not isinstance(y, np.ndarray):
                assert x == y, f"arm {i} {name}"
            elif y.dtype.kind != "f":
                np.testing.assert_array_equal(x, y, err_msg=f"arm {i} {name}")
            else:
                scale = float(np.max(np.abs(y[np.isfinite(y)]), initial=0.0))
                np.testing.assert_allclose(x, y, rtol=RTOL, atol=RTOL * scale,
                                           err_msg=f"arm {i} {name}")


@pytest.mark.parametrize(("control_period_s", "margins"), [(None, True), (0.005, False)])
def test_kernel_steps_as_the_python_loop(monkeypatch, lwr, control_period_s, margins):
    traj = min_jerk(lwr)
    config = SimConfig(control_period_s=control_period_s, compute_margins=margins)
    pushes = [Impulse(0.0, 300.0), Impulse(90.0, 500.0, 0.3), None,
              Constant((1.0, 0.0, 0.0), 4000.0)]  # the last one throws the arm off its path

    def build():
        controllers = [default_controller(lwr, integral=i % 2 == 0) for i in range(4)]
        return BatchLoop([Arm(lwr, traj, c, p) for c, p in zip(controllers, pushes,
                                                                strict=True)], config)

    def drive(batch):
        batch.reset(seeds=[0, 1, 2, 3])
        rng = np.random.default_rng(3)
        batch.step(137)
        for chunk in range(40):  # subsets of arms, extra forces and torques, a restart
            arms = rng.uniform(size=4) < 0.7
            batch.step(int(rng.integers(1, 40)), rng.normal(0.0, 20.0, (4, 3)),
                       rng.normal(0.0, 0.02, (4, lwr.nq)), arms=arms)
            if chunk == 12:
                batch.reset_arm(2)

    compiled, python = _both(monkeypatch, build, drive)
    assert compiled[3].thrown_off_reason  # a run that ends early is among them
    assert max(log.steps_completed for log in compiled) > 500  # and runs that go on
    _same_logs(compiled, python)


def test_kernel_reports_what_mujoco_rejects_as_python_does(monkeypatch, lwr, iiwa, planar):
    traj = {robot.name: min_jerk(robot) if robot.nq == 7 else
            min_jerk(robot, np.array([0.3, -0.6, 0.4]), np.array([0.6, -0.3, 0.1]))
            for robot in (lwr, iiwa, planar)}
    for robot, push in ((lwr, Constant((-1.0, 0.0, 0.0), 1e15)), (iiwa, Impulse(45.0, 400.0)),
                        (planar, Impulse(0.0, 60.0))):
        def build(robot=robot, push=push):
            return BatchLoop([Arm(robot, traj[robot.name], default_controller(robot), p)
                              for p in (push, None)])

        compiled, python = _both(monkeypatch, build, lambda b: (b.reset(), b.step(10**6)))
        _same_logs(compiled, python)
        if robot is lwr:
            assert compiled[0].diverged and "BADQACC" in compiled[0].divergence_reason


def _geared_planar(tmp_path):
    """The planar arm with its motors in reverse joint order and gears 2, 4, 3 (the kernel
    maps τ to ctrl[act] = τ / gear)."""
    from pathlib import Path

    from rfp_sim.mjcf import __file__ as mjcf_init

    xml = (Path(mjcf_init).parent / "planar_3dof.xml").read_text()
    motors = ('    <motor name="j1" joint="j1" ctrlrange="-60 60"/>\n'
              '    <motor name="j2" joint="j2" ctrlrange="-40 40"/>\n'
              '    <motor name="j3" joint="j3" ctrlrange="-20 20"/>\n')
    assert motors in xml
    geared = ('    <motor name="j3" joint="j3" ctrlrange="-10 10" gear="2"/>\n'
              '    <motor name="j2" joint="j2" ctrlrange="-10 10" gear="4"/>\n'
              '    <motor name="j1" joint="j1" ctrlrange="-20 20" gear="3"/>\n')
    path = tmp_path / "planar_geared.xml"
    path.write_text(xml.replace(motors, geared))
    from rfp_sim.model.robot import Robot

    return Robot.load(str(path))


def test_kernel_maps_torques_to_geared_actuators_in_any_order(monkeypatch, tmp_path):
    robot = _geared_planar(tmp_path)
    assert robot.actuator_ids.tolist() != [0, 1, 2]
    traj = min_jerk(robot, np.array([0.3, -0.6, 0.4]), np.array([0.6, -0.3, 0.1]))
    for arms in (1, 2):  # one arm alone, and two
        def build(arms=arms):
            return BatchLoop([Arm(robot, traj, default_controller(robot), Impulse(0.0, 40.0))
                              for _ in range(arms)])

        def drive(batch, arms=arms):
            batch.reset()
            for _ in range(30):
                batch.step(17, None, np.full((arms, 3), 0.3))

        _same_logs(*_both(monkeypatch, build, drive))


@pytest.mark.parametrize(("check_every", "dt_s", "control_period_s"),
                         [(1, 1e-3, None), (7, 1e-3, 0.003), (10, 2e-3, 0.004)])
def test_kernel_with_other_periods_and_steps(monkeypatch, lwr, iiwa, check_every, dt_s,
                                             control_period_s):
    """Checks every step or every 7, a step other than the model's (a private model copy),
    lwr and iiwa in one batch, plans of different lengths (arms that end at different steps),
    and one controller object serving two arms."""
    config = SimConfig(dt_s=dt_s, control_period_s=control_period_s, check_every=check_every)
    plans = {r.name: min_jerk(r) for r in (lwr, iiwa)}
    short = min_jerk(lwr, duration_s=0.613)

    def build():
        shared = default_controller(lwr)
        return BatchLoop([Arm(lwr, plans[lwr.name], shared, Impulse(0.0, 300.0)),
                          Arm(lwr, plans[lwr.name], shared, Impulse(180.0, 900.0)),
                          Arm(lwr, short, default_controller(lwr), Impulse(90.0, 200.0, 0.3)),
                          Arm(iiwa, plans[iiwa.name], default_controller(iiwa), None)], config)

    _same_logs(*_both(monkeypatch, build, lambda b: (b.reset(), b.step(10**6))))


def test_kernel_in_short_calls_and_with_a_nan_torque(monkeypatch, lwr):
    """Segments cut into calls of a few arm-steps (as a long one is, so that a signal is
    handled between calls), and a NaN extra torque (a divergence)."""
    import rfp_sim.sim.batch as batch_module

    monkeypatch.setattr(batch_module, "STEPS_PER_CALL", 7)
    traj = min_jerk(lwr)

    def build():
        return BatchLoop([Arm(lwr, traj, default_controller(lwr), Impulse(0.0, 300.0 * i))
                          for i in range(3)])

    def drive(batch):
        batch.reset()
        batch.step(400)
        torque = np.zeros((3, lwr.nq))
        torque[1, 2] = np.nan
        batch.step(50, None, torque)
        batch.step(10**6)

    compiled, python = _both(monkeypatch, build, drive)
    assert compiled[1].diverged and not compiled[0].diverged
    _same_logs(compiled, python)


def test_batches_the_kernel_cannot_run_take_the_python_loop(lwr, lwr_payload):
    from rfp_sim.controllers.feedforward_pd import FeedforwardPD
    from rfp_sim.controllers.gains import design_gains
    from rfp_sim.sim.hooks import StepHooks

    traj = min_jerk(lwr)
    assert BatchLoop([Arm(lwr, traj, default_controller(lwr))]).compiled
    hooked = Arm(lwr, traj, default_controller(lwr),
                 hooks=StepHooks(before_step=[lambda k, data: None]))
    unknown_payload = Arm(lwr_payload, min_jerk(lwr_payload),
                          default_controller(lwr_payload, model=lwr))
    pd = Arm(lwr, traj, FeedforwardPD(lwr, design_gains(50.0, 1.0, lwr.nq)))
    for arm in (hooked, unknown_payload, pd):
        assert not BatchLoop([arm]).compiled
