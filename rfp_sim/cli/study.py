"""``rfp-sim study``: Monte Carlo disturbance studies (see :mod:`rfp_sim.study`).

Heavy imports (MuJoCo, the planners, Dask) happen inside :func:`_run`, not when the parser is
built. Errors in the options are one line ``rfp-sim study: error: ...`` and exit code 2.
"""

from __future__ import annotations

import argparse
import math
import sys
import types
from typing import NoReturn

from rfp_sim.disturbance.parameters import DISTURBANCES, KINDS
from rfp_sim.errors import RfpSimError
from rfp_sim.options import argtypes
from rfp_sim.options.scenario import add_controller_options

MAX_EPISODES = 1_000_000
MAX_SWEEP_VALUES = 100_000
#: Default of ``--max-tasks`` (:data:`rfp_sim.study.spec.MAX_TASKS`, repeated here so the parser
#: is built without importing the study machinery; a test checks they agree).
MAX_TASKS = 100_000
#: Default of ``--batch`` (:data:`rfp_sim.study.episode_batch.BATCH_SIZE`, repeated here for the
#: same reason; a test checks they agree).
BATCH_SIZE = 16
#: Largest ``--batch``: each episode of a batch holds its whole run's log in memory.
MAX_BATCH = 1024
#: Largest ``--max-tasks``: a billion tasks would need hundreds of gigabytes before starting.
MAX_TASKS_CAP = 1_000_000_000
EXIT_INTERRUPTED = 130


def _directory(text: str) -> str:
    """A study directory's name: not empty."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must name a directory, got {text!r}")
    return text


def key_value(text: str) -> tuple[str, float]:
    """``KEY=VALUE`` with a finite number."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    return key, argtypes.finite(value)


def sweep_axis(text: str) -> tuple[str, list[float]]:
    """``KEY=START:STOP:STEP`` (STOP excluded, as in ``range``) or ``KEY=V1,V2,...``."""
    key, sep, spec = text.partition("=")
    if not sep or not key or not spec:
        raise argparse.ArgumentTypeError(f"expected KEY=START:STOP:STEP or KEY=V1,V2,..., "
                                         f"got {text!r}")
    if ":" not in spec:
        return key, [argtypes.finite(v) for v in spec.split(",")]
    parts = spec.split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"sweep range must be START:STOP:STEP, got {spec!r}")
    start, stop, step = (argtypes.finite(p) for p in parts)
    if step == 0:
        raise argparse.ArgumentTypeError(f"sweep {key}: STEP must not be 0")
    count = math.ceil((stop - start) / step - 1e-9)
    if count <= 0:
        raise argparse.ArgumentTypeError(
            f"sweep {key}={spec} is empty (STOP is excluded; e.g. {key}=100:501:50 "
            "includes 500)")
    if count > MAX_SWEEP_VALUES:
        raise argparse.ArgumentTypeError(f"sweep {key}={spec} has {count} values; at most "
                                         f"{MAX_SWEEP_VALUES}")
    return key, [start + i * step for i in range(count)]


