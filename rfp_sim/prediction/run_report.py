"""A run's verdict and, labelled as such, its static prediction: the lines every report prints
under a run (``rfp-sim scenario``, ``rfp-sim demo``'s table, the recordings' status text)."""

from __future__ import annotations

from typing import NamedTuple

from rfp_sim.model.robot import Robot
from rfp_sim.prediction.history import StaticPrediction, static_prediction
from rfp_sim.sim.failure import FailureCriteria
from rfp_sim.sim.log import SimLog
from rfp_sim.sim.verdict import RunVerdict, judge


class RunReport(NamedTuple):
    """What the simulation did, what the plan predicted, and both as lines of text."""

    verdict: RunVerdict
    prediction: StaticPrediction | None  # None without a push

    def lines(self) -> list[str]:
        return [*self.verdict.lines(), *([self.prediction.text()] if self.prediction else [])]


def run_report(robot: Robot, log: SimLog, criteria: FailureCriteria | None = None) -> RunReport:
    """The verdict of ``log`` on ``robot``'s joint range and the static prediction of its push."""
    return RunReport(judge(log, robot.limits.q_min, robot.limits.q_max, criteria),
                     static_prediction(robot, log))
