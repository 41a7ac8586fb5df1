"""What a command line does first: one-line signal handling, one OpenBLAS thread.

The entry points (``rfp-sim``, ``python -m rfp_sim``, ``python -m rfp_sim.scenarios.<name>``) call
:func:`start_command_line` before they import NumPy, CasADi or MuJoCo: OpenBLAS reads its
thread count when it loads, and a Ctrl-C while those modules import should end in one line too.
Importing any module of the library changes neither.
"""

from __future__ import annotations

import rfp_sim.process.interrupts as interrupts
from rfp_sim.process.blas_threads import single_threaded_blas


def start_command_line(prog: str) -> None:
    """Install the one-line handlers of SIGINT/SIGTERM (:func:`rfp_sim.process.interrupts.
    install`, once per process: the first entry point names the program) and run OpenBLAS
    with one thread unless the user chose otherwise (:func:`single_threaded_blas`)."""
    if not interrupts.handlers_installed():
        interrupts.install(prog)
    single_threaded_blas()
