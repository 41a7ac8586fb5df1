"""Disturbances by name and parameters, for the environment, the scenarios and the studies.

A :class:`DisturbanceSpec` is a name from :data:`DISTURBANCES` and numbers (or, for
``direction``, a 3-vector), checked against the table of :mod:`rfp_sim.disturbance.parameters`
(kinds, units, bounds, defaults); :meth:`DisturbanceSpec.draw` builds the
:class:`~rfp_sim.disturbance.profiles.Disturbance` of one episode from a seeded generator (only
the random ones use it). Parameters and defaults (units in brackets; a direction is an angle
[deg] about +z naming the side the push comes from, or a force vector, see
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

:func:`check_inside_run` refuses a push that never acts during a run of a given length (an
impulse centred after the run's end, a push whose onset is past it).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from rfp_sim.disturbance.parameters import DISTURBANCES, Value, check_params, shown
from rfp_sim.disturbance.profiles import (
    Constant,
    Direction,
    Disturbance,
    Impulse,
    Noise,
    RandomPushes,
    Step,
)
from rfp_sim.errors import DisturbanceError

__all__ = ["DISTURBANCES", "DisturbanceSpec", "Value", "check_inside_run"]

#: An impulse "acts" where its force is at least this share of its peak.
IMPULSE_ACTS_ABOVE = 0.01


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
        rng, int(_num(p, "pushes")), window_s=(0.0, duration_s),
        peak_per_push_n=(_num(p, "peak_min"), _num(p, "peak_max")),
        duration_range_s=(_num(p, "push_min"), _num(p, "push_max")),
        horizontal=bool(p["horizontal"]))
    if _num(p, "noise_std") <= 0:
        return pushes
    return pushes + Noise.draw(rng, std_n=_num(p, "noise_std"),
                               cutoff_hz=_num(p, "noise_cutoff"), duration_s=duration_s)


def _noise(p: Mapping[str, Value], rng: np.random.Generator, duration_s: float) -> Disturbance:
    return Noise.draw(rng, std_n=_num(p, "std"), cutoff_hz=_num(p, "cutoff"),
                      duration_s=duration_s)


_Builder = Callable[[Mapping[str, Value], np.random.Generator, float], Disturbance]

#: name -> builder (``none`` has none); the parameters are in :data:`KINDS`.
_BUILDERS: dict[str, _Builder] = {"impulse": _impulse, "directional": _directional,
                                  "constant": _constant, "random": _random, "noise": _noise}


def _num(p: Mapping[str, Value], key: str) -> float:
    value = p[key]
    if isinstance(value, tuple):
        raise DisturbanceError(f"disturbance parameter {key} must be a number, got {value}")
    return float(value)


def _direction(p: Mapping[str, Value]) -> Direction:
    d = p["direction"]
    return d if isinstance(d, tuple) else float(d)


@dataclass(frozen=True)
class DisturbanceSpec:
    """A named disturbance and its parameters (missing ones take the table's defaults)."""

    name: str = "none"
    params: Mapping[str, Value] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.params, Mapping):
            raise DisturbanceError(f"disturbance parameters must be a mapping of names to "
                                   f"values, got {self.params!r}")
        merged = check_params(self.name, self.params)
        object.__setattr__(self, "params", merged)  # a plain dict: specs go to worker processes

    def with_params(self, **changes: Value) -> DisturbanceSpec:
        """The same disturbance with some parameters replaced."""
        return DisturbanceSpec(self.name, {**self.params, **changes})

    def draw(self, rng: np.random.Generator, duration_s: float) -> Disturbance | None:
        """The disturbance of one episode of ``duration_s`` [s] (None for ``none``)."""
        builder = _BUILDERS.get(self.name)
        return None if builder is None else builder(self.params, rng, duration_s)

    def check_inside_run(self, duration_s: float) -> None:
        """Raise unless the push acts during a run of ``duration_s`` [s]
        (:func:`check_inside_run`)."""
        check_inside_run(self.name, self.params, duration_s)


def check_inside_run(name: str, params: Mapping[str, Value], duration_s: float) -> None:
    r"""Refuse a push that never acts within a run from 0 to ``duration_s`` [s].

    An impulse acts where its force is at least :data:`IMPULSE_ACTS_ABOVE` of its peak,
    :math:`|t - t_c| \le \sqrt{w \ln(1 / 0.01)}` (0.30 s at the paper's w = 0.02 s²); a
    directional push from ``onset`` until ``end``. Random pushes and noise are drawn inside
    the run, a constant force acts throughout. Raises
    :class:`~rfp_sim.errors.DisturbanceError` naming the parameter and the values that would
    place the push inside the run.
    """
    d = float(duration_s)
    if name == "impulse":
        center, width = _num(params, "center"), _num(params, "width")
        reach = math.sqrt(width * math.log(1.0 / IMPULSE_ACTS_ABOVE))  # [s]
        if center - reach >= d:
            raise DisturbanceError(
                f"disturbance 'impulse': center {shown(center)} s is outside the {d:g} s run "
                f"(the pulse reaches {IMPULSE_ACTS_ABOVE:.0%} of its peak only from "
                f"{center - reach:.3g} to {center + reach:.3g} s); choose center < "
                f"{d + reach:.3g} s")
    elif name == "directional":
        onset, end = _num(params, "onset"), _num(params, "end")
        if onset >= d:
            raise DisturbanceError(
                f"disturbance 'directional': onset {shown(onset)} s is outside the {d:g} s "
                f"run; choose onset < {d:g} s")
        if end <= onset:
            raise DisturbanceError(
                f"disturbance 'directional': end {shown(end)} s is not after onset "
                f"{shown(onset)} s, so the push never acts; choose end > onset")
