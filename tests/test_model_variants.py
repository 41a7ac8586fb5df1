"""A bundled variant is its base MJCF with other link inertials, checked against hand-summed
mechanics: the total mass, the centre of mass of the arm and the inertia about joint 1."""

from __future__ import annotations

import tomllib
from importlib import resources

import mujoco
import numpy as np
import pytest

from rfp_sim.errors import ModelFileError
from rfp_sim.model.compose import bundled_robots, resolve_model_path
from rfp_sim.model.variants import ModelVariant, read_variant, variant_names

VARIANT = "kuka_lwr4_isir"


def _table() -> dict:
    return tomllib.loads(resources.files("rfp_sim.mjcf").joinpath(f"{VARIANT}.toml").read_text())


def test_variant_is_listed_and_resolves_to_its_base():
    assert VARIANT in variant_names() and VARIANT in bundled_robots()
    assert resolve_model_path(VARIANT) == resolve_model_path("kuka_lwr4")


def test_variant_keeps_the_base_kinematics_and_limits(robot_of):
    base, variant = robot_of("kuka_lwr4"), robot_of(VARIANT)
    mb, mv = base.mj_model, variant.mj_model
    for field in ("body_pos", "body_quat", "jnt_axis", "jnt_pos", "jnt_range",
                  "actuator_ctrlrange"):
        np.testing.assert_array_equal(getattr(mb, field), getattr(mv, field), err_msg=field)
    assert variant.name == VARIANT
    assert not np.allclose(mb.body_mass, mv.body_mass)


def test_variant_mechanics_equal_hand_sums_of_its_table(robot_of):
    """At q = 0 every body frame is world-aligned, so from the table alone: the arm's mass,
    its centre of mass (body origins + COM offsets) and M[0, 0] = Σ Izz + m (x² + y²)."""
    robot = robot_of(VARIANT)
    model, data = robot.mj_model, robot.new_data()
    mujoco.mj_forward(model, data)
    masses, coms, m00 = [], [], 0.0
    for body, row in _table()["inertial"].items():
        origin = data.xpos[model.body(robot.composed.prefix + body).id]  # axes = world at q=0
        com = origin + np.asarray(row["pos"])
        masses.append(row["mass"])
        coms.append(com)
        m00 += row["fullinertia"][2] + row["mass"] * (com[0] ** 2 + com[1] ** 2)
    link1 = model.body(robot.composed.prefix + "link1").id
    assert model.body_subtreemass[link1] == pytest.approx(sum(masses), rel=1e-12)
    np.testing.assert_allclose(data.subtree_com[link1],
                               np.average(coms, axis=0, weights=masses), atol=1e-12)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    assert full[0, 0] == pytest.approx(m00, rel=1e-9)
    np.testing.assert_allclose(robot.mass_matrix(np.zeros(robot.nq)), full, atol=1e-9)


def _variant_file(tmp_path, text: str):
    path = tmp_path / "v.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, message", [
    ('base = "nope"\n[inertial.link1]\npos=[0,0,0]\nmass=1\nfullinertia=[1,1,1,0,0,0]',
     "base 'nope' is not a bundled MJCF; bundled: kuka_iiwa14, kuka_lwr4"),
    ('base = "kuka_lwr4"\n', "no [inertial.BODY] tables"),
    ('base = "kuka_lwr4"\n[inertial.link1]\npos=[0,0]\nmass=1\nfullinertia=[1,1,1,0,0,0]',
     "inertial.link1.pos must be a list of 3 finite numbers"),
    ('base = "kuka_lwr4"\n[inertial.link1]\npos=[0,0,0]\nmass=-1\nfullinertia=[1,1,1,0,0,0]',
     "inertial.link1.mass must be positive"),
    ('base = "kuka_lwr4"\n[inertial.link1]\npos=[0,0,0]\nmass=1\n', "exactly pos, mass"),
    ('base = ', "not a readable TOML file"),
])
def test_malformed_variant_files_are_refused_in_one_line(tmp_path, text, message):
    with pytest.raises(ModelFileError, match=None) as err:
        read_variant(_variant_file(tmp_path, text))
    assert message in str(err.value) and "\n" not in str(err.value)


def test_variant_naming_a_missing_body_lists_the_bodies(tmp_path):
    from dm_control import mjcf

    variant = read_variant(_variant_file(
        tmp_path, 'base = "kuka_lwr4"\n[inertial.elbow]\npos=[0,0,0]\nmass=1\n'
                  'fullinertia=[1,1,1,0,0,0]'))
    assert isinstance(variant, ModelVariant)
    root = mjcf.from_path(str(resolve_model_path("kuka_lwr4")))
    with pytest.raises(ModelFileError, match="body 'elbow' is not in kuka_lwr4; its bodies: "
                                             "base, link1"):
        variant.apply(root)
