"""``simulate`` as it was before the stepping core (:class:`rfp_sim.sim.ClosedLoop`) was split
out, for side-by-side timing in ``benchmarks/study.py``.

The old single-loop ``rfp_sim/sim/runner.py`` is read from git history (commit ``BEFORE``) and
executed with today's imports of the names it uses (the controller base, margins and log have
moved or been renamed since). Needs a git checkout; :func:`load` returns None otherwise.
"""

from __future__ import annotations

import subprocess
from collections.abc import Callable
from pathlib import Path

BEFORE = "0eaab57"
_PATH = "rfp_sim/sim/runner.py"
_ROOT = Path(__file__).resolve().parents[1]
#: Names changed since ``BEFORE`` in the code the old loop calls.
_RENAMED = (("tau_nominal=", "tau_required="), ("margins.exact_n", "margins.margin_exact_n"),
            ("margins.pinv_n", "margins.margin_pinv_n"),
            ("Margins(nan, nan.copy(), np.zeros(done, dtype=bool))", "Margins.undefined(done)"),
            ("inside_exact=margins.inside_exact,", "inside_exact=margins.inside_exact, "
             "directional_margin_exact_n=margins.directional_margin_exact_n, "
             "directional_margin_pinv_n=margins.directional_margin_pinv_n,"))


def load() -> Callable[..., object] | None:
    """The old ``simulate`` function, or None if the old source cannot be read or run."""
    try:
        source = subprocess.run(["git", "-C", str(_ROOT), "show", f"{BEFORE}:{_PATH}"],
                                check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    from rfp_sim import sim
    from rfp_sim.errors import SimulationError
    from rfp_sim.margins import StateMargins, state_margins
    from rfp_sim.robot import Robot
    from rfp_sim.trajectory import Trajectory

    keep = [line for line in source.splitlines()
            if not line.startswith(("from controllers", "from rfp_sim"))]
    code = "\n".join(keep)
    for old, new in _RENAMED:
        code = code.replace(old, new)
    names: dict[str, object] = {
        "__name__": "simulate_before", "Controller": object, "TorqueSaturation": object,
        "SimulationError": SimulationError, "Robot": Robot, "SimConfig": sim.SimConfig,
        "DivergenceMonitor": sim.DivergenceMonitor, "SimLog": sim.SimLog,
        "Margins": StateMargins, "state_margins": state_margins, "Trajectory": Trajectory}
    try:
        exec(compile(code, f"{BEFORE}:{_PATH}", "exec"), names)
    except (ImportError, NameError, SyntaxError):
        return None
    fn = names.get("simulate")
    return fn if callable(fn) else None
