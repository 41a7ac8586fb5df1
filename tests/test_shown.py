"""A value printed beside its bound compares as printed as it does exactly."""

from __future__ import annotations

import numpy as np

from rfp_sim.sim.shown import shown_pair


def test_printed_values_keep_their_order():
    rng = np.random.default_rng(11)
    bounds = rng.choice([0.05, 50.0, 350.0, 1.0, 1e-3], 2000)
    values = bounds * (1.0 + rng.choice([-1, 1], 2000) * 10.0 ** rng.uniform(-12, -1, 2000))
    values[:5] = bounds[:5]  # equal: printed equal
    for value, bound in zip(values, bounds, strict=True):
        a, b = shown_pair(float(value), float(bound))
        assert np.sign(float(a) - float(b)) == np.sign(value - bound), (value, bound, a, b)
    assert shown_pair(307.2, 350.0) == ("307", "350")  # three digits when they suffice
