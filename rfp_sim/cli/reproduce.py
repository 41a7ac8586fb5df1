"""``rfp-sim reproduce --out DIR``: the paper's experiments and the margins checked against
physics, as one report (:mod:`rfp_sim.reproduce`).

Writes ``DIR/README.md`` (a one-page summary of the claims, then tables, figures, verdicts),
the PNG figures, ``DIR/<table>.csv`` and ``DIR/results.json``. ``--sections 7.1,fig8`` runs
only those parts (the paper's section, table or figure names, or the report's section keys).
Plans and solve timings go through the plan cache, so a re-run and the other sections reuse
them. Heavy imports happen inside the command. Bad options, an unknown section or robot or an
unwritable folder end in one line and exit code 2 before any work.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from rfp_sim.errors import RfpSimError
from rfp_sim.model.compose import DEFAULT_ROBOT
from rfp_sim.options import argtypes

#: Largest ``--workers``.
MAX_WORKERS = 64


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="reproduce the paper's experiments and check the "
                                         "margins against the closed loop, as one report")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="report folder (created; README.md, figures, CSV, results.json)")
    p.add_argument("--quick", action="store_true",
                   help="fewer intervals, objectives, directions and instants (CI); every "
                        "verdict line says that N differs")
    p.add_argument("--sections", metavar="NAMES", type=_section_names, default=None,
                   help="comma-separated parts to run, e.g. 7.1,fig8 (default: all; "
                        "`--sections help` lists the names)")
    p.add_argument("--robot", default=DEFAULT_ROBOT,
                   help=f"bundled robot or MJCF path (default {DEFAULT_ROBOT})")
    p.add_argument("--workers", type=argtypes.count(MAX_WORKERS), default=1, metavar="K",
                   help="processes for the margin validation's bisections (default 1)")
    p.add_argument("--no-cache", action="store_true", help="plan again even if cached")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_reproduce)


def _section_names(text: str) -> tuple[str, ...]:
    """``--sections`` value: the section keys it names (unknown names listed in the error)."""
    from rfp_sim.reproduce.report import select_sections

    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError("empty; name at least one section, e.g. 7.1,fig8")
    try:
        return select_sections(names)
    except RfpSimError as e:
        raise argparse.ArgumentTypeError(str(e).removeprefix("--sections: ")) from e


def _check_out_dir(out: Path) -> None:
    """The folder is (or can be made) a directory we can write into, before any work."""
    from rfp_sim.process.files import check_outputs

    if out.exists() and not out.is_dir():
        raise RfpSimError(f"--out {out}: exists and is not a directory; name a folder")
    check_outputs({"--out": out / "README.md"})
    if out.is_dir() and not os.access(out, os.W_OK | os.X_OK):
        raise RfpSimError(f"--out {out}: folder is not writable")


def _reproduce(args: argparse.Namespace) -> int:
    from rfp_sim.model.robot import cached_robot
    from rfp_sim.reproduce.plans import settings
    from rfp_sim.reproduce.report import ordered_verdicts, run_report
    from rfp_sim.reproduce.section import Context

    out = Path(args.out)
    if not args.out.strip():
        raise RfpSimError("--out: empty path; name the report folder")
    _check_out_dir(out)
    robot = cached_robot(args.robot, 0.0)  # an unknown robot is one line before any work
    if robot.whiteboard is None:
        raise RfpSimError(f"--robot {args.robot}: has no whiteboard (task space of dimension "
                          f"{robot.task_dim}); the report plans the paper's whiteboard task, "
                          "choose a 7-DoF arm such as kuka_lwr4 or kuka_iiwa14")
    ctx = Context(out_dir=out, quick=args.quick, robot=args.robot, workers=args.workers,
                  use_cache=not args.no_cache)
    report = run_report(ctx, quiet=args.quiet, only=args.sections)
    for verdict in ordered_verdicts(report.sections):
        tag = f" [{verdict.pipeline}]" if verdict.pipeline else ""
        quick = f" ({settings(args.quick).quick_note()})" if args.quick else ""
        print(f"{verdict.outcome:>8}  {verdict.claim}{tag}{quick}")
    print(f"wrote {report.readme} ({report.elapsed_s:.0f} s wall)")
    return 0
