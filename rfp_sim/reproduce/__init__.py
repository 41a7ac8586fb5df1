"""``rfp-sim reproduce``: the paper's experiments and the margins checked against physics.

Each part of the report is a *section* (:mod:`.section`): a function of a
:class:`~rfp_sim.reproduce.section.Context` that writes its figures into the output folder and
returns a :class:`~rfp_sim.reproduce.section.SectionResult` (tables, figure names, raw
numbers, verdicts). The report writer renders every section's tables into ``README.md`` and
``<table>.csv`` from the same rows that go into ``results.json``, so what the README prints is
what the JSON holds.

This package is part of the application layer (it plans, simulates and runs studies); nothing
below the command line imports it.
"""
