"""Onset predictions against physics: bisection in MuJoCo, MuJoCo's own response, closed forms.

Inputs are chosen by rule, not until a claim holds: the session's tracked g_A plan (the
scenarios' transcription), its push peaking at t* = 0.5 s along the exact set's worst
direction there (the direction of the smallest margin), and for the range limit a held pose
0.01 rad inside joint 6's upper limit pushed along the force that accelerates joint
6 fastest towards it. The measured onsets are bisected to 0.5 % (``ONSET_RTOL``): a measured
midpoint is within 0.25 % of the true onset, which the tolerances below include.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers.trajectories import Q_START, hold

from rfp_sim.controllers import ComputedTorque, FeedforwardPD, default_controller, design_gains
from rfp_sim.cli import main
from rfp_sim.errors import PredictionError, RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.tracked import PLAN_INTEGRATOR, PLAN_SMOOTHING
from rfp_sim.polytope import directional_margin, largest_ball
from rfp_sim.prediction import (
    ImpulsePush,
    OnsetPredictor,
    RampPush,
    predict_onset,
    range_headroom,
    reference_at,
    saturation_onset,
    worst_direction,
)
from rfp_sim.sim import ClosedLoop, SimConfig

T_STAR = 0.5  # [s] the paper's impulse centre


@pytest.fixture(scope="module")
def robot(lwr) -> Robot:
    return lwr


@pytest.fixture(scope="module")
def ga(robot, plans):
    """The tracked g_A plan (shared with test_sim.py) and the worst exact direction at t*."""
    traj = plans(robot, "gA", integrator=PLAN_INTEGRATOR, smoothing=PLAN_SMOOTHING)
    return traj, worst_direction(robot, reference_at(traj, T_STAR))


def _stiff(robot: Robot) -> ComputedTorque:
    return ComputedTorque(robot, design_gains(200.0, 1.0, robot.nq, integral=True))


def _run(robot, traj, controller, predictor, direction, peak_n):
    """Commands τ_cmd (K, n) and errors q_ref − q (K, n) of the predictor's run in MuJoCo."""
    w = predictor.window
    config = SimConfig(duration_s=w.duration_s, compute_margins=False)
    loop = ClosedLoop(robot, w.part(traj), controller, config, disturbance=predictor.push
                      .disturbance(direction, peak_n, w.center_s - w.start_s))
    loop.reset()
    loop.step(steps=loop.steps_planned)
    run, k = loop.current(), loop.steps_planned
    return run.tau_cmd[:k].copy(), run.q_ref[:k] - run.q[:k]


def test_static_is_the_exact_margin_over_the_whole_push(robot, ga):
    """min over the run's steps of the exact directional margin / p(t) (the polytope's ray
    exit, another closed form), at its step and on its joint's limit; pinv never below it."""
    traj, u = ga
    predictor = OnsetPredictor(robot, traj, default_controller(robot), T_STAR,
                               push=ImpulsePush())
    grid, lim = predictor.grid, robot.limits
    pushed = grid.shape > 0.0
    margin = directional_margin(grid.jacobian[pushed], grid.tau_nm[pushed], lim.tau_min,
                                lim.tau_max, np.broadcast_to(u, (int(pushed.sum()), 3)))
    per_step = margin / grid.shape[pushed]  # (P,) [N]
    static = predictor.predict(u, "static")
    np.testing.assert_allclose(static.onset_n, per_step.min(), rtol=1e-9)  # rounding only
    assert static.t_s == grid.t_s[pushed][np.argmin(per_step)]
    j = int(np.flatnonzero(grid.t_s == static.t_s)[0])
    tau = grid.tau_nm[j] - grid.jacobian[j].T @ u * static.onset_n * grid.shape[j]  # (n,)
    i = static.joint - 1
    assert min(abs(tau[i] - lim.tau_min[i]), abs(tau[i] - lim.tau_max[i])) < 1e-9 * 176
    rng = np.random.default_rng(0)
    for d in rng.normal(size=(8, 3)):
        assert predictor.predict(d, "pinv").onset_n >= predictor.predict(d, "static").onset_n \
            * (1 - 1e-9)  # the zonotope contains the exact set


def test_stiff_loop_slow_ramp_static_and_linear_meet_the_bisection(robot, ga):
    """200 rad/s with ∫e under a 150 ms ramp: the loop balances the push statically. Near
    the ramp's flat peak its lag leaves well under 0.5 % of the force unbalanced, so static and
    linear are within 1 % (with the 0.25 % of the bracket) and name the measured joint."""
    traj, u = ga
    controller = _stiff(robot)
    measured = saturation_onset(robot, traj, controller, u, T_STAR, push=RampPush())
    assert measured.onset_high_n <= 1.005 * measured.onset_low_n
    predictor = OnsetPredictor(robot, traj, controller, T_STAR, push=RampPush())
    for method in ("static", "linear"):
        p = predictor.predict(u, method)
        assert abs(p.relative_error(measured.onset_n)) < 0.01, method
        assert p.joint == measured.joint and p.reliable
        assert abs(p.t_s - measured.saturation_t_s) <= 0.005  # the same part of the peak