def _one_line_error(self: argparse.ArgumentParser, message: str) -> NoReturn:
    print(f"{self.prog}: error: {message}", file=sys.stderr)
    sys.exit(2)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "study", help="Monte Carlo of plans under seeded disturbances (local or Dask)",
        description="Run every plan under every disturbance setting and seed; write one row "
        "per episode (Parquet, CSV), a summary JSON and plots into --out. Re-running the same "
        "command resumes: only missing episodes run.")
    p.error = types.MethodType(_one_line_error, p)
    src = p.add_argument_group("plans (one or both)")
    src.add_argument("--traj", nargs="+", default=[], metavar="FILE", help="trajectory .npz files")
    src.add_argument("--objective", nargs="+", default=[], metavar="NAME",
                     help="objectives to plan (cached), e.g. gA gE")
    p.add_argument("--robot", default=None, help="robot (default kuka_lwr4)")
    p.add_argument("--payload", type=argtypes.non_negative, default=0.0, metavar="KG",
                   help="payload mass at the EE [kg] (default 0)")
    p.add_argument("--unknown-payload", action="store_true",
                   help="the controller's model leaves the payload out")
    add_controller_options(p)
    p.add_argument("--disturbance", required=True, metavar="NAME",
                   help=", ".join(DISTURBANCES))
    p.add_argument("--set", nargs="+", type=key_value, default=[], action="extend",
                   metavar="KEY=VALUE", help="fixed disturbance parameters, e.g. peak=300 "
                   "(checked against their bounds before the first episode); " + "; ".join(
                       f"{kind.name}: {', '.join(p.name for p in kind.parameters)}"
                       for kind in KINDS.values() if kind.parameters))
    p.add_argument("--sweep", nargs="+", type=sweep_axis, default=[], action="extend",
                   metavar="KEY=START:STOP:STEP",
                   help="sweep axes (STOP excluded) or KEY=V1,V2,...: a disturbance parameter "
                   "or payload_kg, bandwidth_rad_s, damping, max_err_ee_m, max_saturated_s")
    p.add_argument("--episodes", type=argtypes.count(MAX_EPISODES), default=1, metavar="N",
                   help="seeded episodes per plan and setting (default 1)")
    p.add_argument("--seed", type=argtypes.seed, default=0, help="root seed (default 0)")
    p.add_argument("--max-error", type=argtypes.positive, default=0.05, metavar="M",
                   help="failure: EE tracking error above this [m] (default 0.05)")
    p.add_argument("--max-saturated", type=argtypes.positive, default=0.1, metavar="S",
                   help="failure: a joint saturated this long in a row [s] (default 0.1)")
    p.add_argument("--measure-onset", action="store_true",
                   help="impulse rows also get the measured saturation onset of their push "
                        "(a bisection in MuJoCo per direction)")
    p.add_argument("--out", required=True, type=_directory, metavar="DIR",
                   help="study directory")
    p.add_argument("--max-tasks", type=argtypes.count(MAX_TASKS_CAP), default=MAX_TASKS,
                   metavar="N", help="refuse a study of more episodes than this (plans x sweep "
                   f"points x --episodes; default {MAX_TASKS:,}): each is built in memory "
                   "before the first runs")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=argtypes.count(1024), default=1, metavar="K",
                       help="local worker processes (default 1)")
    where.add_argument("--dask-local", type=argtypes.count(1024), metavar="K",
                       help="run on a new Dask LocalCluster of K workers")
    where.add_argument("--dask-scheduler", metavar="ADDR",
                       help="run on the Dask scheduler at ADDR (tcp://HOST:8786) or of a "
                       "scheduler file (dask scheduler --scheduler-file FILE); see "
                       "docs/studies.md")
    p.add_argument("--batch", type=argtypes.count(MAX_BATCH), default=BATCH_SIZE, metavar="B",
                   help="episodes of one plan and setting stepped together on the batched "
                   f"core, per worker task (default {BATCH_SIZE}); the rows do not depend on "
                   "it")
    p.add_argument("--dask-timeout", type=argtypes.positive, default=None, metavar="S",
                   help="seconds to wait for the Dask scheduler to answer (default "
                   "5; more for a slow or distant cluster)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no Dask log lines")
    p.add_argument("--no-cache", action="store_true", help="plan again even if cached")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from rfp_sim.process.interrupts import arrived
    from rfp_sim.study.run_study import StudyInterrupted, backend_for, execute, make_spec

    settings = {"payload_kg": args.payload, "unknown_payload": args.unknown_payload,
                "bandwidth_rad_s": args.bandwidth, "damping": args.damping,
                "integral": not args.no_integral, "max_err_ee_m": args.max_error,
                "max_saturated_s": args.max_saturated, "use_cache": not args.no_cache}
    if args.robot is not None:
        settings["robot"] = args.robot
    sweep, fixed = dict(args.sweep), dict(args.set)
    for option, pairs, mapping in (("--sweep", args.sweep, sweep), ("--set", args.set, fixed)):
        if len(mapping) != len(pairs):
            twice = next(k for i, (k, _) in enumerate(pairs) if k in dict(pairs[:i]))
            raise_error(f"{option}: {twice} is given twice")
    if args.dask_timeout is not None and args.dask_scheduler is None:
        raise_error("--dask-timeout: only with --dask-scheduler")
    dask = {} if args.dask_timeout is None else {"dask_timeout_s": args.dask_timeout}
    backend = backend_for(args.workers, args.dask_local, args.dask_scheduler, quiet=args.quiet,
                          batch_size=args.batch, **dask)
    backend.check()  # an unreachable scheduler fails in seconds, before any plan is made
    spec = make_spec(trajectories=args.traj, objectives=args.objective,
                     disturbance=args.disturbance, params=fixed, sweep=sweep,
                     episodes=args.episodes, seed=args.seed, max_tasks=args.max_tasks,
                     measure_onset=args.measure_onset, **settings)
    try:
        table = execute(spec, args.out, backend, quiet=args.quiet)
    except StudyInterrupted as stop:
        signum, word = arrived()
        print(f"rfp-sim study: {word}: {stop.finished} of {stop.total} episodes finished "
              f"and written to {args.out}; run the same command to resume", file=sys.stderr)
        return 128 + signum
    if not args.quiet:
        failed = sum(bool(x) for x in table.column("failed").to_pylist())
        print(f"{table.num_rows} episodes, {failed} failed; results in {args.out}",
              file=sys.stderr)
    return 0


def raise_error(message: str) -> NoReturn:
    raise RfpSimError(message)
