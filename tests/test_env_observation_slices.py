"""``observation_slices``: the key of each part of the flattened observation, checked against
``gymnasium.spaces.flatten`` and the ``FlattenObservation`` wrappers."""

from __future__ import annotations

from pathlib import Path

import gymnasium
import numpy as np
import pytest

import rfp_sim  # noqa: F401  (registers rfp_sim/Disturbance-v0)
from rfp_sim.env import observation_slices
from rfp_sim.env.observation import KEYS
from rfp_sim.errors import RfpSimError
from rfp_sim.registration import ENV_ID

PLAN = Path(__file__).parent / "data" / "sim_reference_ge.npz"  # a g_E plan, 1 s


@pytest.fixture(scope="module")
def env():
    env = gymnasium.make(ENV_ID, trajectory=str(PLAN), disturbance="random",
                         action_period_s=0.05)
    yield env
    env.close()


def test_each_slice_of_the_flat_vector_holds_its_key(env):
    """After a few pushed steps every entry differs from the next key's, so a wrong offset
    shows; the flat vector is gymnasium's own flattening of the Dict."""
    space = env.observation_space
    env.reset(seed=3)
    env.action_space.seed(3)
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
    flat = gymnasium.spaces.flatten(space, obs)
    parts = observation_slices(env)
    assert list(parts) == sorted(KEYS)  # the documented (alphabetical) order
    assert sum(s.stop - s.start for s in parts.values()) == flat.shape[0]
    for key, part in parts.items():
        np.testing.assert_array_equal(flat[part], obs[key].ravel())
    assert observation_slices(space) == parts


def test_flatten_wrappers_keep_the_layout(env):
    single = gymnasium.wrappers.FlattenObservation(env)
    parts = observation_slices(single)
    assert parts == observation_slices(env)
    flat, _ = single.reset(seed=5)
    q0 = single.unwrapped.parts.trajectory.q[0]
    np.testing.assert_allclose(flat[parts["q"]], q0, atol=1e-6)  # float32 of the start node
    assert flat[parts["phase"]][0] == 0.0
    envs = gymnasium.wrappers.vector.FlattenObservation(gymnasium.make_vec(
        ENV_ID, num_envs=2, vectorization_mode="sync", trajectory=str(PLAN),
        action_period_s=0.05))
    assert observation_slices(envs) == parts
    batch, _ = envs.reset(seed=5)
    np.testing.assert_array_equal(batch[1, parts["q"]], flat[parts["q"]])
    envs.close()


def test_a_source_without_a_dict_space_is_an_error():
    box = gymnasium.spaces.Box(-1.0, 1.0, shape=(3,))
    with pytest.raises(RfpSimError, match="no Dict observation space"):
        observation_slices(box)
