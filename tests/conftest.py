"""Session-wide fixtures: the bundled robots, loaded once, and plans, solved once.

A test that needs a plan asks ``plans(robot, objective, **keywords)``; the same request from
another test module returns the same :class:`Trajectory` instead of solving again.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable

import pytest

from rfp_sim.model.robot import Robot, cached_robot
from rfp_sim.plan.trajectory import Trajectory

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    # A shell starts a background job with SIGINT ignored, and Python then leaves it so: give
    # the suite (and the processes it starts) the interactive default the signal tests assume.
    signal.signal(signal.SIGINT, signal.default_int_handler)

# The processes the tests start (``python -m rfp_sim.cli ...`` from the checkout) import the
# package this process imported: without this, ``-m`` puts the working directory first on
# their path, and the checkout's rfp_sim has no compiled modules unless they were built in
# place, so a subprocess would run the Python loop while this process runs the compiled one,
# and the rows the tests compare would differ by rounding.
os.environ["PYTHONSAFEPATH"] = "1"

PAYLOAD_KG = 2.0  # the paper's payload


@pytest.fixture(scope="session")
def robot_of() -> Callable[..., Robot]:
    """``robot_of(name, payload_kg=0.0)``: a bundled robot, loaded once per process
    (:func:`~rfp_sim.model.robot.cached_robot`, which the studies use too)."""
    return cached_robot


@pytest.fixture(scope="session")
def lwr(robot_of) -> Robot:
    return robot_of("kuka_lwr4")


@pytest.fixture(scope="session")
def lwr_payload(robot_of) -> Robot:
    return robot_of("kuka_lwr4", PAYLOAD_KG)


@pytest.fixture(scope="session")
def iiwa(robot_of) -> Robot:
    return robot_of("kuka_iiwa14")


@pytest.fixture(scope="session")
def planar(robot_of) -> Robot:
    return robot_of("planar_3dof")


@pytest.fixture(scope="session")
def plans() -> Callable[..., Trajectory]:
    """``plans(robot, objective, **keywords)``: :func:`rfp_sim.planners.plan`, solved once per
    session for each (robot, payload, objective, keywords)."""
    from rfp_sim.planners import plan

    solved: dict[tuple, Trajectory] = {}

    def get(robot: Robot, objective: str, **keywords: object) -> Trajectory:
        key = (robot.name, robot.payload.mass_kg if robot.payload else 0.0, objective,
               tuple(sorted(keywords.items())))
        if key not in solved:
            solved[key] = plan(robot, objective, **keywords)
        return solved[key]

    return get
