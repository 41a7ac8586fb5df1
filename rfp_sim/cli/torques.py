"""``rfp-sim torques PLAN``: the paper's static check (eq. 2) of a plan under a force profile.

Prints, per node and joint, τ_k − J_kᵀ f(t_k) normalised by the torque limits (±1 on them; see
:mod:`rfp_sim.plan.static_torques`), the peak per joint and the nodes and joints that exceed the
limits. The force profile is the paper's impulse (default: 350 N centred at 0.5 s, width
0.02 s²) or a constant force; its direction is a side (``--direction DEG``, the side the push
comes from) or a vector (``--direction-vector X Y Z``, the force itself). Exit 0 whether or not
the limits are exceeded; 2 for bad input.

Heavy layers are imported inside the command's function, not with this module, so ``rfp-sim
--help`` and a bad option answer at once (``benchmarks/startup.py``).
"""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

from rfp_sim.errors import RfpSimError
from rfp_sim.options import argtypes
from rfp_sim.options.scenario import add_direction_options, direction_arg

if TYPE_CHECKING:
    import numpy as np

    from rfp_sim.disturbance.profiles import Disturbance


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("torques", help="static joint torques of a plan under a force (eq. 2)")
    p.add_argument("file", metavar="PLAN", help="trajectory .npz")
    profile = p.add_mutually_exclusive_group()
    profile.add_argument("--impulse", type=argtypes.force_n, default=None, metavar="PEAK_N",
                         help="Gaussian impulse of this peak [N] (the default profile, 350 N)")
    profile.add_argument("--constant", type=argtypes.force_n, default=None, metavar="N",
                         help="a constant force of this magnitude [N] at every node")
    p.add_argument("--center", type=argtypes.finite, default=0.5, metavar="S",
                   help="impulse centre [s] from the plan's start (default 0.5)")
    p.add_argument("--width", type=argtypes.positive, default=0.02, metavar="S2",
                   help="impulse width w of exp(-(t - c)^2 / w) [s^2] (default 0.02)")
    add_direction_options(p)
    p.add_argument("--robot", default=None, metavar="NAME_OR_PATH",
                   help="evaluate on this model instead of the one the plan names (warns)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_torques)


def _disturbance(args: argparse.Namespace) -> tuple[Disturbance, np.ndarray, dict]:
    """The force profile of the options, its unit direction (3,) and a description."""
    from rfp_sim.disturbance.profiles import Constant, Impulse, resolve_direction

    direction = direction_arg(args)
    try:
        unit = resolve_direction(direction)
    except RfpSimError as e:
        raise RfpSimError(f"--direction-vector: {e}") from e
    if args.constant is not None:
        magnitude = args.constant
        return Constant(unit, magnitude), unit, {"profile": "constant", "magnitude_n": magnitude}
    peak = 350.0 if args.impulse is None else args.impulse
    center, width = args.center, args.width
    impulse = Impulse(unit, peak, center, width)
    return impulse, unit, {"profile": "impulse", "peak_n": peak, "center_s": center,
                     "width_s2": width, "impulse_ns": impulse.impulse_ns}


def _torques(args: argparse.Namespace) -> int:
    import numpy as np

    from rfp_sim.plan.plant import robot_for_plan
    from rfp_sim.plan.static_torques import static_torques
    from rfp_sim.plan.trajectory import Trajectory

    disturbance, unit, profile = _disturbance(args)
    traj = Trajectory.load(args.file)
    robot = robot_for_plan(traj, robot=args.robot, source=args.file)
    if args.robot is not None:
        traj = traj.retarget(robot)
    traj.check_robot(robot, source=args.file)
    if args.constant is None and not 0.0 <= args.center <= traj.duration:
        raise RfpSimError(f"--center {args.center:g} s lies outside the plan's {traj.duration:g} "
                          "s: give the impulse's centre from the plan's start")
    check = static_torques(traj, robot, disturbance)
    if args.json:
        print(json.dumps({
            "file": args.file, "robot": robot.name, "objective": traj.meta.objective,
            "payload_kg": traj.meta.payload_kg, **profile,
            "force_direction": np.asarray(unit).tolist(),
            "joint_names": list(robot.joint_names),
            "tau_min_nm": robot.limits.tau_min.tolist(),
            "tau_max_nm": robot.limits.tau_max.tolist(),
            "t": check.t.tolist(), "force_world_n": check.force_world_n.tolist(),
            "tau_nm": check.tau_nm.tolist(), "ratio": check.ratio.tolist(),
            "peak_ratio": check.peak_ratio.tolist(), "within_limits": check.within_limits,
            "violations": [{"node": k + 1, "joint": i + 1, "ratio": float(check.ratio[k, i])}
                           for k, i in check.violations()]}))
        return 0
    n = robot.nq
    shown = "impulse of peak {peak_n:g} N at {center_s:g} s (w = {width_s2:g} s²)" \
        if profile["profile"] == "impulse" else "constant {magnitude_n:g} N"
    print(f"{args.file}: {traj.meta.objective} on {robot.name}, {shown.format(**profile)}"
          f" along {(np.round(unit, 3) + 0.0).tolist()}")
    print("(τ_k − J_kᵀ f(t_k)) / limit per joint; * marks a node outside the limits")
    head = "".join(f"{'j' + str(i + 1):>8}" for i in range(n))
    print(f"{'node':>4} {'t [s]':>7} {'|f| [N]':>8}{head}")
    for k in range(traj.num_nodes):
        cells = "".join(f"{check.ratio[k, i]:7.3f}{'*' if check.exceeds[k, i] else ' '}"
                        for i in range(n))
        print(f"{k + 1:4d} {check.t[k]:7.3f} {np.linalg.norm(check.force_world_n[k]):8.2f}"
              f"{cells}")
    print(f"{'peak':>4} {'':>7} {'':>8}" + "".join(f"{r:7.3f} " for r in check.peak_ratio))
    if check.within_limits:
        print("within the torque limits at every node")
        return 0
    bad = check.violations()
    nodes = sorted({k + 1 for k, _ in bad})
    joints = sorted({i + 1 for _, i in bad})
    print(f"exceeds the torque limits at {len(nodes)} of {traj.num_nodes} nodes "
          f"({', '.join(map(str, nodes))}), joints {', '.join(map(str, joints))}")
    return 0
