"""``Robot.load``'s payload: a mass as ``payload_kg`` (a default cylinder) or a ``Payload`` of
any size, one or the other; anything else is refused by name before a model is composed."""

from __future__ import annotations

import pytest

from rfp_sim.errors import ModelError
from rfp_sim.model.robot import Robot
from rfp_sim.model.scene import Payload


def test_a_mass_is_the_default_cylinder_of_that_mass():
    by_mass = Robot.load("kuka_lwr4", payload_kg=2.0)
    by_shape = Robot.load("kuka_lwr4", payload=Payload(mass_kg=2.0))
    assert by_mass.payload == Payload(mass_kg=2.0) and by_mass.payload_kg == 2.0
    assert by_mass.sha256 == by_shape.sha256  # the same composed model
    assert by_mass.mj_model.body("kuka_lwr4/rfp_payload").mass[0] == pytest.approx(2.0)


@pytest.mark.parametrize(("kwargs", "words"), [
    ({"payload": 2.0}, "payload must be a Payload, got 2.0; give a mass [kg] as payload_kg"),
    ({"payload_kg": -1.0}, "payload_kg must be a finite number >= 0 [kg], got -1.0"),
    ({"payload_kg": float("nan")}, "payload_kg must be a finite number >= 0 [kg], got nan"),
    ({"payload_kg": "2"}, "payload_kg must be a finite number >= 0 [kg], got '2'"),
    ({"payload_kg": 1.0, "payload": Payload(mass_kg=2.0)}, "give payload_kg (1 kg) or payload"),
])
def test_a_bad_payload_is_refused_by_name(kwargs, words):
    with pytest.raises(ModelError) as err:
        Robot.load("kuka_lwr4", **kwargs)
    assert words in str(err.value)
