"""Command-line options made from the table of disturbance parameters.

:func:`add_disturbance_options` adds the options of one disturbance kind
(:data:`rfp_sim.disturbance.parameters.KINDS`) to a parser, and :func:`disturbance_params`
reads them back as the parameters of a :class:`~rfp_sim.disturbance.specs.DisturbanceSpec`.
``rfp-sim scenario`` and ``rfp-sim demo`` take their push options from here, so their bounds,
defaults and messages are the table's:

- a number or a count: ``--NAME VALUE`` (underscores as dashes: ``--noise-cutoff HZ``);
- a flag: ``--NAME`` alone;
- the direction: ``--direction DEG`` or ``--direction-vector X Y Z``, not both;
- an ordered pair the table names an option for: ``--peak-range MIN MAX``.

A bad value is ``argument --peak: peak must be a finite number >= 0 and <= 1e+06 [N], got
'1e9'`` (argparse names the option, the table the parameter, its range and the value).

The disturbance specs are imported when the options are checked, not when the parser is built
(start-up time).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import TYPE_CHECKING

from rfp_sim.disturbance.parameters import (
    DisturbanceKind,
    Ordered,
    Parameter,
    Value,
    disturbance_kind,
)
from rfp_sim.errors import DisturbanceError

if TYPE_CHECKING:
    import numpy as np

    from rfp_sim.disturbance.profiles import Disturbance

_METAVARS = {"N": "N", "s": "S", "s²": "S2", "Hz": "HZ", "deg": "DEG"}


def _option(name: str) -> str:
    return "--" + name.replace("_", "-")


def _parse(param: Parameter, text: str) -> Value:
    """``text`` as a value of ``param``; the table's message, showing the text as typed."""
    try:
        return param.check(float(text))
    except (ValueError, DisturbanceError):
        raise argparse.ArgumentTypeError(str(param.error(text))) from None


def _value_type(param: Parameter) -> Callable[[str], Value]:
    """The argparse ``type=`` of ``param``."""

    def parse(text: str) -> Value:
        return _parse(param, text)

    parse.__name__ = param.name  # argparse's fallback message names the type
    return parse


def _default_text(value: Value) -> str:
    if isinstance(value, tuple):
        return " ".join(f"{x:g}" for x in value)
    return f"{value:g}"


def _bounds(param: Parameter, each: bool = False) -> str:
    """``; >= 0 and <= 1e+06 N``: the range and the unit, for a help text."""
    unit = f" {param.unit}" if param.unit else ""
    if param.range_text() == "any":
        return f"; in {param.unit}" if param.unit else ""
    return f"; {'each ' if each else ''}{param.range_text()}{unit}"


def _help(param: Parameter, default: Value, note: str | None) -> str:
    text = f"{param.help}{_bounds(param)} (default {_default_text(default)})"
    return f"{text}; {note}" if note else text


class _Pair(argparse.Action):
    """``--peak-range MIN MAX``: each checked as its parameter, then MIN <= MAX."""

    def __init__(self, option_strings: Sequence[str], dest: str, *, low: Parameter,
                 high: Parameter, **kwargs: object) -> None:
        super().__init__(option_strings, dest, **kwargs)  # type: ignore[arg-type]
        self.low, self.high = low, high

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: str | Sequence[object] | None, option_string: str | None = None
                 ) -> None:
        texts = [str(v) for v in values or ()]
        try:
            low, high = _parse(self.low, texts[0]), _parse(self.high, texts[1])
        except argparse.ArgumentTypeError as err:
            raise argparse.ArgumentError(self, str(err)) from None
        if not low <= high:  # type: ignore[operator]
            raise argparse.ArgumentError(self, f"MIN must not exceed MAX, got {texts[0]} "
                                               f"{texts[1]}")
        setattr(namespace, self.dest, (low, high))


class _Vector(argparse.Action):
    """``--direction-vector X Y Z``: a non-zero finite 3-vector."""

    def __init__(self, option_strings: Sequence[str], dest: str, *, param: Parameter,
                 **kwargs: object) -> None:
        super().__init__(option_strings, dest, **kwargs)  # type: ignore[arg-type]
        self.param = param

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: str | Sequence[object] | None, option_string: str | None = None
                 ) -> None:
        texts = [str(v) for v in values or ()]
        try:
            vector = self.param.check(tuple(float(t) for t in texts))
        except (ValueError, DisturbanceError):
            raise argparse.ArgumentError(self, str(self.param.error(" ".join(texts)))) from None
        setattr(namespace, self.dest, vector)


