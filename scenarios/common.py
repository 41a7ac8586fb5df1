"""Shared machinery of the scenarios: options, inputs, the run, the summary table, the outputs.

A scenario module defines ``NAME``, ``HELP``, ``add_options(parser)`` and
``make_disturbance(args, rng, duration_s) -> Disturbance``; :func:`run` does the rest, so
``python -m scenarios.<name>`` and ``rfp-sim scenario <name>`` behave the same. Exit codes:
0 success, 2 bad input (an :class:`~rfp_sim.errors.RfpSimError`), 3 the simulation diverged —
then the metrics (``"diverged": true``, steps completed) and the partial recording are still
written.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType

import numpy as np

from controllers import ComputedTorque, Controller, design_gains
from rfp_sim.errors import RfpSimError
from rfp_sim.fileio import write_json_atomic
from rfp_sim.models import DEFAULT_ROBOT
from rfp_sim.robot import Robot
from rfp_sim.sim import RunSummary, SimConfig, SimLog, simulate, summarize
from rfp_sim.trajectory import Trajectory

EXIT_DIVERGED = 3
PLAN_NODES, PLAN_DURATION_S = 10, 1.0
#: Plans made on the fly are tracked, so they use the transcription whose motion the
#: simulator reproduces with the planned torques (see :mod:`planners.transcription`), with a
#: small tie-break toward smooth motion (``PlanningProblem.smoothing``).
PLAN_INTEGRATOR, PLAN_SMOOTHING = "trapezoidal", 0.1


def add_common_options(p: argparse.ArgumentParser) -> None:
    src = p.add_mutually_exclusive_group()
    src.add_argument("--traj", metavar="FILE", help="planned trajectory .npz to track")
    src.add_argument("--objective", default=None,
                     help="plan on the fly with this objective (gA..gF; default gE)")
    p.add_argument("--robot", default=DEFAULT_ROBOT, help=f"robot (default {DEFAULT_ROBOT})")
    p.add_argument("--payload", type=float, default=0.0, metavar="KG",
                   help="payload mass at the EE [kg] (default 0)")
    p.add_argument("--unknown-payload", action="store_true",
                   help="the controller's model leaves the payload out")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--rrd", metavar="FILE", help="write a Rerun recording")
    p.add_argument("--metrics", metavar="FILE.json", help="write the summary as JSON")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated time [s] (default: the trajectory's)")
    p.add_argument("--bandwidth", type=float, default=50.0, metavar="RAD_S",
                   help="controller bandwidth [rad/s] (default 50)")
    p.add_argument("--damping", type=float, default=1.0, help="damping ratio (default 1)")
    p.add_argument("--no-integral", action="store_true", help="computed torque without ∫e")
    p.add_argument("--no-cache", action="store_true", help="plan again even if cached")


def add_direction_options(p: argparse.ArgumentParser) -> None:
    """``--direction DEG`` (the side a push comes from) or ``--direction-vector X Y Z``."""
    p.add_argument("--direction", type=float, default=0.0, metavar="DEG",
                   help="side the push comes from, about +z: 0 front, 90 left (default 0)")
    p.add_argument("--direction-vector", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="force direction as a vector (overrides --direction)")


def direction_arg(args: argparse.Namespace) -> float | list[float]:
    """The direction the options of :func:`add_direction_options` name: vector or angle."""
    return args.direction_vector if args.direction_vector else args.direction


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/rfp-sim/plans`` or ``~/.cache/rfp-sim/plans``."""
    root = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(root) / "rfp-sim" / "plans"


def plan_cached(robot: Robot, objective: str, *, use_cache: bool = True) -> Trajectory:
    """``planners.plan`` on the default task, reusing a plan cached under the same parameters."""
    import rfp_sim

    key = {"robot": robot.name, "source": robot.source, "objective": objective,
           "nodes": PLAN_NODES, "duration_s": PLAN_DURATION_S,
           "integrator": PLAN_INTEGRATOR, "smoothing": PLAN_SMOOTHING,
           "payload_kg": robot.payload.mass_kg if robot.payload else 0.0,
           "version": getattr(rfp_sim, "__version__", "0")}
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    path = cache_dir() / f"{robot.name}-{objective}-{digest}.npz"
    if use_cache and path.is_file():
        try:
            return Trajectory.load(path, robot=robot)
        except RfpSimError:
            path.unlink(missing_ok=True)  # a stale or broken cache entry: plan again
    try:
        from planners import plan
    except ImportError as e:
        raise RfpSimError("planners.plan is not available in this installation; "
                          "pass --traj FILE instead") from e
    traj = plan(robot, objective=objective, nodes=PLAN_NODES, duration_s=PLAN_DURATION_S,
                integrator=PLAN_INTEGRATOR, smoothing=PLAN_SMOOTHING)
    if use_cache:
        traj.save(path)
    return traj


def load_inputs(args: argparse.Namespace) -> tuple[Robot, Trajectory]:
    """The plant and the trajectory to track (from ``--traj`` or planned)."""
    if not (np.isfinite(args.payload) and args.payload >= 0):
        raise RfpSimError(f"--payload must be a non-negative mass in kg, got {args.payload}")
    robot = Robot.load(args.robot, payload=args.payload)
    if args.traj:
        traj = Trajectory.load(args.traj, robot=robot)
        if traj.failed:
            print(f"warning: {args.traj} is marked failed by its planner", file=sys.stderr)
        return robot, traj
    return robot, plan_cached(robot, args.objective or "gE", use_cache=not args.no_cache)


