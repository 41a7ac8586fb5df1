"""The viewer checks end to end, in a real viewer: they pass on a recording and fail on one whose
plots are drawn empty (every time axis moved off the data).

Opt-in: they start the native viewer under Xvfb or the web viewer in headless Chromium, with
software rendering, which takes minutes on a small machine. Run them with
``RFP_SIM_VIEWER_CHECKS=1 pytest tests/test_viewer_checks.py``; each skips when its programs
(``xvfb-run``, ``chromium``, ``rerun``, the websockets package) are missing.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers.trajectories import min_jerk

import rfp_sim.recording.layout as layout
from rfp_sim.controllers import ComputedTorque, design_gains
from rfp_sim.disturbance.profiles import Impulse
from rfp_sim.recording import RunRecord, write_recording
from rfp_sim.sim import simulate

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(os.environ.get("RFP_SIM_VIEWER_CHECKS") != "1",
                                reason="opt-in (minutes): set RFP_SIM_VIEWER_CHECKS=1")
CHECKS = {
    "native": ("viewer_check_native.py", ("xvfb-run", "rerun"), ()),
    "web": ("viewer_check.py", ("chromium", "rerun"), ("websockets",)),
}


@pytest.fixture(scope="module")
def recordings(lwr, tmp_path_factory):
    """A recording, and the same with every plot's time axis 10 s past the data."""
    traj = min_jerk(lwr)
    ctrl = ComputedTorque(lwr, design_gains(50.0, 1.0, lwr.nq, integral=True))
    run = RunRecord("run", simulate(lwr, traj, ctrl, Impulse(0.0, 300.0)), traj, "test")
    folder = tmp_path_factory.mktemp("viewer")
    good = write_recording(folder / "good.rrd", lwr, [run])
    axis = layout._time_axis
    try:
        layout._time_axis = lambda start, end: axis(start + 10.0, end + 10.0)
        empty = write_recording(folder / "empty.rrd", lwr, [run])
    finally:
        layout._time_axis = axis
    return good, empty


@pytest.mark.parametrize("kind", sorted(CHECKS))
def test_check_passes_a_recording_and_fails_on_empty_plots(kind, recordings, tmp_path):
    script, programs, modules = CHECKS[kind]
    missing = [p for p in programs if shutil.which(p) is None]
    missing += [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        pytest.skip(f"{kind} viewer check needs {', '.join(missing)}")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *sys.path])}
    for rrd, code, says in ((recordings[0], 0, "OK: the viewer shows the recording"),
                            (recordings[1], 1, "is empty")):
        done = subprocess.run(
            [sys.executable, str(ROOT / "docs" / script), str(rrd), "--out",
             str(tmp_path / f"{rrd.stem}.png"), "--timeout", "900"],
            capture_output=True, text=True, env=env, timeout=1200, check=False)
        assert done.returncode == code, done.stdout + done.stderr
        assert says in done.stdout
        assert (tmp_path / f"{rrd.stem}.png").stat().st_size > 10_000  # a screenshot
