"""One OpenBLAS thread for the command lines and benchmarks, unless the user chose otherwise.

The planner's and the polytopes' matrices are small (3 × 7 Jacobians, a few hundred polytope
rows, an NLP of a few hundred variables): a multi-threaded BLAS gains nothing on them, but its
worker threads spin between calls, spending CPU time for no gain in wall time, and two such
processes side by side (a study, the benchmark's grid) slow each other down for nothing.
NumPy's and CasADi's OpenBLAS (MUMPS under IPOPT) both read ``OPENBLAS_NUM_THREADS`` when
they load, so :func:`single_threaded_blas` must run before either is imported; the entry
points call it first
(:func:`~rfp_sim.process.command_line.start_command_line`). A library user's process is left
alone (call it yourself, or set the variable, before importing NumPy).
"""

from __future__ import annotations

import os

#: Environment variable read by OpenBLAS when it loads.
OPENBLAS_THREADS_VARIABLE = "OPENBLAS_NUM_THREADS"


def single_threaded_blas() -> None:
    """Set ``OPENBLAS_NUM_THREADS=1`` unless it is set (child processes inherit it)."""
    os.environ.setdefault(OPENBLAS_THREADS_VARIABLE, "1")
