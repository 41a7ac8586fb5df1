"""Test helpers: independent oracles (:mod:`helpers.oracles`), hand-made trajectories
(:mod:`helpers.trajectories`) and random polytope cases (:mod:`helpers.polytope_cases`)."""
