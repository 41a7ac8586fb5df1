"""``rfp-sim robots`` and ``rfp-sim info``: what models there are and what they hold.

Heavy layers are imported inside the command's function, not with this module, so ``rfp-sim
--help`` and a bad option answer at once (``benchmarks/startup.py``).
"""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

import numpy as np

from rfp_sim.model.compose import DEFAULT_ROBOT, bundled_robots
from rfp_sim.options import argtypes

if TYPE_CHECKING:
    from rfp_sim.model.robot import Robot


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robots", help="list the bundled robot models")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_robots)

    p = sub.add_parser("info", help="joint names, limits, mass and EE position of a model")
    p.add_argument("--robot", default=DEFAULT_ROBOT,
                   help=f"bundled name or MJCF path (default {DEFAULT_ROBOT})")
    p.add_argument("--ee-site", default="ee", help="name of the end-effector site")
    p.add_argument("--payload", type=argtypes.non_negative, default=0.0, metavar="KG",
                   help="mass of a cylinder fixed at the EE [kg] (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_info)


def _robots(args: argparse.Namespace) -> int:
    from rfp_sim.model.variants import bundled_variant

    rows = []
    for name in bundled_robots():
        variant = bundled_variant(name)
        rows.append({"name": name, "default": name == DEFAULT_ROBOT,
                     "variant_of": variant.base if variant else None,
                     "summary": variant.summary if variant else None})
    if args.json:
        print(json.dumps({"robots": rows}))
        return 0
    for row in rows:
        marker = " (default)" if row["default"] else ""
        if row["variant_of"]:
            marker = f" (variant of {row['variant_of']}: {row['summary']})"
        print(f"{row['name']}{marker}")
    return 0


def robot_info(robot: Robot) -> dict:
    """The facts ``rfp-sim info`` prints, as a JSON-ready dict."""
    lim = robot.limits
    from rfp_sim.model.variants import bundled_variant

    variant = bundled_variant(robot.source)
    return {
        "robot": robot.name,
        "source": robot.source,
        "variant_of": variant.base if variant else None,
        "nq": robot.nq,
        "joint_names": list(robot.joint_names),
        "tau_max": lim.tau_max.tolist(),
        "tau_min": lim.tau_min.tolist(),
        "q_min": lim.q_min.tolist(),
        "q_max": lim.q_max.tolist(),
        "v_max": [float(x) if np.isfinite(x) else None for x in lim.v_max],
        "mass_kg": robot.mass_kg,
        "payload_kg": robot.payload.mass_kg if robot.payload else 0.0,
        "ee_position": robot.ee_position(np.zeros(robot.nq)).tolist(),
        "task_axes": list(robot.task_axes),
    }


def _info(args: argparse.Namespace) -> int:
    from rfp_sim.model.robot import Robot

    robot = Robot.load(args.robot, ee_site=args.ee_site, payload_kg=args.payload)
    info = robot_info(robot)
    if args.json:
        print(json.dumps(info))
        return 0
    origin = f"variant of {info['variant_of']}" if info["variant_of"] else robot.source
    print(f"robot      {info['robot']}  ({origin})")
    print(f"mass       {info['mass_kg']:.3f} kg (payload {info['payload_kg']:.3f} kg)")
    print(f"EE at q=0  {np.round(info['ee_position'], 4).tolist()} m")
    print(f"{'joint':<10} {'q_min °':>9} {'q_max °':>9} {'v_max °/s':>10} "
          f"{'tau_min':>9} {'tau_max':>9}")
    lim = robot.limits
    for i, name in enumerate(robot.joint_names):
        print(f"{name:<10} {np.rad2deg(lim.q_min[i]):9.1f} {np.rad2deg(lim.q_max[i]):9.1f} "
              f"{np.rad2deg(lim.v_max[i]):10.1f} {lim.tau_min[i]:9.1f} {lim.tau_max[i]:9.1f}")
    return 0
