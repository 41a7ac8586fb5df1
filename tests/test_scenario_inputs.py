"""Scenario inputs that would run silently wrong are refused in one line: a push that never
acts within the run, a plan tracked on an arm it was not planned for, a model too large to
compose in reasonable time."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from helpers.trajectories import min_jerk

from rfp_sim.cli import main
from rfp_sim.disturbance.specs import IMPULSE_ACTS_ABOVE, DisturbanceSpec
from rfp_sim.errors import DisturbanceError, ModelFileError
from rfp_sim.model.checks import MAX_MODEL_ELEMENTS, check_xml
from rfp_sim.model.compose import bundled_robots, resolve_model_path


@pytest.fixture(scope="module")
def lwr_plan(tmp_path_factory, lwr) -> Path:
    return min_jerk(lwr).save(tmp_path_factory.mktemp("lwr") / "lwr.npz")  # 1 s


@pytest.fixture(scope="module")
def iiwa_plan(tmp_path_factory, iiwa) -> Path:
    return min_jerk(iiwa).save(tmp_path_factory.mktemp("iiwa") / "iiwa.npz")


def _one_line(capsys, *words: str) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    for word in words:
        assert word in err[0], err[0]
    return err[0]


# a push that never acts within the run ----------------------------------------------------
def _impulse_acts(center_s: float, width_s2: float, duration_s: float) -> bool:
    """Whether exp(-(t - c)^2 / w) reaches the threshold somewhere on a fine grid of [0, D]."""
    t = np.linspace(0.0, duration_s, 200_001)
    return bool(np.max(np.exp(-((t - center_s) ** 2) / width_s2)) >= IMPULSE_ACTS_ABOVE)


@pytest.mark.parametrize(("center", "width"), [(0.5, 0.02), (1.29, 0.02), (1.31, 0.02),
                                               (5.0, 0.02), (2.0, 1.0), (3.2, 1.0)])
def test_an_impulse_is_refused_exactly_when_it_never_acts_within_the_run(center, width):
    spec = DisturbanceSpec("impulse", {"center": center, "width": width})
    if _impulse_acts(center, width, 1.0):
        spec.check_inside_run(1.0)
    else:
        with pytest.raises(DisturbanceError, match=f"center {center!r} s is outside"):
            spec.check_inside_run(1.0)


@pytest.mark.parametrize(("options", "words"), [
    (["impulse", "--center", "5"], ["center 5.0 s is outside the 1 s run", "choose center <"]),
    (["directional", "--onset", "1.5"], ["onset 1.5 s is outside the 1 s run"]),
    (["directional", "--onset", "0.5", "--end", "0.5"], ["never acts"]),
    (["directional", "--onset", "0.5", "--end", "0.2"], ["onset must not exceed end"]),
])
def test_scenario_push_outside_the_run_is_refused(lwr_plan, tmp_path, capsys, options, words):
    metrics = tmp_path / "m.json"
    code = main(["scenario", options[0], "--traj", str(lwr_plan), *options[1:],
                 "--metrics", str(metrics)])
    assert code == 2
    _one_line(capsys, *words)
    assert not metrics.exists()


def test_a_push_late_in_the_run_still_runs(lwr_plan, tmp_path):
    """Centred after the run's end but reaching 1 % of its peak inside it: it runs, and the
    force the run logs is the pulse's value at the run's last steps."""
    metrics = tmp_path / "m.json"
    assert main(["scenario", "impulse", "--traj", str(lwr_plan), "--center", "1.25",
                 "--metrics", str(metrics)]) == 0
    peak = json.loads(metrics.read_text())["max_f_ext_n"]
    last = 1.0 - 1e-3  # [s] the last logged step of a 1 s run at 1 ms
    expected = 350.0 * math.exp(-((last - 1.25) ** 2) / 0.02)
    assert peak == pytest.approx(expected, rel=0.05)  # within a step of the run's end
    assert peak >= IMPULSE_ACTS_ABOVE * 350.0


# a plan tracked on another arm ------------------------------------------------------------
@pytest.mark.parametrize("robot", ["kuka_lwr4", "kuka_lwr4_isir"])
def test_another_robot_is_refused_unless_asked(iiwa_plan, tmp_path, capsys, robot):
    metrics = tmp_path / "m.json"
    base = ["scenario", "impulse", "--traj", str(iiwa_plan), "--robot", robot,
            "--metrics", str(metrics)]
    assert main(base) == 2
    _one_line(capsys, "planned for kuka_iiwa14", f"not for --robot {robot}",
              "--allow-other-robot")
    assert not metrics.exists()
    assert main([*base, "--allow-other-robot"]) in (0, 3)  # a result either way
    assert "warning:" in capsys.readouterr().err
    assert json.loads(metrics.read_text())["robot"] != "kuka_iiwa14"


@pytest.mark.parametrize("robot", ["kuka_iiwa14", "FILE"])
def test_the_plans_own_robot_is_accepted(iiwa_plan, tmp_path, robot):
    robot = str(resolve_model_path("kuka_iiwa14")) if robot == "FILE" else robot
    metrics = tmp_path / "m.json"
    assert main(["scenario", "impulse", "--traj", str(iiwa_plan), "--robot", robot,
                 "--metrics", str(metrics)]) == 0
    assert json.loads(metrics.read_text())["robot"] == "kuka_iiwa14"


# a model too large ------------------------------------------------------------------------
def _bodies(count: int) -> str:
    return "".join(f'<body name="b{i}" pos="0 {i * 1e-3} 0"><inertial pos="0 0 0" mass="0.1" '
                   f'diaginertia="1e-4 1e-4 1e-4"/></body>' for i in range(count))


def _large_model(case: str, folder: Path) -> Path:
    base = resolve_model_path("planar_3dof").read_text()
    if case == "many-bodies":
        text = base.replace("<worldbody>", "<worldbody>" + _bodies(MAX_MODEL_ELEMENTS), 1)
    elif case == "one-body-many-geoms":
        geoms = '<geom type="sphere" size="0.01" contype="0" conaffinity="0"/>' * \
            MAX_MODEL_ELEMENTS
        text = base.replace("<worldbody>", f'<worldbody><body name="clutter"><inertial '
                            f'pos="0 0 0" mass="1" diaginertia="1 1 1"/>{geoms}</body>', 1)
    else:
        (folder / "scenery.xml").write_text(f"<mujoco><worldbody>{_bodies(MAX_MODEL_ELEMENTS)}"
                                            "</worldbody></mujoco>")
        text = base.replace("</mujoco>", '<include file="scenery.xml"/></mujoco>')
    path = folder / f"{case}.xml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("case", ["many-bodies", "one-body-many-geoms", "included"])
def test_a_model_over_the_element_cap_is_refused_before_composing(tmp_path, capsys, case):
    path = _large_model(case, tmp_path)
    assert main(["scenario", "impulse", "--robot", str(path)]) == 2
    _one_line(capsys, str(path), f"more than {MAX_MODEL_ELEMENTS} XML elements")


@pytest.mark.parametrize("name", ["kuka_lwr4", "kuka_iiwa14", "planar_3dof"])
def test_bundled_models_are_far_below_the_cap(name):
    path = resolve_model_path(name)
    assert name in bundled_robots()
    assert sum(1 for _ in ET.parse(path).iter()) < MAX_MODEL_ELEMENTS / 10
    check_xml(path)


def test_malformed_xml_is_still_named(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody></mujoco>")
    with pytest.raises(ModelFileError, match="malformed XML"):
        check_xml(bad)
