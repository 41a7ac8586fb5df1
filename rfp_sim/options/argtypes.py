"""Command-line number parsers: every number of every sub-command is checked where it is parsed.

Each function is an argparse ``type=`` (or, for pairs, an ``action=``): a bad value becomes
``argparse.ArgumentTypeError``, which argparse prints as ``argument --name: <message>`` with the
option named. ``rfp-sim`` and ``python -m rfp_sim.scenarios.*`` use only these.

.. code-block:: python

    p.add_argument("--peak", type=argtypes.non_negative, default=350.0)
    p.add_argument("--seed", type=argtypes.seed, default=0)
    p.add_argument("--intervals", type=argtypes.count(argtypes.MAX_INTERVALS), default=10)
    p.add_argument("--peak-range", type=argtypes.finite, nargs=2,
                   action=argtypes.OrderedRange)

Caps (documented in docs/robots.md):

* :data:`MAX_SIM_DURATION_S` — the simulator logs about 1 kB per 1 ms step for a 7-joint arm
  (:mod:`rfp_sim.sim.log`: fifteen (K, n) or (K, 3) float arrays), so 600 s is 0.6 GB.
* :data:`MAX_PLAN_DURATION_S` — a horizon longer than an hour is a units mistake.
* :data:`MAX_INTERVALS` — the transcription and IPOPT's exact Hessian grow linearly in the
  number of intervals N (:data:`PLAN_BYTES_PER_INTERVAL`, measured on the 7-DoF arm);
  the cap keeps a plan under :data:`PLAN_MEMORY_BUDGET_BYTES`.
* :data:`MAX_FORCE_N` — the disturbance table's bound on forces
  (:mod:`rfp_sim.disturbance.parameters`, which makes the disturbances' own options).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from typing import NoReturn

from rfp_sim.disturbance.parameters import MAX_FORCE_N as MAX_FORCE_N
from rfp_sim.errors import RfpSimError
from rfp_sim.process.interrupts import set_prog

#: Longest simulated time a scenario accepts [s].
MAX_SIM_DURATION_S = 600.0
#: Longest planning horizon T [s].
MAX_PLAN_DURATION_S = 3600.0
#: Peak resident memory a plan may need [bytes] (the cap on ``--intervals`` is derived from it).
PLAN_MEMORY_BUDGET_BYTES = 2 * 1024**3
#: Growth of a plan's peak memory per interval [bytes] (7-DoF arm, exact Hessian; rounded up).
PLAN_BYTES_PER_INTERVAL = 6 * 1024**2
#: Largest number of intervals N of a plan.
MAX_INTERVALS = PLAN_MEMORY_BUDGET_BYTES // PLAN_BYTES_PER_INTERVAL
#: Largest number of planes of g_F's inscribed cone.
MAX_CONE_PLANES = 360
#: Largest solver iteration cap.
MAX_ITERATIONS = 1_000_000
#: Largest seed (numpy's ``default_rng`` takes any non-negative integer; 2⁶³ − 1 keeps it exact).
MAX_SEED = 2**63 - 1


class UsageError(RfpSimError):
    """A command line that does not parse (an unknown option, a bad number)."""


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line: ``PROG: error: MESSAGE`` and exit 2.

    The error is raised as :class:`UsageError` for :func:`rfp_sim.process.interrupts.guarded` to
    print
    (no usage block); sub-parsers made by ``add_subparsers`` are of this class too.
    """

    def error(self, message: str) -> NoReturn:
        set_prog(self.prog)
        raise UsageError(f"{message} (see {self.prog} --help)")


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def finite(text: str) -> float:
    """Any finite real number."""
    return _number(text)


def positive(text: str) -> float:
    """A finite number > 0."""
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def non_negative(text: str) -> float:
    """A finite number >= 0."""
    value = _number(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text!r}")
    return value + 0.0  # -0.0 -> 0.0


def force_n(text: str) -> float:
    """A force magnitude [N] in [0, :data:`MAX_FORCE_N`]."""
    value = non_negative(text)
    if value > MAX_FORCE_N:
        raise argparse.ArgumentTypeError(f"must be at most {MAX_FORCE_N:g} N, got {text!r}")
    return value


def fraction(text: str) -> float:
    """A finite number in (0, 1] (a share of a model limit)."""
    value = _number(text)
    if not 0 < value <= 1:
        raise argparse.ArgumentTypeError(f"must lie in (0, 1], got {text!r}")
    return value


def share(text: str) -> float:
    """A finite number in [0, 1) (a share given up or kept back)."""
    value = _number(text)
    if not 0 <= value < 1:
        raise argparse.ArgumentTypeError(f"must lie in [0, 1), got {text!r}")
    return value + 0.0  # -0.0 -> 0.0


def _integer(text: str) -> int:
    try:
        return int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def bounded_int(low: int, high: int) -> Callable[[str], int]:
    """An integer in [low, high]; the bound is named in the message."""

    def parse(text: str) -> int:
        value = _integer(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"must be an integer from {low} to {high}, got {text!r}")
        return value

    parse.__name__ = f"integer in [{low}, {high}]"
    return parse


def count(high: int, *, low: int = 1) -> Callable[[str], int]:
    """A count in [low, high] (default low 1): pushes, intervals, episodes."""
    return bounded_int(low, high)


def non_negative_int(text: str) -> int:
    """An integer >= 0."""
    value = _integer(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}")
    return value


def seed(text: str) -> int:
    """A random seed: an integer in [0, 2⁶³ − 1]."""
    value = _integer(text)
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be an integer from 0 to 2**63 - 1, got {text!r}")
    return value


def duration(high: float) -> Callable[[str], float]:
    """A positive, finite duration [s] up to ``high``."""

    def parse(text: str) -> float:
        value = positive(text)
        if value > high:
            raise argparse.ArgumentTypeError(f"must be at most {high:g} s, got {text!r}")
        return value

    parse.__name__ = "duration"
    return parse


sim_duration = duration(MAX_SIM_DURATION_S)
plan_duration = duration(MAX_PLAN_DURATION_S)
intervals = count(MAX_INTERVALS, low=2)
iterations = count(MAX_ITERATIONS)


def angle_deg(text: str) -> float:
    """A finite angle [deg] (any value; it is taken modulo 360 where that is its meaning)."""
    return _number(text)


class OrderedRange(argparse.Action):
    """``nargs=2`` action: the pair must satisfy MIN <= MAX (each already parsed by ``type``)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: str | Sequence[object] | None, option_string: str | None = None
                 ) -> None:
        low, high = (float(v) for v in values or ())  # type: ignore[arg-type]
        if not low <= high:
            raise argparse.ArgumentError(self, f"MIN must not exceed MAX, got {low:g} {high:g}")
        setattr(namespace, self.dest, (low, high))
