"""K arms stepped in lock-step give each arm the run it gets stepped alone.

The reference for each arm is :func:`rfp_sim.sim.simulate` (or a one-arm
:class:`~rfp_sim.sim.ClosedLoop` stepped the same way) on its own plant, plan, controller
and disturbance; the batch holds arms that differ in push, plan (and so length), payload,
random seed and controller class, with one arm thrown off its path and one diverging
mid-run. Step counts and how each run ended compare exactly; the arrays to 1e-12 of their
scale: the batch's arithmetic is elementwise on (K, ·) arrays, which rounds each entry the
same whatever K, but library calls on stacked arrays (einsum, the batched margins) may
order a sum differently with the shape, and the runaway arms amplify an ulp.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers.trajectories import Q_END, Q_START, min_jerk

from rfp_sim.controllers import ComputedTorque, FeedforwardPD, design_gains
from rfp_sim.disturbance.profiles import Constant, Impulse, Step
from rfp_sim.errors import SimulationError
from rfp_sim.sim import ClosedLoop, SimConfig, SimLog, simulate
from rfp_sim.sim.batch import Arm, BatchLoop

RTOL = 1e-12  # see the module docstring


def _ct(robot):
    return ComputedTorque(robot, design_gains(50.0, 1.0, robot.nq, integral=True))


def _assert_same(batched: SimLog, alone: SimLog, name: str) -> None:
    assert (batched.steps_completed, batched.steps_planned, batched.diverged,
            batched.divergence_reason, batched.thrown_off_reason) == \
        (alone.steps_completed, alone.steps_planned, alone.diverged, alone.divergence_reason,
         alone.thrown_off_reason), name
    a, b = batched.arrays(), alone.arrays()
    assert set(a) == set(b)
    for key in a:
        x, y = a[key], b[key]
        assert x.shape == y.shape, f"{name}: {key}"
        if x.dtype.kind != "f":
            np.testing.assert_array_equal(x, y, err_msg=f"{name}: {key}")
            continue
        finite = np.isfinite(y)
        np.testing.assert_array_equal(np.isfinite(x), finite, err_msg=f"{name}: {key}")
        scale = float(np.max(np.abs(y[finite]), initial=0.0))
        np.testing.assert_allclose(x[finite], y[finite], rtol=RTOL, atol=RTOL * scale,
                                   err_msg=f"{name}: {key}")


def _draw(rng: np.random.Generator) -> Impulse:
    return Impulse(float(rng.uniform(0.0, 360.0)), float(rng.uniform(50.0, 150.0)))


@pytest.fixture(scope="module")
def arms(lwr, lwr_payload):
    """Six arms: pushes, a shorter plan, a payload, a seeded draw, thrown off, diverging."""
    short = min_jerk(lwr, Q_START, 0.5 * (Q_START + Q_END), nodes=6, duration_s=0.6)
    heavy_plan = min_jerk(lwr_payload)
    plan = min_jerk(lwr)
    return [
        ("impulse", Arm(lwr, plan, _ct(lwr), Impulse(30.0, 120.0))),
        ("short_constant", Arm(lwr, short, _ct(lwr), Constant(200.0, 30.0))),
        ("payload", Arm(lwr_payload, heavy_plan, _ct(lwr), Impulse(90.0, 150.0))),
        ("drawn", Arm(lwr, plan, _ct(lwr), _draw)),
        ("thrown", Arm(lwr, plan, _ct(lwr), Step([0, 0, 1.0], 1e5, onset_s=0.3))),
        ("diverged", Arm(lwr, plan, _ct(lwr), Step([0, 0, 1.0], 1e14, onset_s=0.3))),
    ]


def _alone(arm: Arm, config: SimConfig | None, seed: int | None = None) -> SimLog:
    loop = ClosedLoop(arm.robot, arm.trajectory, type(arm.controller)(
        arm.controller.model, arm.controller.gains), config, disturbance=arm.disturbance)
    loop.reset(seed)
    loop.step(steps=loop.steps_planned)
    return loop.log()


@pytest.mark.parametrize("margins", [True, False])
def test_each_arm_of_a_batch_runs_as_alone(arms, margins):
    config = SimConfig(compute_margins=margins)
    batch = BatchLoop([arm for _, arm in arms], config)
    seeds = list(range(10, 10 + len(arms)))
    batch.reset(seeds)
    ran = batch.step(10_000)
    logs = batch.logs()
    assert ran.tolist() == [log.steps_completed for log in logs]
    by_name = dict(zip([name for name, _ in arms], logs, strict=True))
    assert by_name["thrown"].thrown_off and by_name["diverged"].diverged
    assert by_name["short_constant"].steps_planned == 600
    for (name, arm), log, seed in zip(arms, logs, seeds, strict=True):
        _assert_same(log, _alone(arm, config, seed), name)
    # the one-arm log of the batch is the batched logs' (margins per arm vs all at once)
    _assert_same(batch.log(2), by_name["payload"], "log(arm)")


def test_simulate_is_the_one_arm_batch(lwr):
    """The reference's own path: simulate() against a one-arm BatchLoop."""
    plan, push = min_jerk(lwr), Impulse(45.0, 200.0)
    batch = BatchLoop([Arm(lwr, plan, _ct(lwr), push)])
    batch.reset()
    batch.step(1000)
    _assert_same(batch.logs()[0], simulate(lwr, plan, _ct(lwr), push), "one arm")


