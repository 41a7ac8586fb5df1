"""Everything one episode of the environment (or of a study) is made from, checked once.

:class:`EpisodeSettings` names the plant, the plan, the controller, the timing, the scripted
disturbance and the failure bounds; the environment's constructor and ``reset(options=...)``
take its fields as keywords (:meth:`EpisodeSettings.replace` rejects unknown ones with the list
of valid names). The trajectory is a ``.npz`` file, a :class:`~rfp_sim.plan.trajectory.Trajectory`,
or, when ``trajectory`` is None, the plan of ``objective`` on the robot (made once and cached on
disk, :func:`rfp_sim.planners.tracking.tracking_plan`). The robot is ``robot`` when given, else the model
the trajectory names (its ``meta.model_source``), else :data:`~rfp_sim.model.compose.DEFAULT_ROBOT`:
:attr:`EpisodeSettings.robot_name`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rfp_sim.disturbance.parameters import MAX_FORCE_N
from rfp_sim.disturbance.profiles import Disturbance
from rfp_sim.disturbance.specs import DISTURBANCES, DisturbanceSpec, Value
from rfp_sim.errors import RfpSimError
from rfp_sim.model.compose import DEFAULT_ROBOT
from rfp_sim.plan.tracked import DEFAULT_OBJECTIVE
from rfp_sim.plan.trajectory import Trajectory

ACTION_MODES = ("force", "torque")


#: Settings that are numbers, flags and names, checked for their type before their range.
_NUMBERS = ("payload_kg", "bandwidth_rad_s", "damping", "dt_s", "control_period_s",
            "action_period_s", "f_max_n", "torque_accel_rad_s2", "max_err_ee_m", "max_saturated_s",
            "effort_weight", "failure_weight")
_FLAGS = ("unknown_payload", "integral", "use_cache")


def _is_number(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise RfpSimError(f"{name} must be a positive finite number, got {value!r}")


def _check_types(settings: EpisodeSettings) -> None:
    """Every setting has its type: a number, a flag, a name, a plan, a disturbance."""
    for name in _NUMBERS:
        value = getattr(settings, name)
        if not _is_number(value):
            raise RfpSimError(f"{name} must be a number, got {value!r}")
    for name in _FLAGS:
        value = getattr(settings, name)
        if not isinstance(value, bool | np.bool_):
            raise RfpSimError(f"{name} must be True or False, got {value!r}")
    if not isinstance(settings.objective, str):
        raise RfpSimError(f"objective must be an objective's name (e.g. 'gE'), got "
                          f"{settings.objective!r}")
    if settings.robot is not None and not isinstance(settings.robot, str | os.PathLike):
        raise RfpSimError(f"robot must be a robot's name or an MJCF path, got "
                          f"{settings.robot!r}")
    if settings.trajectory is not None and not isinstance(settings.trajectory,
                                                          str | os.PathLike | Trajectory):
        raise RfpSimError(f"trajectory must be a .npz path, a Trajectory or None, got "
                          f"{settings.trajectory!r}")
    if settings.disturbance is not None and not isinstance(
            settings.disturbance, str | Disturbance | DisturbanceSpec):
        raise RfpSimError(f"disturbance must be a name ({', '.join(DISTURBANCES)}), a "
                          f"DisturbanceSpec, a Disturbance or None, got "
                          f"{settings.disturbance!r}")
    if not isinstance(settings.disturbance_params, Mapping):
        raise RfpSimError(f"disturbance_params must be a mapping of parameter names to "
                          f"values, got {settings.disturbance_params!r}")


def _plan_model(trajectory: str | os.PathLike[str] | Trajectory | None) -> str | None:
    """The model a trajectory (or its file) names; None without one or for an unreadable file
    (loading it later says what is wrong)."""
    if trajectory is None:
        return None
    if not isinstance(trajectory, Trajectory):
        try:
            path = os.fspath(trajectory)
            stat = os.stat(path)
            trajectory = _load(path, stat.st_mtime_ns, stat.st_size)
        except (RfpSimError, OSError, TypeError):
            return None
    return trajectory.meta.model_source or trajectory.meta.robot


@functools.lru_cache(maxsize=64)
def _load(path: str, mtime_ns: int, size: int) -> Trajectory:
    """The file at ``path`` as it is now (its time and size are the key: a rewrite reloads)."""
    return Trajectory.load(path)


@dataclass(frozen=True, eq=False)
class EpisodeSettings:
    """Inputs of one tracked episode (units in the names; see the module docstring)."""

    trajectory: str | os.PathLike[str] | Trajectory | None = None
    objective: str = DEFAULT_OBJECTIVE
    robot: str | None = None  # None: the trajectory's own model, else DEFAULT_ROBOT
    payload_kg: float = 0.0
    unknown_payload: bool = False  # the controller's model leaves the payload out
    bandwidth_rad_s: float = 50.0
    damping: float = 1.0
    integral: bool = True
    dt_s: float = 1e-3
    control_period_s: float = 1e-3  # the computed-torque controller's period
    action_period_s: float = 0.01  # one environment step (a whole number of control periods)
    disturbance: Disturbance | DisturbanceSpec | str | None = None
    disturbance_params: Mapping[str, Value] = field(default_factory=dict)
    action_mode: str = "force"
    f_max_n: float = 200.0  # force action scale: [-1, 1] -> [-f_max, f_max] per axis
    # torque action scale: full scale accelerates each joint by this (inf: its torque limit)
    torque_accel_rad_s2: float = 100.0
    max_err_ee_m: float = 0.05  # failure: EE tracking error above this
    max_saturated_s: float = 0.1  # failure: some joint saturated this long in a row
    effort_weight: float = 0.1
    failure_weight: float = 10.0
    use_cache: bool = True

    def __post_init__(self) -> None:
        _check_types(self)
        if self.action_mode not in ACTION_MODES:
            raise RfpSimError(f"unknown action_mode {self.action_mode!r}; valid modes: "
                              f"{', '.join(ACTION_MODES)}")
        for name in ("dt_s", "control_period_s", "action_period_s", "f_max_n",
                     "torque_accel_rad_s2", "bandwidth_rad_s", "damping", "max_err_ee_m",
                     "max_saturated_s"):
            if name in ("max_saturated_s", "torque_accel_rad_s2") and \
                    getattr(self, name) == math.inf:
                continue
            _positive(name, getattr(self, name))
        if not (math.isfinite(self.payload_kg) and self.payload_kg >= 0):
            raise RfpSimError(f"payload_kg must be a mass >= 0 kg, got {self.payload_kg!r}")
        if self.f_max_n > MAX_FORCE_N:
            raise RfpSimError(f"f_max_n must be a positive finite number <= {MAX_FORCE_N:g} "
                              f"[N], got {self.f_max_n!r}")
        for name in ("effort_weight", "failure_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise RfpSimError(f"{name} must be a finite number >= 0, got {value!r}")
        ratio = self.action_period_s / self.control_period_s
        if abs(ratio - round(ratio)) > 1e-9 * max(ratio, 1) or round(ratio) < 1:
            raise RfpSimError(f"action_period_s = {self.action_period_s} s must be a whole "
                              f"multiple of control_period_s = {self.control_period_s} s")
        if isinstance(self.disturbance, str):  # validate the name and parameters now
            DisturbanceSpec(self.disturbance, self.disturbance_params)
        elif self.disturbance_params:
            raise RfpSimError("disturbance_params need a disturbance name (e.g. 'impulse')")

    @property
    def robot_name(self) -> str:
        """The robot of the episode (module docstring)."""
        if self.robot is not None:
            return self.robot
        return _plan_model(self.trajectory) or DEFAULT_ROBOT

    @property
    def control_steps_per_action(self) -> int:
        return round(self.action_period_s / self.control_period_s)

    def spec(self) -> DisturbanceSpec | Disturbance | None:
        """The scripted disturbance as a spec (named) or the object given."""
        if isinstance(self.disturbance, str):
            return DisturbanceSpec(self.disturbance, self.disturbance_params)
        return self.disturbance

    def replace(self, **changes: Any) -> EpisodeSettings:
        """These settings with some fields changed; unknown names are an error."""
        valid = [f.name for f in dataclasses.fields(self)]
        unknown = sorted(set(changes) - set(valid))
        if unknown:
            raise RfpSimError(f"unknown setting {unknown[0]!r}; valid settings: "
                              f"{', '.join(valid)}")
        return dataclasses.replace(self, **changes)
