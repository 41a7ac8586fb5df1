"""Disturbance studies: Monte Carlo over plans × seeded disturbances × settings, on local
processes or a Dask cluster, resumable, written as Parquet, CSV, a summary and plots
(application layer: it may import planners, controllers and scenarios).

``rfp-sim study`` is the command line; :func:`run_study` the Python API.
"""

from rfp_sim.study.run_study import execute as execute
from rfp_sim.study.run_study import make_spec as make_spec
from rfp_sim.study.run_study import run_study as run_study
from rfp_sim.study.spec import StudySpec as StudySpec