def test_default_loop_paper_impulse_linear_meets_the_bisection(robot, ga):
    """50 rad/s under the paper's impulse: the feedback lags and the arm deflects; the linear
    response accounts for both to first order, within 3 % (terms of second order in the
    deflection, about 0.14 rad here, and the 0.25 % of the bracket). Its predicted deflection
    is MuJoCo's within 10 % (second order again)."""
    traj, u = ga
    controller = default_controller(robot)
    measured = saturation_onset(robot, traj, controller, u, T_STAR, push=ImpulsePush())
    predictor = OnsetPredictor(robot, traj, controller, T_STAR, push=ImpulsePush())
    linear = predictor.predict(u, "linear")
    assert abs(linear.relative_error(measured.onset_n)) < 0.03
    assert linear.joint == measured.joint
    _, error = _run(robot, traj, controller, predictor, u, 0.99 * measured.onset_n)
    deflection = 0.99 * measured.onset_n / linear.onset_n * linear.validity.deflection_rad
    np.testing.assert_allclose(deflection, np.abs(error).max(), rtol=0.1)


def test_unit_responses_are_mujocos_response_to_a_small_push(robot, ga):
    """(τ_cmd(s) − τ_cmd(0)) / s and (q(0) − q(s)) / s of MuJoCo runs at s = 1 N equal g and ε
    along u1, u2 and u1 + u2, whose responses are each other's sum. Tolerances: at 1 N the
    second-order terms are 1e-4 of the first-order ones; ε is linearised about the reference,
    which the unpushed run follows to 4e-4 rad, and the wrist's response to the push changes
    steeply with its configuration (0.5 % of ε measured, 1 % allowed)."""
    traj, _ = ga
    controller = default_controller(robot)
    predictor = OnsetPredictor(robot, traj, controller, T_STAR, push=ImpulsePush())
    u1, u2 = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.6, -0.8])
    tau0, err0 = _run(robot, traj, controller, predictor, u1, 0.0)
    got = {}
    for name, u in (("u1", u1), ("u2", u2), ("sum", u1 + u2)):
        norm = float(np.linalg.norm(u))
        tau, err = _run(robot, traj, controller, predictor, u / norm, norm)  # s = 1 N along u
        eps, g = predictor.response.along(u)
        np.testing.assert_allclose(tau - tau0, g, atol=1e-3 * np.abs(g).max())
        np.testing.assert_allclose(err - err0, eps, atol=1e-2 * np.abs(eps).max())
        got[name] = (tau - tau0, err - err0, eps, g)
    for k in range(2):  # MuJoCo's responses add up to first order
        scale = np.abs(got["sum"][k]).max()
        np.testing.assert_allclose(got["u1"][k] + got["u2"][k], got["sum"][k], atol=1e-2 * scale)
    for k in (2, 3):  # and the unit responses exactly (one linear map)
        np.testing.assert_allclose(got["u1"][k] + got["u2"][k], got["sum"][k], atol=1e-15)


def test_range_limit_flags_every_method_and_mujoco_reaches_it(robot):
    """A pose 0.01 rad inside joint 6's upper limit, pushed towards it: every method is
    flagged with joint 6, and MuJoCo's run at 90 % of the predicted onset (no saturation yet)
    takes joint 6 beyond the limit (into the range stop)."""
    q = Q_START.copy()
    q[5] = robot.limits.q_max[5] - 0.01
    traj = hold(robot, q, 1.0)
    drive = np.linalg.solve(robot.mass_matrix(q), robot.ee_jacobian(q, full=True).T)  # (n, 3)
    u = drive[5] / np.linalg.norm(drive[5])  # accelerates joint 6 fastest towards q_max
    controller = default_controller(robot)
    predictor = OnsetPredictor(robot, traj, controller, T_STAR, push=ImpulsePush())
    for method in ("static", "pinv", "linear"):
        p = predictor.predict(u, method)
        assert not p.reliable and p.validity.range_joint == 6, method
        assert "joint 6 reaches its range limit" in p.validity.reason
    onset = predictor.predict(u, "static").onset_n
    tau, error = _run(robot, traj, controller, predictor, u, 0.9 * onset)
    lim = robot.limits
    assert np.all((tau >= lim.tau_min) & (tau <= lim.tau_max))  # below the onset
    assert (q[5] - error[:, 5]).max() > lim.q_max[5]
    headroom = range_headroom(robot, traj)
    assert (headroom.joint, headroom.limit) == (6, "upper")
    np.testing.assert_allclose(headroom.headroom_rad, 0.01, rtol=1e-9)


