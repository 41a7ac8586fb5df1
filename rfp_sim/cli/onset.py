"""``rfp-sim onset PLAN``: the measured saturation onset of a push, beside each prediction.

For a push of the given direction and profile (the paper's Gaussian impulse, or a slow
raised-cosine ramp) peaking ``--center`` seconds after the plan's start, bisects in MuJoCo the
smallest peak [N] at which the tracking loop (computed torque, ``--bandwidth``/``--damping``,
with ∫e unless ``--no-integral``) commands a torque outside the limits
(:func:`rfp_sim.prediction.saturation_onset`, to 0.5 %), and prints it beside the predictions of
``--method`` (:func:`rfp_sim.prediction.OnsetPredictor`): each with its relative error, the
instant and joint it expects to saturate first, the predicted deflection at onset and its flag
(unreliable by the rules of :mod:`rfp_sim.prediction.validity`: a joint reaching its range
limit, a deflection over :data:`~rfp_sim.prediction.MAX_DEFLECTION_RAD`, the plant's torque at
the deflected state implying another onset, the zonotope promising more than the exact set).
Exit 0 whatever the numbers; 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING, Any

from rfp_sim.errors import RfpSimError
from rfp_sim.options import argtypes
from rfp_sim.options.scenario import add_direction_options, direction_arg

if TYPE_CHECKING:
    from rfp_sim.prediction import OnsetPrediction, PushProfile

PROFILES = ("impulse", "ramp")


def methods(text: str) -> tuple[str, ...]:
    """A comma-separated list of prediction methods, each one of
    :data:`rfp_sim.prediction.METHODS`."""
    from rfp_sim.prediction.predict import METHODS

    names = tuple(dict.fromkeys(part.strip() for part in text.split(",")))
    bad = [name for name in names if name not in METHODS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"unknown method {(bad or [text])[0]!r}; valid "
                                         f"methods: {', '.join(METHODS)}")
    return names


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("onset", help="measured saturation onset of a push (bisection in "
                                     "MuJoCo) beside the static, pinv and linear predictions")
    p.add_argument("file", metavar="PLAN", help="trajectory .npz")
    add_direction_options(p)
    p.add_argument("--profile", choices=PROFILES, default="impulse",
                   help="the paper's Gaussian impulse or a raised-cosine ramp up to the peak "
                        "and back (default impulse)")
    p.add_argument("--center", type=argtypes.finite, default=0.5, metavar="S",
                   help="the push's peak [s] from the plan's start (default 0.5)")
    p.add_argument("--width", type=argtypes.positive, default=0.02, metavar="S2",
                   help="impulse width w of exp(-(t - c)^2 / w) [s^2] (default 0.02)")
    p.add_argument("--rise", type=argtypes.positive, default=0.15, metavar="S",
                   help="ramp rise (and fall) time [s] (default 0.15)")
    p.add_argument("--method", type=methods, default=("static", "pinv", "linear"),
                   metavar="M[,M...]", help="predictions to print, from static, pinv, linear "
                                            "(default all)")
    p.add_argument("--bandwidth", type=argtypes.positive, default=50.0, metavar="RAD_S",
                   help="controller bandwidth [rad/s] (default 50)")
    p.add_argument("--damping", type=argtypes.positive, default=1.0,
                   help="damping ratio (default 1)")
    p.add_argument("--no-integral", action="store_true", help="computed torque without ∫e")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_onset)


def _push(args: argparse.Namespace) -> tuple[PushProfile, dict[str, Any]]:
    from rfp_sim.prediction import ImpulsePush, RampPush

    if args.profile == "ramp":
        return RampPush(rise_s=args.rise), {"profile": "ramp", "rise_s": args.rise}
    return ImpulsePush(args.width), {"profile": "impulse", "width_s2": args.width}


def _onset(args: argparse.Namespace) -> int:
    import numpy as np

    from rfp_sim.controllers import default_controller
    from rfp_sim.disturbance.profiles import resolve_direction
    from rfp_sim.plan.plant import robot_for_plan
    from rfp_sim.plan.trajectory import Trajectory
    from rfp_sim.prediction import OnsetPredictor, range_headroom, saturation_onset

    direction = direction_arg(args)
    try:
        unit = resolve_direction(direction)
    except RfpSimError as e:
        raise RfpSimError(f"--direction-vector: {e}") from e
    push, profile = _push(args)
    traj = Trajectory.load(args.file)
    robot = robot_for_plan(traj, source=args.file)
    traj.check_robot(robot, source=args.file)
    if not 0.0 <= args.center <= traj.duration:
        raise RfpSimError(f"--center {args.center:g} s lies outside the plan's "
                          f"{traj.duration:g} s: give the push's peak from the plan's start")
    t_s = float(traj.t[0] + args.center)
    controller = default_controller(robot, bandwidth_rad_s=args.bandwidth,
                                    damping=args.damping, integral=not args.no_integral)
    predictor = OnsetPredictor(robot, traj, controller, t_s, push=push)
    predictions = [predictor.predict(unit, method) for method in args.method]
    measured = saturation_onset(robot, traj, controller, unit, t_s, push=push)
    headroom = range_headroom(robot, traj)
    control = {"bandwidth_rad_s": args.bandwidth, "damping": args.damping,
               "integral": not args.no_integral}
    if args.json:
        from rfp_sim.process.files import json_ready

        print(json.dumps(json_ready({
            "file": args.file, "robot": robot.name, "objective": traj.meta.objective,
            "push": {**profile, "center_s": args.center}, "force_direction": unit,
            "controller": control,
            "measured": {"onset_n": measured.onset_n, "low_n": measured.onset_low_n,
                         "high_n": measured.onset_high_n,
                         "saturation_t_s": measured.saturation_t_s, "joint": measured.joint,
                         "diverged": measured.diverged, "simulations": measured.simulations},
            "predictions": [_record(p, measured.onset_n) for p in predictions],
            "range_headroom": headroom._asdict()}), allow_nan=False))
        return 0
    shape = f"impulse (w = {args.width:g} s²)" if args.profile == "impulse" else \
        f"ramp (rise {args.rise:g} s)"
    print(f"{args.file}: {traj.meta.objective} on {robot.name}, {shape} peaking at "
          f"{args.center:g} s along {(np.round(unit, 3) + 0.0).tolist()}; computed torque "
          f"{args.bandwidth:g} rad/s, ζ = {args.damping:g}"
          + ("" if args.no_integral else ", with ∫e"))
    hit = "diverged" if measured.diverged else \
        f"first saturation at t = {measured.saturation_t_s:.3f} s, joint {measured.joint}"
    print(f"measured onset {measured.onset_n:.1f} N (bisection in MuJoCo: "
          f"{measured.onset_low_n:.1f}–{measured.onset_high_n:.1f} N, "
          f"{measured.simulations} runs); {hit}")
    print("predictions (error = predicted / measured − 1; > 0 promises more than the loop "
          "holds):")
    print(f"{'method':<8}{'onset [N]':>11}{'error':>9}{'t [s]':>8}{'joint':>7}"
          f"{'deflection':>12}  flag")
    for p in predictions:
        v = p.validity
        flag = "ok" if p.reliable else f"unreliable: {v.reason}"
        print(f"{p.method:<8}{p.onset_n:11.1f}{100 * p.relative_error(measured.onset_n):+8.1f}%"
              f"{p.t_s:8.3f}{p.joint if p.joint is not None else '-':>7}"
              f"{v.deflection_rad:>8.3f} rad  {flag}")
    if headroom.joint is not None:
        print(f"plan's range headroom {headroom.headroom_rad:.3f} rad (joint {headroom.joint}, "
              f"{headroom.limit} limit, t = {headroom.t_s:.3f} s)")
    return 0


def _record(p: OnsetPrediction, measured_n: float) -> dict[str, Any]:
    v = p.validity
    return {"method": p.method, "onset_n": p.onset_n,
            "relative_error": p.relative_error(measured_n), "t_s": p.t_s, "joint": p.joint,
            "reliable": p.reliable, "reason": v.reason, "flags": list(v.flags),
            "deflected_onset_n": v.deflected_onset_n, "deflection_rad": v.deflection_rad,
            "deflection_joint": v.deflection_joint, "range_joint": v.range_joint,
            "range_t_s": v.range_t_s}
