"""The parameters of every disturbance kind: one table of names, kinds, units, bounds, defaults
and help.

Everything that takes a disturbance's parameters reads this table, so a value one of them
accepts every other accepts too, and a refused value gets the same message, naming the
parameter, the valid range and the value::

    peak must be a finite number >= 0 and <= 1e+06 [N], got 1000000000.0

- :class:`~rfp_sim.disturbance.specs.DisturbanceSpec` (the environment's ``disturbance`` /
  ``disturbance_params`` and a study's ``--set`` and ``--sweep`` points) checks its parameters
  with :func:`check_params`;
- :mod:`rfp_sim.options.disturbance` makes the command-line options of ``rfp-sim scenario`` and
  ``rfp-sim demo`` from it (``--peak``, ``--direction`` / ``--direction-vector``,
  ``--peak-range MIN MAX``, ...).

Kinds of value: ``number`` (a float within the bounds; ``inf`` only where it means "never",
the release time ``end``), ``count`` (a whole number, stored as a float like the others, as a
study's columns are), ``flag`` (0 or 1) and ``direction`` (an angle [deg] naming the side the
push comes from, or a force vector, :mod:`rfp_sim.disturbance.directions`).

This module imports nothing but the standard library: the command line builds its parsers from
it before NumPy loads.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

from rfp_sim.errors import DisturbanceError

#: Largest force [N] a push, a peak or a noise level may have: a million newtons on an arm
#: whose strongest joint holds a few hundred N m is a units mistake.
MAX_FORCE_N = 1e6
#: Largest number of random pushes of one run (each is evaluated at every physics step).
MAX_PUSHES = 10_000
#: Sample rate of band-limited noise [Hz] (:meth:`~rfp_sim.disturbance.profiles.Noise.draw`);
#: a cutoff must lie below half of it.
NOISE_SAMPLE_RATE_HZ = 1000.0

Value = float | tuple[float, ...]
ValueKind = Literal["number", "count", "flag", "direction"]


def shown(value: object) -> str:
    """A value as an error message shows it: numbers exactly (``repr``), text quoted."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return repr(value)
    return str(int(value)) if isinstance(value, numbers.Integral) else repr(float(value))


