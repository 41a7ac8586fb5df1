"""rfp-sim: a MuJoCo closed-loop testbed for the residual force polytope.

``rfp_sim.Robot`` is :class:`rfp_sim.model.robot.Robot`, imported on first use so that light modules
(polytopes, trajectory files) load without MuJoCo and Pinocchio. Importing the package registers
the gymnasium environment ``rfp_sim/Disturbance-v0`` (:class:`rfp_sim.env.DisturbanceEnv`)
without importing gymnasium (:mod:`rfp_sim.registration`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rfp_sim.errors import RfpSimError as RfpSimError
from rfp_sim.registration import register_when_gymnasium_loads

if TYPE_CHECKING:
    from rfp_sim.model.robot import Robot as Robot

__version__ = "0.1.0"

register_when_gymnasium_loads()


def __getattr__(name: str) -> object:
    if name == "Robot":
        from rfp_sim.model.robot import Robot

        return Robot
    raise AttributeError(f"module 'rfp_sim' has no attribute {name!r}")