def test_linear_needs_a_computed_torque_loop_on_the_plant(robot, lwr_payload):
    traj = hold(robot, Q_START, 1.0)
    pd = FeedforwardPD(robot, design_gains(50.0, 1.0, robot.nq).scaled(
        np.diag(robot.mass_matrix(Q_START))))
    predictor = OnsetPredictor(robot, traj, pd, T_STAR, push=ImpulsePush())
    with pytest.raises(PredictionError, match=r"computed-torque controllers .* not "
                                              r"FeedforwardPD"):
        predictor.predict([0.0, 0.0, -1.0], "linear")
    static = predictor.predict([0.0, 0.0, -1.0], "static")  # still the exact set
    ball = largest_ball(robot.ee_jacobian(Q_START), robot.gravity_torques(Q_START),
                        robot.limits.tau_min, robot.limits.tau_max, "exact")
    assert static.onset_n >= ball.radius_n - 1e-9
    assert not static.reliable and "not modelled" in static.validity.reason
    unknown = default_controller(lwr_payload, model=robot)  # the payload left out
    with pytest.raises(PredictionError, match="the controller's model to be the plant"):
        predict_onset(lwr_payload, hold(lwr_payload, Q_START, 1.0), unknown, [0.0, 0.0, -1.0],
                      T_STAR, push=ImpulsePush(), method="linear")


@pytest.mark.parametrize("kwargs, message", [
    ({"method": "exact"}, "unknown prediction method 'exact'; valid methods: static, pinv"),
    ({"direction": [0.0, 0.0, 0.0]}, "force direction must be a finite nonzero vector"),
    ({"t_s": 1.5}, "lies outside the plan's"),
])
def test_bad_prediction_input_names_the_problem(robot, kwargs, message):
    args = {"direction": [0.0, 0.0, -1.0], "t_s": T_STAR, "method": "static", **kwargs}
    with pytest.raises(RfpSimError, match=message):
        predict_onset(robot, hold(robot, Q_START, 1.0), default_controller(robot),
                      args["direction"], args["t_s"], method=args["method"])


def test_no_task_space_component_is_an_error(planar):
    q = np.array([0.3, 0.6, -0.4])
    off_plane = next(a for a in range(3) if a not in planar.task_axes)
    u = np.zeros(3)
    u[off_plane] = 1.0
    with pytest.raises(PredictionError, match="no component in planar_3dof's task space"):
        predict_onset(planar, hold(planar, q, 1.0), default_controller(planar), u, T_STAR)


def test_cli_prints_the_measured_onset_beside_the_predictions(robot, tmp_path, capsys):
    """A held pose, a stiff loop and a slow ramp along the worst exact direction: the static
    prediction is the largest-ball radius (closed form) and the bisection meets it to 1 %."""
    path = hold(robot, Q_START, 1.0).save(tmp_path / "hold.npz")
    ball = largest_ball(robot.ee_jacobian(Q_START), robot.gravity_torques(Q_START),
                        robot.limits.tau_min, robot.limits.tau_max, "exact")
    u = [f"{x:.12g}" for x in ball.direction]
    argv = ["onset", str(path), "--direction-vector", *u, "--profile", "ramp",
            "--bandwidth", "200", "--method", "static,linear", "--json"]
    assert main(argv) == 0
    body = json.loads(capsys.readouterr().out)
    static = body["predictions"][0]
    assert [p["method"] for p in body["predictions"]] == ["static", "linear"]
    np.testing.assert_allclose(static["onset_n"], ball.radius_n, rtol=1e-9)
    assert abs(body["measured"]["onset_n"] / ball.radius_n - 1.0) < 0.01
    assert static["joint"] == body["measured"]["joint"] and static["reliable"]
    assert main(argv[:-1]) == 0
    text = capsys.readouterr().out
    assert "measured onset" in text and "static" in text and "linear" in text


@pytest.mark.parametrize("argv, message", [
    (["--method", "static,exact"], "argument --method: unknown method 'exact'; valid methods: "
                                   "static, pinv, linear"),
    (["--profile", "step"], "argument --profile: invalid choice: 'step'"),
    (["--center", "2"], "--center 2 s lies outside the plan's 1 s"),
    (["--direction-vector", "0", "0", "0"], "force direction must be a finite nonzero vector"),
    (["--direction", "10", "--direction-vector", "0", "0", "1"], "not allowed with argument"),
    (["--width", "0"], "argument --width: must be a positive number"),
])
def test_cli_bad_input_is_one_line_and_exit_2(robot, tmp_path, capsys, argv, message):
    path = hold(robot, Q_START, 1.0).save(tmp_path / "hold.npz")
    assert main(["onset", str(path), *argv]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rfp-sim onset: error: ") and message in err[0]
    assert captured.out == ""


def test_cli_missing_plan_exits_2(tmp_path, capsys):
    assert main(["onset", str(tmp_path / "none.npz")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "none.npz" in err[0]