def _is_number(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


@dataclass(frozen=True)
class Parameter:
    """One parameter: its kind, unit, bounds (``low``/``high``, each included unless
    ``*_open``), default and a help phrase (without unit, range or default)."""

    name: str
    kind: ValueKind
    default: Value
    help: str
    unit: str = ""
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    infinite_ok: bool = False  # +inf is a value ("never"); otherwise numbers must be finite

    def range_text(self) -> str:
        """The bounds as inequalities: ``>= 0 and <= 1e+06``, ``> 0``, ``any``."""
        parts = []
        if self.low > -math.inf:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high < math.inf:
            parts.append(f"{'<' if self.high_open else '<='} {self.high:g}")
        return " and ".join(parts) or "any"

    def requirement(self) -> str:
        """What a valid value is, in words (the middle of every error message)."""
        unit = f" [{self.unit}]" if self.unit else ""
        bounds = "" if self.range_text() == "any" else f" {self.range_text()}"
        if self.kind == "flag":
            return "0 or 1"
        if self.kind == "direction":
            return "an angle [deg] (a finite number) or a non-zero finite 3-vector"
        if self.kind == "count":
            return f"an integer{bounds}"
        if self.infinite_ok:
            return f"a number{bounds}{unit} or inf"
        return f"a finite number{bounds}{unit}"

    def error(self, value: object) -> DisturbanceError:
        """The one message for a bad value: parameter, valid range, value."""
        return DisturbanceError(f"{self.name} must be {self.requirement()}, got {shown(value)}")

    def check(self, value: object) -> Value:
        """``value`` as stored in a spec (a float, or a 3-tuple for a direction vector);
        raises :class:`~rfp_sim.errors.DisturbanceError` (:meth:`error`) if it is not valid."""
        if self.kind == "direction" and not _is_number(value):
            return self._vector(value)
        if not _is_number(value) and not (self.kind == "flag" and isinstance(value, bool)):
            raise self.error(value)
        number = float(value)  # type: ignore[arg-type]
        if self.kind == "flag":
            if number not in (0.0, 1.0):
                raise self.error(value)
            return number
        if math.isnan(number) or (math.isinf(number) and not (self.infinite_ok and number > 0)):
            raise self.error(value)
        if self.kind == "count" and number != math.floor(number):
            raise self.error(value)
        if not self._within(number):
            raise self.error(value)
        return number + 0.0  # -0.0 -> 0.0

    def _within(self, x: float) -> bool:
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below

    def _vector(self, value: object) -> tuple[float, ...]:
        if isinstance(value, str | bytes):
            raise self.error(value)
        try:
            items = [float(x) for x in value]  # type: ignore[attr-defined]
        except (TypeError, ValueError):  # not iterable, or not numbers
            raise self.error(value) from None
        if len(items) != 3 or not all(math.isfinite(x) for x in items) or not any(items):
            raise self.error(value)
        return tuple(x + 0.0 for x in items)


@dataclass(frozen=True)
class Ordered:
    """Two parameters with ``low <= high``; ``option`` (``peak_range``) is the command-line
    option that takes them as one pair ``--peak-range MIN MAX`` (None: two options)."""

    low: str
    high: str
    option: str | None = None
    help: str = ""


@dataclass(frozen=True)
class DisturbanceKind:
    """A disturbance kind's parameters (in help order) and the orderings among them."""

    name: str
    help: str
    parameters: tuple[Parameter, ...] = ()
    ordered: tuple[Ordered, ...] = ()

    def parameter(self, name: str) -> Parameter:
        """The parameter called ``name``; the error lists the valid names."""
        for p in self.parameters:
            if p.name == name:
                return p
        valid = ", ".join(p.name for p in self.parameters) or "none"
        raise DisturbanceError(f"disturbance {self.name!r} has no parameter {name!r}; "
                               f"valid parameters: {valid}")

    def defaults(self) -> dict[str, Value]:
        return {p.name: p.default for p in self.parameters}


def _force(name: str, default: float, help: str) -> Parameter:
    return Parameter(name, "number", default, help, "N", 0.0, MAX_FORCE_N)


def _time(name: str, default: float, help: str, *, positive: bool = False,
          never: bool = False) -> Parameter:
    return Parameter(name, "number", default, help, "s", 0.0, low_open=positive,
                     infinite_ok=never)


def _direction() -> Parameter:
    return Parameter("direction", "direction", 0.0,
                     "side the push comes from, about +z: 0 front, 90 left", "deg")


def _cutoff(name: str) -> Parameter:
    return Parameter(name, "number", 10.0, "low-pass cutoff of the noise", "Hz", 0.0,
                     NOISE_SAMPLE_RATE_HZ / 2, low_open=True, high_open=True)


#: Every disturbance kind by name, in the order the help lists them.
KINDS: dict[str, DisturbanceKind] = {kind.name: kind for kind in (
    DisturbanceKind("none", "no force"),
    DisturbanceKind(
        "impulse", "the paper's Gaussian pulse f(t) = peak exp(-(t - center)^2 / width)", (
            _force("peak", 350.0, "peak force"),
            _direction(),
            _time("center", 0.5, "time of the peak from the start of the run"),
            Parameter("width", "number", 0.02, "width w of exp(-(t - center)^2 / w)", "s²",
                      0.0, low_open=True))),
    DisturbanceKind(
        "directional", "a sustained push ramped in by a raised cosine, held, then released", (
            _force("magnitude", 100.0, "force magnitude"),
            _direction(),
            _time("onset", 0.2, "start of the ramp"),
            _time("rise", 0.2, "ramp time"),
            _time("end", math.inf, "release (inf: held to the end of the run)", never=True)),
        (Ordered("onset", "end"),)),
    DisturbanceKind(
        "constant", "a constant force from the start", (
            _force("magnitude", 0.0, "force magnitude"), _direction())),
    DisturbanceKind(
        "random", "half-sine pushes of random direction, peak, onset and duration, plus "
        "band-limited noise", (
            Parameter("pushes", "count", 3.0, "number of pushes, onsets uniform over the run",
                      "", 0.0, float(MAX_PUSHES)),
            _force("peak_min", 20.0, "smallest peak of a push"),
            _force("peak_max", 150.0, "largest peak of a push (overlapping pushes add)"),
            _time("push_min", 0.05, "shortest push", positive=True),
            _time("push_max", 0.3, "longest push", positive=True),
            Parameter("horizontal", "flag", 0.0, "pushes in the horizontal plane"),
            _force("noise_std", 5.0, "noise standard deviation per axis (0: no noise)"),
            _cutoff("noise_cutoff")),
        (Ordered("peak_min", "peak_max", "peak_range",
                 "range of each push's peak; overlapping pushes add"),
         Ordered("push_min", "push_max", "push_duration", "range of each push's duration"))),
    DisturbanceKind(
        "noise", "band-limited noise only", (
            _force("std", 5.0, "noise standard deviation per axis"), _cutoff("cutoff"))),
)}

#: The disturbance names a spec accepts.
DISTURBANCES = tuple(KINDS)


def disturbance_kind(name: str) -> DisturbanceKind:
    """The kind called ``name``; the error lists the valid names."""
    if not isinstance(name, str) or name not in KINDS:
        raise DisturbanceError(f"unknown disturbance {name!r}; valid names: "
                               f"{', '.join(DISTURBANCES)}")
    return KINDS[name]


def check_params(name: str, params: Mapping[str, object]) -> dict[str, Value]:
    """All parameters of disturbance ``name``: ``params`` checked, the rest the defaults.

    Raises :class:`~rfp_sim.errors.DisturbanceError` for an unknown name, an unknown parameter,
    a value outside its range (``disturbance 'impulse': peak must be ...``) or a pair out of
    order.
    """
    kind = disturbance_kind(name)
    merged = kind.defaults()
    for key, value in params.items():
        parameter = kind.parameter(key)
        try:
            merged[key] = parameter.check(value)
        except DisturbanceError as err:
            raise DisturbanceError(f"disturbance {name!r}: {err}") from None
    check_order(kind, {k: [v] for k, v in merged.items() if isinstance(v, float)})
    return merged


def check_order(kind: DisturbanceKind, values: Mapping[str, Sequence[float]]) -> None:
    """Every ordered pair holds for every combination of the given values: the largest ``low``
    must not exceed the smallest ``high`` (a sweep's axes vary independently, so that is the
    worst combination)."""
    for pair in kind.ordered:
        lows, highs = values.get(pair.low, ()), values.get(pair.high, ())
        if lows and highs and max(lows) > min(highs):
            raise DisturbanceError(
                f"disturbance {kind.name!r}: {pair.low} must not exceed {pair.high}, got "
                f"{pair.low} {shown(max(lows))} and {pair.high} {shown(min(highs))}")
