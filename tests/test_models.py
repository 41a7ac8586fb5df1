"""Loading models: bundled names, user files, and every bad input of issue 2 item 4."""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from rfp_sim.cli import main
from rfp_sim.errors import (
    MissingInertialError,
    MissingSiteError,
    ModelError,
    ModelFileError,
    RfpSimError,
    UnknownRobotError,
    UnsupportedJointError,
)
from rfp_sim.model.compose import bundled_robots
from rfp_sim.model.robot import Robot

TWO_LINK = """
<mujoco model="two_link">
  <worldbody>
    <body name="base">
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <body name="l1" pos="0 0 0.1">
        <joint name="s" {joint1}/>
        {inertial1}
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
        <body name="l2" pos="0.3 0 0">
          <joint name="e" axis="0 1 0"/>
          <inertial pos="0.1 0 0" mass="0.5" diaginertia="0.001 0.004 0.004"/>
          <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02"/>
          <site name="tool" pos="0.2 0 0.01"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="s" ctrlrange="-10 10"/>
    <motor joint="e" ctrlrange="-5 5"/>
  </actuator>
</mujoco>
"""
GOOD_INERTIAL = '<inertial pos="0.15 0 0" mass="1" diaginertia="0.001 0.008 0.008"/>'


def _write(tmp_path, text, name="arm.xml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _two_link(tmp_path, joint1='axis="0 1 0"', inertial1=GOOD_INERTIAL):
    return _write(tmp_path, TWO_LINK.format(joint1=joint1, inertial1=inertial1))


def test_bundled_robots_listed():
    assert bundled_robots() == ["kuka_iiwa14", "kuka_lwr4", "kuka_lwr4_isir", "planar_3dof"]


def test_user_model_with_offset_site_loads_and_agrees(tmp_path):
    robot = Robot.load(_two_link(tmp_path), ee_site="tool")
    assert robot.joint_names == ("s", "e")
    data = robot.new_data()
    q = np.array([0.4, -0.9])
    data.qpos[:] = q
    mujoco.mj_forward(robot.mj_model, data)
    np.testing.assert_allclose(robot.ee_position(q), data.site_xpos[robot.mj_site_id],
                               atol=1e-12)
    np.testing.assert_allclose(np.array(robot.casadi.ee_position(q)).ravel(),
                               data.site_xpos[robot.mj_site_id], atol=1e-12)
    np.testing.assert_array_equal(robot.limits.tau_max, [10.0, 5.0])
    assert np.all(np.isinf(robot.limits.v_max))  # the file gives no velocity limits


@pytest.mark.parametrize(
    ("robot", "error", "words"),
    [
        ("no_such_robot", UnknownRobotError, ["unknown robot 'no_such_robot'", "kuka_lwr4",
                                              "kuka_iiwa14", "planar_3dof"]),
        ("/nonexistent/arm.xml", ModelFileError, ["not found", "/nonexistent/arm.xml"]),
    ],
)
def test_unknown_name_and_missing_file(robot, error, words):
    with pytest.raises(error) as info:
        Robot.load(robot)
    for word in words:
        assert word in str(info.value)


def test_malformed_xml(tmp_path):
    path = _write(tmp_path, "<mujoco><worldbody><body></worldbody>")
    with pytest.raises(ModelFileError, match="malformed XML"):
        Robot.load(path)


def test_body_without_inertial(tmp_path):
    path = _two_link(tmp_path, inertial1="")
    with pytest.raises(MissingInertialError, match="'l1' has no explicit <inertial>"):
        Robot.load(path, ee_site="tool")


def test_missing_ee_site_lists_sites(tmp_path):
    with pytest.raises(MissingSiteError, match=r"no end-effector site 'ee'.*tool"):
        Robot.load(_two_link(tmp_path))


@pytest.mark.parametrize("joint", ['type="slide" axis="1 0 0"', 'type="ball"'])
def test_unsupported_joints(tmp_path, joint):
    kind = "slide" if "slide" in joint else "ball"
    with pytest.raises(UnsupportedJointError, match=f"'s' is a {kind} joint"):
        Robot.load(_two_link(tmp_path, joint1=joint), ee_site="tool")


def test_free_joint(tmp_path):
    text = TWO_LINK.format(joint1='axis="0 1 0"', inertial1=GOOD_INERTIAL).replace(
        '<body name="base">', '<body name="base"><freejoint name="float"/>'
    )
    with pytest.raises(UnsupportedJointError, match="'float' is a free joint"):
        Robot.load(_write(tmp_path, text), ee_site="tool")


def test_joint_without_motor(tmp_path):
    text = TWO_LINK.format(joint1='axis="0 1 0"', inertial1=GOOD_INERTIAL).replace(
        '<motor joint="e" ctrlrange="-5 5"/>', ""
    )
    with pytest.raises(ModelError, match="joint 'e' needs exactly one <motor>"):
        Robot.load(_write(tmp_path, text), ee_site="tool")


def test_errors_share_the_root():
    for cls in (UnknownRobotError, ModelFileError, MissingInertialError, MissingSiteError,
                UnsupportedJointError):
        assert issubclass(cls, RfpSimError)


# ---------------------------------------------------------------------------- CLI
LWR4 = {
    "tau_max": [176, 176, 100, 100, 100, 38, 38],
    "v_max_deg": [110, 110, 128, 128, 204, 184, 184],
    "q_max_deg": [170, 120, 170, 120, 170, 120, 170],
}
IIWA14 = {
    "tau_max": [320, 320, 176, 176, 110, 40, 40],
    "v_max_deg": [85, 85, 100, 75, 130, 135, 135],
    "q_max_deg": [170, 120, 170, 120, 170, 120, 175],
}


@pytest.mark.parametrize(("name", "facts"), [("kuka_lwr4", LWR4), ("kuka_iiwa14", IIWA14)])
def test_info_json_limits(capsys, name, facts):
    assert main(["info", "--robot", name, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["robot"] == name and info["nq"] == 7 and len(info["joint_names"]) == 7
    np.testing.assert_allclose(info["tau_max"], facts["tau_max"], rtol=0, atol=0)
    np.testing.assert_allclose(info["tau_min"], -np.array(facts["tau_max"]), rtol=0, atol=0)
    np.testing.assert_allclose(np.rad2deg(info["v_max"]), facts["v_max_deg"], atol=1e-5)
    np.testing.assert_allclose(np.rad2deg(info["q_max"]), facts["q_max_deg"], atol=1e-5)
    np.testing.assert_allclose(np.rad2deg(info["q_min"]), -np.array(facts["q_max_deg"]),
                               atol=1e-5)
    assert set(info) >= {"robot", "nq", "joint_names", "tau_max", "tau_min", "q_min", "q_max",
                         "v_max", "mass_kg", "ee_position"}


def test_info_payload_adds_mass(capsys):
    main(["info", "--json"])
    bare = json.loads(capsys.readouterr().out)
    main(["info", "--json", "--payload", "2.5"])
    loaded = json.loads(capsys.readouterr().out)
    assert bare["robot"] == "kuka_lwr4"  # the default robot
    assert loaded["mass_kg"] == pytest.approx(bare["mass_kg"] + 2.5)
    # the straight-up arm: EE on the z axis at the flange height 0.11 + 0.2005 + 0.4 + 0.39
    # + 0.078 m (kinematics in mjcf/kuka_lwr4.xml)
    np.testing.assert_allclose(bare["ee_position"], [0, 0, 1.1785], atol=1e-12)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--robot", "nope"], "unknown robot 'nope'; bundled: kuka_iiwa14, kuka_lwr4"),
        (["--robot", "/tmp/does/not/exist.xml"], "model file not found"),
        (["--payload", "-1"], "argument --payload: must be a number >= 0"),
        (["--ee-site", "wrist"], "no end-effector site 'wrist'"),
    ],
)
def test_info_bad_input_exits_nonzero(capsys, args, message):
    assert main(["info", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.startswith("rfp-sim info: error:")


def test_console_script_exit_code(tmp_path):
    bad = _write(tmp_path, "<mujoco><worldbody>")
    proc = subprocess.run([sys.executable, "-m", "rfp_sim.cli", "info", "--robot", str(bad)],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert "malformed XML" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "rfp_sim.cli", "robots"],
                          capture_output=True, text=True, check=True)
    lines = proc.stdout.splitlines()
    assert [line.split()[0] for line in lines] == bundled_robots()
    listed = json.loads(subprocess.run([sys.executable, "-m", "rfp_sim.cli", "robots", "--json"],
                                       capture_output=True, text=True, check=True).stdout)
    assert [r["name"] for r in listed["robots"]] == bundled_robots()
    assert {r["name"]: r["variant_of"] for r in listed["robots"]}["kuka_lwr4_isir"] == "kuka_lwr4"
    assert lines[1] == "kuka_lwr4 (default)"
    assert lines[2].startswith("kuka_lwr4_isir (variant of kuka_lwr4: ")


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda tmp: _two_link(tmp, inertial1=""), "'l1' has no explicit <inertial>"),
        (lambda tmp: _two_link(tmp, joint1='type="slide" axis="1 0 0"'), "is a slide joint"),
        (lambda tmp: _two_link(tmp, joint1='type="ball"'), "is a ball joint"),
        (lambda tmp: _write(tmp, "<mujoco><worldbody><body></worldbody>"), "malformed XML"),
    ],
)
def test_info_exits_nonzero_on_each_bad_model(tmp_path, capsys, make, message):
    """Every bad model of issue 2 item 4 through the CLI: exit 2, the message on stderr."""
    path = make(tmp_path)
    assert main(["info", "--robot", str(path), "--ee-site", "tool"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.startswith("rfp-sim info: error:")


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('joint="s" ctrlrange="-10 10"', 'joint="s" ctrlrange="-10 10" gear="0"'),
         "actuator '#0' has gear 0"),
        (('ctrlrange="-5 5"', 'ctrlrange="1 5"'), "torque range [1, 5] N m"),
        (('ctrlrange="-5 5"', 'ctrlrange="-5 -2"'), "torque range [-5, -2] N m"),
        (('mass="0.5"', 'mass="inf"'), "body 'l2' has a non-finite mass"),
    ],
)
def test_degenerate_actuators_and_infinite_masses_name_the_element(tmp_path, capsys, edit,
                                                                  message):
    path = _write(tmp_path, TWO_LINK.format(joint1='axis="0 1 0"', inertial1=GOOD_INERTIAL)
                  .replace(*edit))
    assert main(["info", "--robot", str(path), "--ee-site", "tool"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err, err


def test_a_reader_that_goes_away_ends_quietly(tmp_path):
    """``rfp-sim info ... | head -1``: no BrokenPipeError traceback, exit 141 (128 + SIGPIPE)."""
    import os

    read, write = os.pipe()
    os.close(read)  # the reader is gone before the first write
    proc = subprocess.run([sys.executable, "-m", "rfp_sim.cli", "info", "--robot", "planar_3dof"],
                          stdout=write, stderr=subprocess.PIPE, text=True, check=False)
    os.close(write)
    assert proc.returncode == 141 and proc.stderr == ""


@pytest.mark.parametrize("argv, message", [
    (["--robot", "FOLDER"], "is a folder, not an MJCF file"),
    (["--robot", "kuka_lwr4_isir", "--ee-site", "nope"],
     "kuka_lwr4_isir (kuka_lwr4.xml with kuka_lwr4_isir.toml): no end-effector site 'nope'"),
])
def test_model_errors_name_what_the_user_gave(argv, message, tmp_path, capsys):
    argv = [str(tmp_path) if a == "FOLDER" else a for a in argv]
    assert main(["info", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
