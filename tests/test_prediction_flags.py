"""The checks that flag an onset prediction, against physics and closed forms.

Inputs by rule: a held pose (no planning) along the exact set's worst direction there, a
stiff loop (150 rad/s with ∫e) under the slow ramp where the loop balances the push
statically; and the tracked g_A plan under the paper's impulse with the default loop, pushed
from the front (0°), where the push's moment arm on the wrist grows with the deflection it
causes — the case the linear model misses. Measured onsets are bisected to 0.5 % (a midpoint
within 0.25 % of the true onset, which the tolerances include).
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers.trajectories import Q_START, hold

from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.directions import force_direction_from_angle
from rfp_sim.model.robot import Robot
from rfp_sim.plan.tracked import PLAN_INTEGRATOR, PLAN_SMOOTHING
from rfp_sim.prediction import (
    CLAIMED_RTOL,
    MAX_DEFLECTION_RAD,
    ImpulsePush,
    OnsetPredictor,
    RampPush,
    reference_at,
    saturation_onset,
    worst_direction,
)
from rfp_sim.prediction.deflected import deflected_torque

T_STAR = 0.5  # [s]


@pytest.fixture(scope="module")
def held(lwr: Robot):
    traj = hold(lwr, Q_START, 1.0)
    return traj, worst_direction(lwr, reference_at(traj, T_STAR))


def test_deflected_torque_is_the_linear_command_to_first_order(lwr, held):
    """At a small push the plant's torque at the deflected state (RNEA and the Jacobian
    evaluated there) changes the command by s g, the linear response's torque built from
    the RNEA derivatives — two computations of one derivative. At s = 1 N the second-order
    part is about 1e-4 of the first (ε ≈ 1e-4 rad/N here); 1e-3 allowed."""
    traj, u = held
    predictor = OnsetPredictor(lwr, traj, default_controller(lwr), T_STAR, push=ImpulsePush())
    g = predictor.response.along(u)[1]  # (J, n) [N·m/N]
    tau = deflected_torque(lwr, predictor.grid, predictor.response, u, 1.0)
    np.testing.assert_allclose(tau - predictor.grid.tau_nm, g, atol=1e-3 * np.abs(g).max())


def test_stiff_loop_no_flag_on_static_and_linear_zonotope_flag_on_pinv(lwr, held):
    """Stiff loop, slow ramp: static and linear meet the bisection within 1 % and no check
    fires. pinv exceeds the exact set by more than 2 %, and the flag says so rightly: a
    static push halfway between the two needs a torque outside the limits (τ = g(q) − Jᵀf,
    computed here), and the loop saturates more than 2 % below pinv."""
    traj, u = held
    controller = default_controller(lwr, bandwidth_rad_s=150.0)
    predictor = OnsetPredictor(lwr, traj, controller, T_STAR, push=RampPush())
    measured = saturation_onset(lwr, traj, controller, u, T_STAR, push=RampPush())
    for method in ("static", "linear"):
        p = predictor.predict(u, method)
        assert abs(p.relative_error(measured.onset_n)) < 0.01, method
        assert p.reliable and p.validity.flags == (), (method, p.validity.reason)
        np.testing.assert_allclose(p.validity.deflected_onset_n, p.onset_n, rtol=CLAIMED_RTOL)
    static = predictor.predict(u, "static").onset_n
    pinv = predictor.predict(u, "pinv")
    assert pinv.onset_n > (1 + CLAIMED_RTOL) * static
    assert "zonotope" in pinv.validity.flags and "contains the exact set" in pinv.validity.reason
    force = 0.5 * (static + pinv.onset_n) * u  # (3,) [N]
    tau = lwr.gravity_torques(Q_START) - lwr.ee_jacobian(Q_START, full=True).T @ force
    lim = lwr.limits
    assert np.any((tau > lim.tau_max) | (tau < lim.tau_min))
    assert pinv.onset_n > (1 + CLAIMED_RTOL) * measured.onset_high_n


def test_deflected_flag_fires_where_the_moment_arm_changes(lwr, plans):
    """g_A pushed from the front under the paper's impulse, default loop: the linear model
    predicts a deflection below MAX_DEFLECTION_RAD and no range limit, yet MuJoCo saturates
    more than 2 % below its onset (the arm deflects further than linearly: the push's moment
    arm on the wrist grows with the deflection). The deflected-state check flags it, and the
    onset it implies lies between the prediction and the measured onset."""
    traj = plans(lwr, "gA", integrator=PLAN_INTEGRATOR, smoothing=PLAN_SMOOTHING)
    u = force_direction_from_angle(0.0)
    controller = default_controller(lwr)
    linear = OnsetPredictor(lwr, traj, controller, T_STAR, push=ImpulsePush()).predict(
        u, "linear")
    measured = saturation_onset(lwr, traj, controller, u, T_STAR, push=ImpulsePush())
    assert linear.relative_error(measured.onset_high_n) > CLAIMED_RTOL
    v = linear.validity
    assert v.deflection_rad < MAX_DEFLECTION_RAD and v.range_joint is None
    assert "deflected" in v.flags and not linear.reliable
    assert measured.onset_n < v.deflected_onset_n < (1 - CLAIMED_RTOL) * linear.onset_n
