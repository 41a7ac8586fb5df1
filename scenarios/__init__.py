"""Closed-loop scenarios: ``python -m scenarios.<name>`` or ``rfp-sim scenario <name>``."""

from rfp_sim.blas_threads import single_threaded_blas
from rfp_sim.interrupts import install_for_entry_point

install_for_entry_point("scenarios")  # before the heavy imports: Ctrl-C there is one line too
single_threaded_blas(only_command_line=True)  # before NumPy and CasADi load OpenBLAS
