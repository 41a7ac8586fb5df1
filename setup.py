"""The compiled physics steps (rfp_sim/sim/_kernel.c), state margins
(rfp_sim/polytope/_margins.c) and environment step summary (rfp_sim/env/_step_summary.c):
built with the package where a C compiler is present; optional, so an install without one goes
on and those run in Python."""

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext


class BuildWithoutContraction(build_ext):
    """The kernels repeat the Python code's floating-point operations in their order: no fused
    multiply-adds (GCC and Clang may contract a * b + c by default; MSVC does not unless asked
    with /fp:contract), whatever the platform's compiler."""

    def build_extension(self, ext: Extension) -> None:
        if self.compiler.compiler_type != "msvc":
            ext.extra_compile_args = ["-O2", "-ffp-contract=off"]
        super().build_extension(ext)


setup(ext_modules=[Extension(name, [path], depends=["rfp_sim/_compiled.h"], optional=True)
                   for name, path in (("rfp_sim.sim._kernel", "rfp_sim/sim/_kernel.c"),
                                      ("rfp_sim.polytope._margins",
                                       "rfp_sim/polytope/_margins.c"),
                                      ("rfp_sim.env._step_summary",
                                       "rfp_sim/env/_step_summary.c"))],
      cmdclass={"build_ext": BuildWithoutContraction})
