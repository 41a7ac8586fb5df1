"""A scenario's results: the printed table and verdicts, the metrics JSON, the recording, the
exit code.

Under the table each run's verdict (:mod:`rfp_sim.sim.verdict`: what the simulation did) and,
labelled as such, the static prediction from the plan (:mod:`rfp_sim.prediction.run_report`).

Exit codes: 0 when every run completed or ended as a physical outcome (an arm thrown off its
path is a result: ``failed`` with its reason), 2 for bad input (an
:class:`~rfp_sim.errors.RfpSimError`, see :data:`rfp_sim.experiment.run.EXIT_BAD_INPUT`),
:data:`EXIT_DIVERGED` (3) when a simulation failed numerically — then the metrics
(``"diverged": true``, steps completed) and the partial recording are still written.

Rerun is imported only when a recording is written.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, NamedTuple

from rfp_sim.experiment.report import format_table
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.prediction.run_report import run_report
from rfp_sim.process.files import write_json_atomic
from rfp_sim.sim import SimLog, summarize

if TYPE_CHECKING:
    from rfp_sim.recording import RecordingOptions

EXIT_DIVERGED = 3
#: What each objective (paper eqs. 14–19) optimises, for the recordings' status text.
OBJECTIVE_TITLES = {
    "gA": "g_A: minimum torque Σ τᵀτ", "gB": "g_B: distance to the torque limits (eq. 15)",
    "gB_sym": "g_B,sym: normalised distance to both torque limits",
    "gC": "g_C: scaled manipulability", "gD": "g_D: largest force-polytope ball",
    "gE": "g_E: largest residual-force-polytope ball",
    "gF": "g_F: residual-polytope volume inside the cone of expected forces",
}


class Run(NamedTuple):
    """One simulated run: its column name, its log and the plan it tracked."""

    name: str
    log: SimLog
    traj: Trajectory


def write_outputs(robot: Robot, runs: Sequence[Run], context: Mapping[str, object], *,
                  metrics: str | os.PathLike[str] | None = None,
                  rrd: str | os.PathLike[str] | None = None,
                  recording: RecordingOptions | None = None) -> int:
    """Print the table, write ``metrics`` and ``rrd``, report divergence; the exit code.

    The metrics JSON is ``context`` plus the one run's summary, or ``context`` and
    ``"runs": {name: summary}`` for several runs.
    """
    summaries = {run.name: summarize(run.log, robot.limits) for run in runs}
    print(format_table(summaries))
    verdicts = {}
    for run in runs:
        report = run_report(robot, run.log)
        verdicts[run.name] = report.verdict
        print(f"\n{run.name}: " + "\n  ".join(report.lines()))
    if metrics:
        judged = {name: {"verdict": v.outcome, "failure_reason":
                         v.failure.reason if v.failure else ""} for name, v in verdicts.items()}
        if len(runs) == 1:
            name = runs[0].name
            body = {**context, **summaries[name].to_dict(), **judged[name]}
        else:
            body = {**context, "runs": {n: {**s.to_dict(), **judged[n]}
                                        for n, s in summaries.items()}}
        write_json_atomic(metrics, body)
    if rrd:
        from rfp_sim.recording import RecordingOptions, RunRecord, write_recording

        records = [RunRecord(run.name, run.log, run.traj,
                             OBJECTIVE_TITLES.get(str(run.traj.meta.objective), ""))
                   for run in runs]
        write_recording(rrd, robot, records, options=recording or RecordingOptions(),
                        context=context)
    diverged = [run for run in runs if run.log.diverged]
    files = ", ".join(str(x) for x in (metrics, rrd) if x)
    for name, log, _ in diverged:
        kept = (f"partial results written to {files}, marked diverged" if files else
                "the summary above covers the steps before it; --metrics/--rrd write them")
        print(f"error: run {name!r} diverged at t = {log.duration_s:.3f} s after "
              f"{log.steps_completed} of {log.steps_planned} steps: {log.divergence_reason}; "
              f"{kept}", file=sys.stderr)
    return EXIT_DIVERGED if diverged else 0
