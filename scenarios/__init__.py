"""Closed-loop scenarios: ``rfp-sim scenario <name>`` or ``python -m rfp_sim.scenarios.<name>``.

Each module defines one scenario for :mod:`rfp_sim.experiment.run`: ``NAME``, ``HELP``,
``add_options(parser)`` and ``make_disturbance(args, rng, duration_s)``. Its top level imports
nothing heavy, so that ``python -m`` sets up the process before NumPy loads.
"""
