"""Session-wide fixtures: the bundled robots, loaded once, and plans, solved once.

A test that needs a plan asks ``plans(robot, objective, **keywords)``; the same request from
another test module returns the same :class:`Trajectory` instead of solving again.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest

from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory

PAYLOAD_KG = 2.0  # the paper's payload


@pytest.fixture(scope="session")
def robot_of() -> Callable[..., Robot]:
    """``robot_of(name, payload_kg=0.0)``: a bundled robot, loaded once per session."""
    loaded: dict[tuple[str, float], Robot] = {}

    def get(name: str, payload_kg: float = 0.0) -> Robot:
        key = (name, float(payload_kg))
        if key not in loaded:
            loaded[key] = Robot.load(name, payload=payload_kg)
        return loaded[key]

    return get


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
    """``plans(robot, objective, **keywords)``: :func:`rfp_sim.planners.plan`, solved once per session
    for each (robot, payload, objective, keywords)."""
    from rfp_sim.planners import plan

    solved: dict[tuple, Trajectory] = {}

    def get(robot: Robot, objective: str, **keywords: object) -> Trajectory:
        key = (robot.name, robot.payload.mass_kg if robot.payload else 0.0, objective,
               tuple(sorted(keywords.items())))
        if key not in solved:
            solved[key] = plan(robot, objective, **keywords)
        return solved[key]

    return get