def make_controller(args: argparse.Namespace, robot: Robot) -> Controller:
    """Computed torque (with ∫e unless ``--no-integral``) on the plant or payload-free model."""
    model = Robot.load(args.robot, payload=None) if args.unknown_payload else robot
    gains = design_gains(args.bandwidth, args.damping, robot.nq, integral=not args.no_integral)
    return ComputedTorque(model, gains)


def _cell(value: object) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def summary_rows(s: RunSummary) -> list[tuple[str, object]]:
    rows: list[tuple[str, object]] = [
        ("steps completed", f"{s.steps_completed}/{s.steps_planned}"),
        ("diverged", s.diverged),
        ("max joint error [rad]", s.max_err_joint_rad),
        ("RMS joint error [rad]", s.rms_err_joint_rad),
        ("max EE error [mm]", None if s.max_err_ee_m is None else 1e3 * s.max_err_ee_m),
        ("RMS EE error [mm]", None if s.rms_err_ee_m is None else 1e3 * s.rms_err_ee_m),
    ]
    rows += [(f"saturated % joint {i + 1}", pct) for i, pct in enumerate(s.saturated_pct)]
    rows += [("min margin exact [N]", s.min_margin_exact_n),
             ("min margin pinv [N]", s.min_margin_pinv_n),
             ("max |f_ext| [N]", s.max_f_ext_n),
             ("impulse [N s]", s.impulse_ns),
             ("time outside exact set [s]", s.time_outside_exact_s)]
    return rows


def format_table(summaries: Mapping[str, RunSummary]) -> str:
    """Metrics as rows, runs as columns."""
    names = list(summaries)
    rows = {name: summary_rows(s) for name, s in summaries.items()}
    labels = [label for label, _ in rows[names[0]]]
    width = max(len(x) for x in labels)
    cols = [max(12, len(n)) for n in names]
    lines = [" " * width + "  " + "  ".join(f"{n:>{c}}" for n, c in zip(names, cols, strict=True))]
    for i, label in enumerate(labels):
        cells = "  ".join(f"{_cell(rows[n][i][1]):>{c}}" for n, c in zip(names, cols, strict=True))
        lines.append(f"{label:<{width}}  {cells}")
    return "\n".join(lines)


def _json_ready(obj: object) -> object:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_ready(v) for v in obj]
    return obj


def write_outputs(args: argparse.Namespace, robot: Robot,
                  runs: Sequence[tuple[str, SimLog, Trajectory]], context: dict) -> int:
    """Print the table, write metrics and recording, report divergence; the exit code."""
    from rfp_sim.recording import RunRecord, write_recording

    summaries = {name: summarize(log) for name, log, _ in runs}
    print(format_table(summaries))
    if args.metrics:
        if len(runs) == 1:
            body = {**context, **summaries[runs[0][0]].to_dict()}
        else:
            body = {**context, "runs": {n: s.to_dict() for n, s in summaries.items()}}
        write_json_atomic(args.metrics, _json_ready(body))
    if args.rrd:
        write_recording(args.rrd, robot, [RunRecord(n, log, tr) for n, log, tr in runs])
    diverged = [(n, log) for n, log, _ in runs if log.diverged]
    for name, log in diverged:
        files = ", ".join(x for x in (args.metrics, args.rrd) if x)
        kept = (f"partial results written to {files}, marked diverged" if files else
                "the summary above covers the steps before it; --metrics/--rrd write them")
        print(f"error: run {name!r} diverged at t = {log.duration_s:.3f} s after "
              f"{log.steps_completed} of {log.steps_planned} steps: {log.divergence_reason}; "
              f"{kept}", file=sys.stderr)
    return EXIT_DIVERGED if diverged else 0


def run(args: argparse.Namespace, scenario: ModuleType) -> int:
    """Load or plan, simulate under the scenario's disturbance, report."""
    robot, traj = load_inputs(args)
    controller = make_controller(args, robot)
    config = SimConfig(duration_s=args.duration)
    rng = np.random.default_rng(args.seed)
    duration = args.duration if args.duration is not None else traj.duration
    disturbance = scenario.make_disturbance(args, rng, duration)
    log = simulate(robot, traj, controller, disturbance, config)
    context = {"scenario": scenario.NAME, "robot": robot.name, "payload_kg": args.payload,
               "trajectory": args.traj or f"planned:{args.objective or 'gE'}",
               "objective": traj.meta.objective, "seed": args.seed}
    return write_outputs(args, robot, [(scenario.NAME, log, traj)], context)


def build_parser(scenario: ModuleType, parser: argparse.ArgumentParser | None = None
                 ) -> argparse.ArgumentParser:
    p = parser or argparse.ArgumentParser(prog=f"python -m scenarios.{scenario.NAME}",
                                          description=scenario.HELP)
    add_common_options(p)
    scenario.add_options(p)
    return p


def main(scenario: ModuleType, argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m scenarios.<name>``."""
    args = build_parser(scenario).parse_args(argv)
    try:
        return run(args, scenario)
    except RfpSimError as e:
        print(f"{scenario.NAME}: error: {e}", file=sys.stderr)
        return 2
