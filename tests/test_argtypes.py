"""The shared CLI number parsers accept what they promise and name the option otherwise."""

from __future__ import annotations

import argparse

import pytest

from rfp_sim.options import argtypes


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="t", exit_on_error=False)
    p.add_argument("--x", type=argtypes.positive)
    p.add_argument("--k", type=argtypes.non_negative_int)
    p.add_argument("--seed", type=argtypes.seed)
    p.add_argument("--n", type=argtypes.intervals)
    p.add_argument("--dur", type=argtypes.sim_duration)
    p.add_argument("--eps", type=argtypes.share)
    p.add_argument("--range", type=argtypes.finite, nargs=2, action=argtypes.OrderedRange)
    return p


@pytest.mark.parametrize("argv, expected", [
    (["--x", "2.5"], ("x", 2.5)), (["--k", "0"], ("k", 0)), (["--seed", "7"], ("seed", 7)),
    (["--n", "2"], ("n", 2)), (["--dur", "600"], ("dur", 600.0)),
    (["--eps", "0"], ("eps", 0.0)), (["--eps", "0.999"], ("eps", 0.999)),
    (["--range", "-1", "1"], ("range", (-1.0, 1.0))), (["--range", "3", "3"], ("range", (3., 3.))),
])
def test_accepts(argv: list[str], expected: tuple[str, object]) -> None:
    assert getattr(_parser().parse_args(argv), expected[0]) == expected[1]


@pytest.mark.parametrize("argv, words", [
    (["--x", "nan"], "--x: must be a finite"), (["--x", "inf"], "--x: must be a finite"),
    (["--x", "0"], "--x: must be a positive"), (["--x", "abc"], "--x: expected a number"),
    (["--k", "-1"], "--k: must be an integer >= 0"), (["--k", "1.5"], "--k: expected an int"),
    (["--seed", "-3"], "--seed: must be an integer from 0"),
    (["--seed", str(2**63)], "--seed: must be an integer from 0"),
    (["--n", "1"], "--n: must be an integer from 2"),
    (["--n", str(argtypes.MAX_INTERVALS + 1)], "--n: must be an integer from 2"),
    (["--dur", "601"], "--dur: must be at most 600"), (["--dur", "-1"], "--dur: must be a pos"),
    (["--eps", "1"], "--eps: must lie in [0, 1)"), (["--eps", "-0.1"], "--eps: must lie in"),
    (["--range", "2", "1"], "--range: MIN must not exceed MAX"),
    (["--range", "0", "nan"], "--range: must be a finite"),
])
def test_refuses_naming_the_option(argv: list[str], words: str) -> None:
    with pytest.raises(argparse.ArgumentError) as err:
        _parser().parse_args(argv)
    assert words in str(err.value)
