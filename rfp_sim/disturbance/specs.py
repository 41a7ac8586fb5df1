"""Disturbances by name and parameters, for the environment and the studies.

A :class:`DisturbanceSpec` is a name from :data:`DISTURBANCES` and numbers (or, for
``direction``, a 3-vector); :meth:`DisturbanceSpec.draw` builds the
:class:`~rfp_sim.disturbance.profiles.Disturbance` of one episode from a seeded generator (only the
random ones use it). Parameters and defaults (units in brackets; a direction is an angle [deg]
about +z naming the side the push comes from, or a force vector, see
:mod:`rfp_sim.disturbance.directions`):

- ``none`` — no force.
- ``impulse`` — the paper's Gaussian pulse: ``peak`` 350 [N], ``direction`` 0, ``center`` 0.5
  [s], ``width`` 0.02 [s²].
- ``directional`` — a sustained push ramped in by a raised cosine: ``magnitude`` 100 [N],
  ``direction`` 0, ``onset`` 0.2 [s], ``rise`` 0.2 [s], ``end`` inf [s].
- ``constant`` — ``magnitude`` 0 [N] along ``direction`` 0 from the start.
- ``random`` — ``pushes`` 3 half-sine pushes with onsets uniform over the run, peaks uniform in
  [``peak_min``, ``peak_max``] = [20, 150] [N], durations in [``push_min``, ``push_max``] =
  [0.05, 0.3] [s], directions uniform on the sphere (``horizontal`` 1: on the horizontal
  circle), plus band-limited noise of ``noise_std`` 5 [N] per axis below ``noise_cutoff`` 10
  [Hz] (``noise_std`` 0: none).
- ``noise`` — band-limited noise only: ``std`` 5 [N], ``cutoff`` 10 [Hz].
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from rfp_sim.disturbance.profiles import (
    Constant,
    Direction,
    Disturbance,
    Impulse,
    Noise,
    RandomPushes,
    Step,
)
from rfp_sim.errors import RfpSimError

Value = float | tuple[float, ...]


def _impulse(p: Mapping[str, Value], rng: np.random.Generator, duration_s: float) -> Disturbance:
    return Impulse(_direction(p), _num(p, "peak"), _num(p, "center"), _num(p, "width"))


def _directional(p: Mapping[str, Value], rng: np.random.Generator,
                 duration_s: float) -> Disturbance:
    return Step(_direction(p), _num(p, "magnitude"), _num(p, "onset"), _num(p, "rise"),
                _num(p, "end"))


def _constant(p: Mapping[str, Value], rng: np.random.Generator,
              duration_s: float) -> Disturbance:
    return Constant(_direction(p), _num(p, "magnitude"))


def _random(p: Mapping[str, Value], rng: np.random.Generator, duration_s: float) -> Disturbance:
    pushes = RandomPushes.draw(
        rng, _whole(p, "pushes"), window_s=(0.0, duration_s),
        peak_per_push_n=_ordered(p, "peak_min", "peak_max"),
        duration_range_s=_ordered(p, "push_min", "push_max"), horizontal=bool(p["horizontal"]))
    if _num(p, "noise_std") <= 0:
        return pushes
    return pushes + Noise.draw(rng, std_n=_num(p, "noise_std"),
                               cutoff_hz=_num(p, "noise_cutoff"), duration_s=duration_s)


def _noise(p: Mapping[str, Value], rng: np.random.Generator, duration_s: float) -> Disturbance:
    return Noise.draw(rng, std_n=_num(p, "std"), cutoff_hz=_num(p, "cutoff"),
                      duration_s=duration_s)


_Builder = Callable[[Mapping[str, Value], np.random.Generator, float], Disturbance]

#: name -> (default parameters, builder); ``none`` has no builder.
_TABLE: dict[str, tuple[dict[str, Value], _Builder | None]] = {
    "none": ({}, None),
    "impulse": ({"peak": 350.0, "direction": 0.0, "center": 0.5, "width": 0.02}, _impulse),
    "directional": ({"magnitude": 100.0, "direction": 0.0, "onset": 0.2, "rise": 0.2,
                     "end": float("inf")}, _directional),
    "constant": ({"magnitude": 0.0, "direction": 0.0}, _constant),
    "random": ({"pushes": 3.0, "peak_min": 20.0, "peak_max": 150.0, "push_min": 0.05,
                "push_max": 0.3, "horizontal": 0.0, "noise_std": 5.0, "noise_cutoff": 10.0},
               _random),
    "noise": ({"std": 5.0, "cutoff": 10.0}, _noise),
}

#: The disturbance names a spec accepts.
DISTURBANCES = tuple(_TABLE)


def _num(p: Mapping[str, Value], key: str) -> float:
    value = p[key]
    if isinstance(value, tuple):
        raise RfpSimError(f"disturbance parameter {key} must be a number, got {value}")
    return float(value)


def _direction(p: Mapping[str, Value]) -> Direction:
    d = p["direction"]
    return d if isinstance(d, tuple) else float(d)


def _whole(p: Mapping[str, Value], key: str) -> int:
    value = _num(p, key)
    if value != round(value) or value < 0:
        raise RfpSimError(f"disturbance parameter {key} must be a whole number >= 0, got {value}")
    return int(value)


def _ordered(p: Mapping[str, Value], low: str, high: str) -> tuple[float, float]:
    a, b = _num(p, low), _num(p, high)
    if not a <= b:
        raise RfpSimError(f"disturbance parameters need {low} <= {high}, got {a} and {b}")
    return a, b


@dataclass(frozen=True)
class DisturbanceSpec:
    """A named disturbance and its parameters (missing ones take the defaults above)."""

    name: str = "none"
    params: Mapping[str, Value] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.name not in _TABLE:
            raise RfpSimError(f"unknown disturbance {self.name!r}; valid names: "
                              f"{', '.join(DISTURBANCES)}")
        defaults = _TABLE[self.name][0]
        unknown = sorted(set(self.params) - set(defaults))
        if unknown:
            valid = ", ".join(defaults) or "none"
            raise RfpSimError(f"disturbance {self.name!r} has no parameter {unknown[0]!r}; "
                              f"valid parameters: {valid}")
        merged: dict[str, Value] = dict(defaults)
        for key, value in self.params.items():
            merged[key] = _checked(self.name, key, value)
        object.__setattr__(self, "params", merged)  # a plain dict: specs go to worker processes

    def with_params(self, **changes: Value) -> DisturbanceSpec:
        """The same disturbance with some parameters replaced."""
        return DisturbanceSpec(self.name, {**self.params, **changes})

    def draw(self, rng: np.random.Generator, duration_s: float) -> Disturbance | None:
        """The disturbance of one episode of ``duration_s`` [s] (None for ``none``)."""
        builder = _TABLE[self.name][1]
        return None if builder is None else builder(self.params, rng, duration_s)


def _checked(name: str, key: str, value: object) -> Value:
    if key == "direction" and np.ndim(value) == 1:  # type: ignore[arg-type]
        vec = np.asarray(value, dtype=float)
        if vec.shape != (3,) or not np.all(np.isfinite(vec)) or not np.any(vec):
            raise RfpSimError(f"disturbance {name!r}: direction must be an angle [deg] or a "
                              f"non-zero finite 3-vector, got {value!r}")
        return tuple(float(x) for x in vec)
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise RfpSimError(f"disturbance {name!r}: parameter {key} must be a number, "
                          f"got {value!r}") from None
    if np.isnan(number) or (np.isinf(number) and key != "end"):
        raise RfpSimError(f"disturbance {name!r}: parameter {key} must be finite, got {value!r}")
    return number
