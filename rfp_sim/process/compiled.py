"""Loading the package's compiled modules (``_kernel.c``, ``_margins.c``,
``_step_summary.c``) through ctypes.

Each is an optional extension module that ``pip install .`` builds where a C compiler is
present; it exports a plain C entry point and ``<entry>_abi``, which reports the sizes of the
structs its entry point takes. :func:`load_compiled` returns the entry point only where the
module imports, loads, exports both names and reports the sizes ctypes lays out (a module
built from another version of its C file is not used: one warning, then the Python code
runs); :func:`compiled_allowed` is the one switch, ``RFP_SIM_KERNEL=0`` in the environment,
that keeps every caller on its Python code.
"""

from __future__ import annotations

import ctypes
import importlib
import os
import warnings
from collections.abc import Sequence
from typing import Any

#: The most joints of an arm the compiled modules take (``RFP_MAX_JOINTS`` of
#: ``rfp_sim/_compiled.h``); callers send more to their Python code.
MAX_JOINTS = 64


def compiled_allowed() -> bool:
    """The compiled code may run (``RFP_SIM_KERNEL`` is not ``0``)."""
    return os.environ.get("RFP_SIM_KERNEL", "1") != "0"


def load_compiled(module: str, entry: str, structs: Sequence[type[ctypes.Structure]]
                  ) -> Any:
    """The C function ``entry`` of the compiled module ``module`` (a dotted name; a ctypes
    function pointer whose ``argtypes`` the caller sets), or None where it is not built, does
    not load, or does not take ``structs`` as ctypes lays them out (module docstring)."""
    try:
        built = importlib.import_module(module)
    except ImportError:
        return None
    path = str(built.__file__)
    try:
        lib = ctypes.CDLL(path)
        sizes = (ctypes.c_int * 8)()
        count = getattr(lib, f"{entry}_abi")(sizes)
        function = getattr(lib, entry)
    except (OSError, AttributeError):  # a library that does not load or export the names
        return None
    if count != len(structs) or list(sizes[:count]) != [ctypes.sizeof(s) for s in structs]:
        warnings.warn(f"{path} was built from another version of its C source; the Python "
                      "code runs instead (reinstall the package to rebuild it)",
                      RuntimeWarning, stacklevel=2)
        return None
    return function
