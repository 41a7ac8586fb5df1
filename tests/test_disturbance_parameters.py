"""One table of disturbance parameters: every entry point accepts and refuses the same values
with the same message — `rfp-sim scenario`, `rfp-sim demo`, `rfp-sim study --set/--sweep` and
the environment's ``disturbance_params``."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

from rfp_sim.cli import main as cli_main
from rfp_sim.cli import study as study_cli
from rfp_sim.disturbance.parameters import KINDS, Parameter
from rfp_sim.disturbance.profiles import Noise, RandomPushes
from rfp_sim.disturbance.specs import DisturbanceSpec
from rfp_sim.env.settings import EpisodeSettings
from rfp_sim.errors import RfpSimError
from rfp_sim.options.argtypes import UsageError
from rfp_sim.options.disturbance import disturbance_params, draw_disturbance
from rfp_sim.options.scenario import build_parser
from rfp_sim.study.spec import MAX_TASKS, check_axes

SCENARIOS = ("impulse", "directional", "random")


def _outside(param: Parameter) -> list[float | str]:
    """Values just outside ``param``'s bounds (and non-numbers of its kind)."""
    if param.kind == "flag":
        return [2.0, 0.5]
    if param.kind == "direction":
        return [math.nan, math.inf]
    out: list[float | str] = [math.nan]
    if not param.infinite_ok:
        out.append(math.inf)
    if param.low > -math.inf:
        out.append(param.low if param.low_open else param.low - 1.0)
    if param.high < math.inf:
        out.append(param.high if param.high_open else param.high * 10.0)
    if param.kind == "count":
        out.append(1.5)
    return out


BAD = [(kind.name, p.name, v) for kind in KINDS.values() for p in kind.parameters
       for v in _outside(p)]


def _cli_args(kind: str, name: str, text: str) -> list[str] | None:
    """The scenario options that give ``name`` the value ``text`` (None: no such option)."""
    table = KINDS[kind]
    for pair in table.ordered:
        if pair.option and name in (pair.low, pair.high):
            low, high = (str(table.parameter(n).default) for n in (pair.low, pair.high))
            values = [text, high] if name == pair.low else [low, text]
            return [f"--{pair.option.replace('_', '-')}", *values]
    if table.parameter(name).kind == "flag":
        return None
    return [f"--{name.replace('_', '-')}", text]


@pytest.mark.parametrize(("kind", "name", "value"), BAD)
def test_every_entry_point_refuses_a_value_outside_the_table(kind, name, value):
    param = KINDS[kind].parameter(name)
    message = f"{name} must be {param.requirement()}"
    with pytest.raises(RfpSimError) as spec_error:  # the environment and --set / --sweep
        EpisodeSettings(disturbance=kind, disturbance_params={name: value})
    assert message in str(spec_error.value) and repr(value) in str(spec_error.value)
    if param.kind != "direction":
        with pytest.raises(RfpSimError, match=f"sweep {name}="):
            check_axes(kind, {}, {name: [param.default, value]})
    if kind in SCENARIOS:
        argv = _cli_args(kind, name, str(value))
        if argv is not None:
            parser = build_parser(importlib.import_module(f"rfp_sim.scenarios.{kind}"))
            with pytest.raises(UsageError) as cli_error:
                parser.parse_args(["--traj", "plan.npz", *argv])
            assert message in str(cli_error.value) or "MIN must not exceed MAX" in str(
                cli_error.value)


@pytest.mark.parametrize("kind", SCENARIOS)
def test_scenario_defaults_are_the_specs(kind):
    parser = build_parser(importlib.import_module(f"rfp_sim.scenarios.{kind}"))
    args = parser.parse_args(["--traj", "plan.npz"])
    assert disturbance_params(args, kind) == DisturbanceSpec(kind).params


@pytest.mark.parametrize(("argv", "words"), [
    (["demo", "--peak", "1e9"], ["argument --peak", "peak must be", "<= 1e+06", "'1e9'"]),
    (["demo", "--peak", "-1"], ["argument --peak", ">= 0"]),
    (["demo", "--direction", "90", "--direction-vector", "1", "0", "0"],
     ["--direction-vector: not allowed with argument --direction"]),
    (["demo", "--direction-vector", "0", "0", "0"], ["direction must be", "'0 0 0'"]),
    (["scenario", "random", "--pushes", "1e9"], ["argument --pushes", "<= 10000"]),
    (["scenario", "random", "--noise-cutoff", "500"], ["argument --noise-cutoff", "< 500"]),
    (["scenario", "directional", "--end", "-1"], ["argument --end", "or inf"]),
])
def test_bad_push_options_are_one_line(argv, words, capsys):
    assert cli_main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    for word in words:
        assert word in err[0], err[0]


def test_study_cap_default_agrees_with_the_parser():
    assert study_cli.MAX_TASKS == MAX_TASKS


@pytest.mark.parametrize("seed", [0, 7])
def test_random_scenario_draws_the_pushes_and_noise_it_names(seed):
    """The table-built scenario draws the same force as the profiles' own draws with the
    options' numbers, in the same order from the same generator."""
    parser = build_parser(importlib.import_module("rfp_sim.scenarios.random"))
    args = parser.parse_args(["--traj", "plan.npz", "--pushes", "4", "--peak-range", "30", "90",
                              "--push-duration", "0.1", "0.2", "--noise-std", "3",
                              "--horizontal"])
    got = draw_disturbance(args, "random", np.random.default_rng(seed), 1.0)
    rng = np.random.default_rng(seed)
    pushes = RandomPushes.draw(rng, 4, window_s=(0.0, 1.0), peak_per_push_n=(30.0, 90.0),
                               duration_range_s=(0.1, 0.2), horizontal=True)
    noise = Noise.draw(rng, std_n=3.0, cutoff_hz=10.0, duration_s=1.0)
    t = np.linspace(0.0, 1.0, 501)
    np.testing.assert_array_equal(got.force_world(t), (pushes + noise).force_world(t))
