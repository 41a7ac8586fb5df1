"""The compiled physics steps (rfp_sim/sim/_kernel.c) against the Python loop they repeat.

The Python loop is the reference: the same batch is run twice, with the kernel and with
``RFP_SIM_KERNEL=0``, and every logged array is compared. The kernel makes the same MuJoCo
calls and the same floating-point operations in the same order (compiled without fused
multiply-adds), so the runs agree to rounding: 1e-12 of each array's scale; how each run
ended (its step count and reasons) compares exactly. The cases cover what the kernel does
itself (control at a period, integral and no integral term, margins on and off, extra torques
and forces, arms at different rows, an arm thrown off its path, a state MuJoCo rejects) and
robots with other actuators (iiwa) and joints (a planar arm).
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
