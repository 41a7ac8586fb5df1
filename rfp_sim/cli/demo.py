"""``rfp-sim demo``: plan g_A and g_E on the default arm, push both with the paper's impulse.

Plans (or reuses the plans in the plan cache, :mod:`rfp_sim.planners.cache`) torque minimisation g_A
and the residual-force-polytope ball g_E (N = 10, T = 1 s) on ``kuka_lwr4``, tracks each in
MuJoCo under the 350 N impulse of §7.3, writes ``demo.rrd`` (both runs side by side) and prints
the two runs' summaries next to each other with each run's verdict, then the headline
(:mod:`rfp_sim.cli.demo_verdict`): what the simulation did to each plan, the prediction beside
it, and the range of peaks over which the simulation shows g_A saturating and g_E not (by
bisection in MuJoCo); then the same impulse from each side of the robot (0°, 90°, 180°, 270°;
not recorded): share of steps with a saturated joint, time outside the exact admissible set
and the verdict.

The default push direction comes from a rule applied to the current plans
(:func:`rfp_sim.plan.demo_push.demo_push`: the direction of the largest gap between the two
plans' static directional margins at the impulse's peak time), never from a claim it should
make hold; ``--direction`` / ``--direction-vector`` push elsewhere.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from rfp_sim.model.compose import DEFAULT_ROBOT
from rfp_sim.options import argtypes
from rfp_sim.options.disturbance import add_disturbance_options, disturbance_params
from rfp_sim.options.scenario import add_recording_options
from rfp_sim.process.files import check_outputs

if TYPE_CHECKING:
    import numpy as np

    from rfp_sim.model.robot import Robot
    from rfp_sim.plan.trajectory import Trajectory
    from rfp_sim.prediction import OnsetPrediction
    from rfp_sim.sim import RunSummary, SimLog

DEMO_OBJECTIVES = ("gA", "gE")
SIDES_DEG = (0.0, 90.0, 180.0, 270.0)
#: The impulse's parameters the demo takes as options (the table's bounds and messages).
_PUSH_OPTIONS = ("peak", "direction")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="plan gA and gE, push both with the paper's impulse, "
                                    "write demo.rrd and compare")
    p.add_argument("--robot", default=DEFAULT_ROBOT, help=f"robot (default {DEFAULT_ROBOT})")
    p.add_argument("--payload", type=argtypes.non_negative, default=0.0, metavar="KG",
                   help="payload mass at the EE [kg] (default 0)")
    add_disturbance_options(p, "impulse", only=_PUSH_OPTIONS,
                            shown_defaults={"direction": "the demo's rule: the direction of the "
                                                   "largest gap between the plans' static "
                                                   "margins at the push's peak"})
    p.add_argument("--rrd", default="demo.rrd", metavar="FILE", help="(default demo.rrd)")
    add_recording_options(p)
    p.add_argument("--metrics", metavar="FILE.json", help="write both summaries as JSON")
    p.add_argument("--no-cache", action="store_true", help="plan again even if cached")
    p.set_defaults(func=_demo)


def _demo(args: argparse.Namespace) -> int:
    from rfp_sim.planners.tracking import tracking_plan
    from rfp_sim.cli.demo_verdict import headline, simulated_onset
    from rfp_sim.disturbance.profiles import Impulse, resolve_direction
    from rfp_sim.experiment.outputs import Run, write_outputs
    from rfp_sim.model.robot import Robot
    from rfp_sim.options.scenario import recording_options
    from rfp_sim.sim.verdict import judge

    check_outputs({"--rrd": args.rrd, "--metrics": args.metrics}, {"--robot": args.robot})
    robot = Robot.load(args.robot, payload=args.payload)
    plans = {}
    for objective in DEMO_OBJECTIVES:
        print(f"planning {objective} on {robot.name} ...", flush=True)
        plans[objective] = tracking_plan(robot, objective, use_cache=not args.no_cache)
    direction = _direction(args, robot, plans)
    runs = [Run(name, _push(robot, traj, direction, args.peak), traj)
            for name, traj in plans.items()]
    u = resolve_direction(direction)
    impulse = Impulse()
    print("bisecting the simulated saturation onsets ...", flush=True)
    onsets = {name: simulated_onset(robot, traj, u, impulse.center_s, impulse.width_s2)
              for name, traj in plans.items()}
    context = {"scenario": "demo", "robot": robot.name, "payload_kg": args.payload,
               "impulse_peak_n": args.peak,
               "direction": direction if isinstance(direction, float) else list(direction),
               "simulated_onset_n": {name: o.onset_n if o.found else None
                                     for name, o in onsets.items()}}
    code = write_outputs(robot, runs, context, metrics=args.metrics, rrd=args.rrd,
                         recording=recording_options(args))
    verdicts = {run.name: judge(run.log, robot.limits.q_min, robot.limits.q_max)
                for run in runs}
    print(headline(args.peak, u, verdicts, _margins(robot, plans, u), onsets))
    print(_sides_table(robot, plans, args.peak))
    print(f"wrote {args.rrd} — open it with: rerun {args.rrd}")
    return code


def _direction(args: argparse.Namespace, robot: Robot,
               plans: dict[str, Trajectory]) -> float | tuple[float, ...]:
    """The push's direction: the vector or the side [deg] given, else the demo's rule
    (:func:`~rfp_sim.plan.demo_push.demo_push`) on the plans, printed with its margins."""
    if args.direction is None and args.direction_vector is None:
        from rfp_sim.plan.demo_push import demo_push

        rule = demo_push(robot, plans[DEMO_OBJECTIVES[0]], plans[DEMO_OBJECTIVES[1]])
        u = tuple(float(x) for x in rule.direction_world)
        print(f"push direction by the demo's rule (the largest gap between the plans' static "
              f"margins at t = {rule.peak_time_s:g} s): ({', '.join(f'{x:.2f}' for x in u)}), "
              f"{DEMO_OBJECTIVES[0]} {rule.margin_a_n:.0f} N, {DEMO_OBJECTIVES[1]} "
              f"{rule.margin_e_n:.0f} N", flush=True)
        return u
    direction = disturbance_params(args, "impulse", only=_PUSH_OPTIONS)["direction"]
    return direction if isinstance(direction, tuple) else float(direction)


def _push(robot: Robot, traj: Trajectory, direction: float | tuple[float, ...],
          peak_n: float) -> SimLog:
    """Track ``traj`` with the default controller under the impulse along ``direction``."""
    from rfp_sim.controllers import default_controller
    from rfp_sim.disturbance.profiles import Impulse
    from rfp_sim.sim import SimConfig, simulate

    return simulate(robot, traj, default_controller(robot), Impulse(direction, peak_n),
                    SimConfig())


def _margins(robot: Robot, plans: dict[str, Trajectory],
             u: np.ndarray) -> dict[str, OnsetPrediction]:
    """Each plan's static prediction of its onset under the impulse along ``u``: the exact
    directional margin over the push at the reference [N] (:mod:`rfp_sim.prediction`), with
    its validity flag."""
    from rfp_sim.controllers import default_controller
    from rfp_sim.disturbance.profiles import Impulse
    from rfp_sim.prediction import ImpulsePush, predict_onset

    center = Impulse().center_s
    return {name: predict_onset(robot, traj, default_controller(robot), u,
                                float(traj.t[0]) + center, push=ImpulsePush(), method="static")
            for name, traj in plans.items()}


def _sides_table(robot: Robot, plans: dict[str, Trajectory], peak_n: float) -> str:
    """The impulse from each side: % steps saturated, time outside the admissible set [s] and
    the simulated verdict (:mod:`rfp_sim.sim.verdict`)."""
    from rfp_sim.sim import summarize
    from rfp_sim.sim.verdict import judge

    width = 32
    lines = [f"\n{peak_n:g} N impulse from each side: % of steps with a saturated joint, "
             "time outside the exact admissible set [s], simulated verdict",
             f"{'from':<8}" + "".join(f"{name:>{width}}" for name in plans)]
    for side in SIDES_DEG:
        logs: list[SimLog] = [_push(robot, traj, side, peak_n) for traj in plans.values()]
        cells = []
        for log in logs:
            s: RunSummary = summarize(log)
            verdict = judge(log, robot.limits.q_min, robot.limits.q_max).outcome
            cells.append(f"{s.saturated_any_pct:5.1f}% {s.time_outside_exact_s:6.3f} s "
                         f"{_SHORT[verdict]:>9}")
        lines.append(f"{side:5.0f}°  " + "".join(f"{c:>{width}}" for c in cells))
    return "\n".join(lines)


#: The verdicts in a table cell.
_SHORT = {"resisted": "resisted", "saturated, held its path": "held", "failed": "failed",
          "diverged": "diverged"}
