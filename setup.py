"""The compiled physics steps (rfp_sim/sim/_kernel.c) and state margins
(rfp_sim/polytope/_margins.c): built with the package where a C compiler is present; optional,
so an install without one goes on and those run in Python."""

import sys

from setuptools import Extension, setup

# The kernel repeats the Python loop's floating-point operations in their order: no fused
# multiply-adds (GCC and Clang may contract a * b + c by default; MSVC does not by default).
FLAGS = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off"]

setup(ext_modules=[Extension(name, [path], extra_compile_args=FLAGS, optional=True)
                   for name, path in (("rfp_sim.sim._kernel", "rfp_sim/sim/_kernel.c"),
                                      ("rfp_sim.polytope._margins",
                                       "rfp_sim/polytope/_margins.c"))])