def _add_direction(p: argparse.ArgumentParser, param: Parameter, default: Value | str,
                   note: str | None) -> None:
    group = p.add_mutually_exclusive_group()
    shown = (default if isinstance(default, str)  # a rule the command applies, not a value
             else f"--direction-vector {_default_text(default)}" if isinstance(default, tuple)
             else _default_text(default))
    group.add_argument("--direction", type=_value_type(param), default=None, metavar="DEG",
                       help=f"{param.help} (default {shown})" + (f"; {note}" if note else ""))
    group.add_argument("--direction-vector", nargs=3, default=None, metavar=("X", "Y", "Z"),
                       action=_Vector, param=param,
                       help="force direction as a vector (instead of --direction)")


def _add_pair(p: argparse.ArgumentParser, kind: DisturbanceKind, pair: Ordered,
              defaults: Mapping[str, Value]) -> None:
    low, high = kind.parameter(pair.low), kind.parameter(pair.high)
    assert pair.option is not None
    default = (defaults.get(low.name, low.default), defaults.get(high.name, high.default))
    p.add_argument(_option(pair.option), nargs=2, default=default, action=_Pair, low=low,
                   high=high, metavar=("MIN", "MAX"),
                   help=f"{pair.help}{_bounds(low, each=True)}, MIN <= MAX (default "
                        f"{_default_text(default[0])} {_default_text(default[1])})")


def _paired(kind: DisturbanceKind) -> dict[str, Ordered]:
    """Parameters given as one pair option, by name."""
    return {name: pair for pair in kind.ordered if pair.option
            for name in (pair.low, pair.high)}


def add_disturbance_options(p: argparse.ArgumentParser, kind_name: str, *,
                            only: Collection[str] | None = None,
                            defaults: Mapping[str, Value] | None = None,
                            notes: Mapping[str, str] | None = None,
                            shown_defaults: Mapping[str, str] | None = None) -> None:
    """Add the options of disturbance ``kind_name`` (``only`` some of its parameters; other
    ``defaults``; a ``note`` appended to a parameter's help; ``shown_defaults``: the text shown
    as a parameter's default where the command applies a rule instead of a value)."""
    kind = disturbance_kind(kind_name)
    defaults, notes = dict(defaults or {}), dict(notes or {})
    paired = _paired(kind)
    for param in kind.parameters:
        if only is not None and param.name not in only:
            continue
        default = defaults.get(param.name, param.default)
        note = notes.get(param.name)
        if param.name in paired:
            if paired[param.name].low == param.name:
                _add_pair(p, kind, paired[param.name], defaults)
        elif param.kind == "direction":
            # a command may apply a rule where the table has a value (the demo's push)
            _add_direction(p, param, (shown_defaults or {}).get(param.name, default), note)
        elif param.kind == "flag":
            p.add_argument(_option(param.name), action="store_true", default=bool(default),
                           help=param.help + (f"; {note}" if note else ""))
        else:
            metavar = "COUNT" if param.kind == "count" else _METAVARS.get(param.unit, "X")
            p.add_argument(_option(param.name), type=_value_type(param), default=default,
                           metavar=metavar, help=_help(param, default, note))


def disturbance_params(args: argparse.Namespace, kind_name: str, *,
                       only: Collection[str] | None = None,
                       defaults: Mapping[str, Value] | None = None) -> dict[str, Value]:
    """The parameters the options of :func:`add_disturbance_options` name (same arguments)."""
    kind = disturbance_kind(kind_name)
    defaults = dict(defaults or {})
    paired = _paired(kind)
    out: dict[str, Value] = {}
    for param in kind.parameters:
        if only is not None and param.name not in only:
            continue
        if param.name in paired:
            pair = paired[param.name]
            low, high = getattr(args, pair.option or "")
            out[param.name] = low if pair.low == param.name else high
        elif param.kind == "direction":
            vector, angle = args.direction_vector, args.direction
            out[param.name] = vector if vector is not None else \
                angle if angle is not None else defaults.get(param.name, param.default)
        elif param.kind == "flag":
            out[param.name] = float(bool(getattr(args, param.name)))
        else:
            out[param.name] = getattr(args, param.name)
    return out


def draw_disturbance(args: argparse.Namespace, kind_name: str, rng: np.random.Generator,
                     duration_s: float) -> Disturbance | None:
    """The disturbance the options of :func:`add_disturbance_options` name, for a run of
    ``duration_s`` [s]: refused if it never acts within the run
    (:func:`~rfp_sim.disturbance.specs.check_inside_run`), else drawn from ``rng``."""
    from rfp_sim.disturbance.specs import DisturbanceSpec  # NumPy: once the options parsed

    spec = DisturbanceSpec(kind_name, disturbance_params(args, kind_name))
    spec.check_inside_run(duration_s)
    return spec.draw(rng, duration_s)
