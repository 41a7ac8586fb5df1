"""``rfp-sim demo``: plan g_A and g_E on the default arm, push both with the paper's impulse.

Plans (or reuses the plans in the plan cache, :mod:`planners.cache`) torque minimisation g_A
and the residual-force-polytope ball g_E (N = 10, T = 1 s) on ``kuka_lwr4``, tracks each in
MuJoCo under the 350 N impulse of §7.3, writes ``demo.rrd`` (both runs side by side) and prints
the two runs' summaries next to each other, each plan's exact directional margin over the push
(which plan can resist it), then the same impulse from each side of the robot (0°, 90°, 180°,
270°; not recorded): share of steps with a saturated joint and time outside the exact
admissible set.

The default push is along :data:`~rfp_sim.reproduce.claims.DEMO_PUSH_VECTOR` (from behind and
below), the direction ``rfp-sim reproduce`` checks g_A cannot resist and g_E can;
``--direction`` / ``--direction-vector`` push elsewhere.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from rfp_sim.model.compose import DEFAULT_ROBOT
from rfp_sim.options import argtypes
from rfp_sim.options.disturbance import add_disturbance_options, disturbance_params
from rfp_sim.options.scenario import add_recording_options
from rfp_sim.process.files import check_outputs
from rfp_sim.reproduce.claims import DEMO_PUSH_VECTOR

if TYPE_CHECKING:
    from rfp_sim.model.robot import Robot
    from rfp_sim.plan.trajectory import Trajectory
    from rfp_sim.sim import RunSummary, SimLog

DEMO_OBJECTIVES = ("gA", "gE")
SIDES_DEG = (0.0, 90.0, 180.0, 270.0)
#: The impulse's parameters the demo takes as options (the table's bounds and messages).
_PUSH_OPTIONS = ("peak", "direction")
_PUSH_DEFAULTS = {"direction": DEMO_PUSH_VECTOR}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="plan gA and gE, push both with the paper's impulse, "
                                    "write demo.rrd and compare")
    p.add_argument("--robot", default=DEFAULT_ROBOT, help=f"robot (default {DEFAULT_ROBOT})")
    p.add_argument("--payload", type=argtypes.non_negative, default=0.0, metavar="KG",
                   help="payload mass at the EE [kg] (default 0)")
    add_disturbance_options(p, "impulse", only=_PUSH_OPTIONS, defaults=_PUSH_DEFAULTS,
                            notes={"direction": "the default vector pushes from behind and "
                                                "below: gA cannot resist it, gE can"})
    p.add_argument("--rrd", default="demo.rrd", metavar="FILE", help="(default demo.rrd)")
    add_recording_options(p)
    p.add_argument("--metrics", metavar="FILE.json", help="write both summaries as JSON")
    p.add_argument("--no-cache", action="store_true", help="plan again even if cached")
    p.set_defaults(func=_demo)


def _demo(args: argparse.Namespace) -> int:
    from planners.tracking import tracking_plan
    from rfp_sim.experiment.outputs import Run, write_outputs
    from rfp_sim.model.robot import Robot
    from rfp_sim.options.scenario import recording_options

    check_outputs({"--rrd": args.rrd, "--metrics": args.metrics}, {"--robot": args.robot})
    robot = Robot.load(args.robot, payload=args.payload)
    direction = _direction(args)
    runs, plans = [], {}
    for objective in DEMO_OBJECTIVES:
        print(f"planning {objective} on {robot.name} ...", flush=True)
        traj = plans[objective] = tracking_plan(robot, objective, use_cache=not args.no_cache)
        runs.append(Run(objective, _push(robot, traj, direction, args.peak), traj))
    context = {"scenario": "demo", "robot": robot.name, "payload_kg": args.payload,
               "impulse_peak_n": args.peak,
               "direction": direction if isinstance(direction, float) else list(direction)}
    code = write_outputs(robot, runs, context, metrics=args.metrics, rrd=args.rrd,
                         recording=recording_options(args))
    print(_who_resists(robot, plans, direction, args.peak))
    print(_sides_table(robot, plans, args.peak))
    print(f"wrote {args.rrd} — open it with: rerun {args.rrd}")
    return code


def _direction(args: argparse.Namespace) -> float | tuple[float, ...]:
    """The push's direction: the vector, the side [deg], or the demo's default vector."""
    direction = disturbance_params(args, "impulse", only=_PUSH_OPTIONS,
                                   defaults=_PUSH_DEFAULTS)["direction"]
    return direction if isinstance(direction, tuple) else float(direction)


def _push(robot: Robot, traj: Trajectory, direction: float | tuple[float, ...],
          peak_n: float) -> SimLog:
    """Track ``traj`` with the default controller under the impulse along ``direction``."""
    from controllers import default_controller
    from rfp_sim.disturbance.profiles import Impulse
    from rfp_sim.sim import SimConfig, simulate

    return simulate(robot, traj, default_controller(robot), Impulse(direction, peak_n),
                    SimConfig())


def _who_resists(robot: Robot, plans: dict[str, Trajectory],
                 direction: float | tuple[float, ...], peak_n: float) -> str:
    """Each plan's exact directional margin over the impulse [N] and which plans resist it."""
    from controllers import default_controller
    from rfp_sim.disturbance.profiles import Impulse, resolve_direction
    from rfp_sim.prediction import ImpulsePush, predict_onset

    u = resolve_direction(direction)
    center = Impulse().center_s
    margin = {name: predict_onset(robot, traj, default_controller(robot), u,
                                  float(traj.t[0]) + center, push=ImpulsePush()).onset_n
              for name, traj in plans.items()}
    can = [name for name, m in margin.items() if m >= peak_n]
    cannot = [name for name in margin if name not in can]
    says = "; ".join(part for part in (f"{', '.join(cannot)} cannot resist it" if cannot else "",
                                       f"{', '.join(can)} can" if can else "") if part)
    return (f"\n{peak_n:g} N impulse along ({', '.join(f'{x:.2f}' for x in u)}): exact margin "
            "over the push " + ", ".join(f"{n} {m:.0f} N" for n, m in margin.items())
            + f" -> {says}")


def _sides_table(robot: Robot, plans: dict[str, Trajectory], peak_n: float) -> str:
    """The impulse from each side: % steps saturated / time outside the admissible set [s]."""
    from rfp_sim.sim import summarize

    lines = [f"\n{peak_n:g} N impulse from each side: % of steps with a saturated joint, "
             "time outside the exact admissible set [s]",
             f"{'from':<14}" + "".join(f"{name:>20}" for name in plans)]
    for side in SIDES_DEG:
        summaries: list[RunSummary] = [summarize(_push(robot, traj, side, peak_n))
                                       for traj in plans.values()]
        cells = [f"{s.saturated_any_pct:9.1f}% {s.time_outside_exact_s:7.3f} s"
                 for s in summaries]
        lines.append(f"{side:5.0f}°{'':8}" + "".join(f"{c:>20}" for c in cells))
    return "\n".join(lines)