@pytest.mark.parametrize("control_period_s", [None, 0.004])
def test_arms_out_of_phase_with_extra_forces_and_torques(lwr, control_period_s):
    """Arms stepped in blocks with their own extra force/torque (or one (3,) force for all),
    one restarted mid-run and one held back (so with a control period of 4 steps their control
    steps fall on different physics steps), one moving alone, one without an integral term:
    each matches a ClosedLoop given the same blocks."""
    plan = min_jerk(lwr)
    rng = np.random.default_rng(3)
    k = 3
    config = SimConfig(control_period_s=control_period_s)

    def controller(i):
        return _ct(lwr) if i != 1 else ComputedTorque(lwr, design_gains(50.0, 1.0, lwr.nq))

    batch = BatchLoop([Arm(lwr, plan, controller(i), Impulse(60.0 * i, 100.0))
                       for i in range(k)], config)
    alone = [ClosedLoop(lwr, plan, controller(i), config, disturbance=Impulse(60.0 * i, 100.0))
             for i in range(k)]
    batch.reset()
    for loop in alone:
        loop.reset()
    for block in range(40):
        force = rng.uniform(-40.0, 40.0, (k, 3))
        torque = rng.uniform(-2.0, 2.0, (k, lwr.nq))
        moving = np.array([True, block % 3 != 0, True])  # arm 1 skips every third block
        if block == 25:  # arm 1 alone
            moving = np.array([False, True, False])
        if block >= 30:  # one force for every arm
            force = np.broadcast_to(force[0], (k, 3))
        if block == 17:  # arm 2 restarts, the others go on
            batch.reset_arm(2)
            alone[2].reset()
        steps = 10 if block % 2 else 7  # blocks of 7 and 10 steps: phases move apart
        ran = batch.step(steps, force[0] if block >= 30 else force, torque, arms=moving)
        for i, loop in enumerate(alone):
            expected = loop.step(force[i], torque[i], steps=steps) if moving[i] else 0
            assert ran[i] == expected
    for i, loop in enumerate(alone):
        _assert_same(batch.log(i), loop.log(), f"arm {i}")


def test_controllers_without_a_batched_form_are_called_per_arm(lwr):
    """FeedforwardPD beside ComputedTorque: the mixed batch calls each controller."""
    plan = min_jerk(lwr)
    gains = design_gains(30.0, 1.0, 7).scaled(np.diag(lwr.mass_matrix(plan.q[0])))
    arms = [Arm(lwr, plan, FeedforwardPD(lwr, gains), Impulse(90.0, 150.0)),
            Arm(lwr, plan, _ct(lwr), Impulse(0.0, 100.0))]
    config = SimConfig(control_period_s=0.004)
    batch = BatchLoop(arms, config)
    batch.reset()
    batch.step(1000)
    logs = batch.logs()
    _assert_same(logs[0], simulate(lwr, plan, FeedforwardPD(lwr, gains), Impulse(90.0, 150.0),
                                   config), "ffpd")
    _assert_same(logs[1], simulate(lwr, plan, _ct(lwr), Impulse(0.0, 100.0), config), "ct")


def test_one_stateful_controller_cannot_serve_two_arms_per_arm(lwr):
    plan = min_jerk(lwr)
    gains = design_gains(30.0, 1.0, 7).scaled(np.diag(lwr.mass_matrix(plan.q[0])))
    shared = FeedforwardPD(lwr, gains)
    with pytest.raises(SimulationError, match="its own FeedforwardPD"):
        BatchLoop([Arm(lwr, plan, shared), Arm(lwr, plan, shared)])


def test_arms_need_the_same_joints(lwr, planar):
    from helpers.trajectories import hold

    with pytest.raises(SimulationError, match="nq = nv = 7"):
        BatchLoop([Arm(lwr, min_jerk(lwr), _ct(lwr)),
                   Arm(planar, hold(planar, np.zeros(3)), _ct(planar))])


def test_closed_loop_view_of_one_arm_of_a_batch(lwr):
    """ClosedLoop.arm_of(batch, i) steps arm i alone (the others stay) as a ClosedLoop."""
    plan = min_jerk(lwr)
    batch = BatchLoop([Arm(lwr, plan, _ct(lwr), Impulse(30.0 * i, 120.0)) for i in range(2)])
    view = ClosedLoop.arm_of(batch, 1)
    alone = ClosedLoop(lwr, plan, _ct(lwr), disturbance=Impulse(30.0, 120.0))
    batch.reset()
    alone.reset()
    force, torque = np.array([5.0, -3.0, 2.0]), np.full(lwr.nq, 0.5)
    for _ in range(20):
        assert view.step(force, torque, steps=10) == alone.step(force, torque, steps=10)
    assert batch.run(0).k == 0  # the other arm did not move
    _assert_same(view.log(), alone.log(), "arm 1")
