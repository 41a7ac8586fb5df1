"""Which part of a flattened observation is which key.

``gymnasium.spaces.Dict`` sorts the keys of a plain ``dict`` (for the flattening of older
code), and ``gymnasium.spaces.flatten`` / ``gymnasium.wrappers.FlattenObservation`` concatenate
the entries in the space's order, so the flat vector of ``rfp_sim/Disturbance-v0`` is laid out
alphabetically — for n joints::

    ee_error_m (3) | f_ext_n (3) | margin_exact_n (1) | margin_pinv_n (1) | phase (1) |
    q (n) | q_ref (n) | v (n) | v_ref (n)

not in the order of the table in :mod:`rfp_sim.env.observation`. :func:`observation_slices`
reads the layout off the space itself, so it stays right whatever the order is::

    env = gymnasium.wrappers.FlattenObservation(gymnasium.make("rfp_sim/Disturbance-v0"))
    parts = observation_slices(env)
    obs, _ = env.reset(seed=0)
    margin = obs[parts["margin_exact_n"]]  # (1,) [N]
"""

from __future__ import annotations

from typing import Any

import gymnasium

from rfp_sim.errors import RfpSimError


def _dict_space(source: Any) -> gymnasium.spaces.Dict:
    """The ``Dict`` observation space of ``source`` or of the first wrapped one below it."""
    seen = source
    while True:
        if isinstance(seen, gymnasium.spaces.Dict):
            return seen
        space = getattr(seen, "single_observation_space", None)
        if space is None:
            space = getattr(seen, "observation_space", None)
        if isinstance(space, gymnasium.spaces.Dict):
            return space
        inner = getattr(seen, "env", None)
        if inner is None or inner is seen:
            raise RfpSimError(f"{source!r} has no Dict observation space (nor does any "
                              "environment it wraps); pass the environment or its Dict space")
        seen = inner


def observation_slices(source: Any) -> dict[str, slice]:
    """Key → slice of the flat vector ``gymnasium.spaces.flatten(space, obs)``, in that order.

    ``source`` is a ``Dict`` space, an environment, a vector environment (its
    ``single_observation_space``) or a wrapper (``FlattenObservation`` included) around one:
    the first ``Dict`` observation space found from the outside in is the one laid out.
    """
    space = _dict_space(source)
    out: dict[str, slice] = {}
    start = 0
    for key, sub in space.spaces.items():
        size = gymnasium.spaces.flatdim(sub)
        out[key] = slice(start, start + size)
        start += size
    return out
