"""Every class of user mistake through the real command line.

For each case: exit code 2 (130/143 for signals), one line on stderr naming the problem, no
``Traceback``, no output or temporary file left behind, the inputs byte-for-byte unchanged.
Two cases of each class run ``rfp-sim`` / ``python -m rfp_sim.scenarios.*`` in a subprocess; the
others call the same entry points in this process (the start-up costs seconds per process).
"""

from __future__ import annotations

import importlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers.trajectories import min_jerk

from rfp_sim.cli import main
from rfp_sim.experiment.run import main as scenario_main
from rfp_sim.model.robot import Robot

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory) -> Path:
    return min_jerk(Robot.load("kuka_lwr4")).save(tmp_path_factory.mktemp("in") / "plan.npz")


@pytest.fixture
def run(tmp_path, capsys, monkeypatch, request):
    """Run a command line in ``tmp_path``: in a subprocess for the test's first two cases."""
    in_subprocess = request.node.callspec.indices[next(iter(request.node.callspec.indices))] < 2

    def go(argv: list[str]) -> subprocess.CompletedProcess:
        if in_subprocess:
            cmd = [sys.executable, "-m", *argv[1:]] if argv[0] == "python-m" else argv
            return subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path,
                                  timeout=300)
        monkeypatch.chdir(tmp_path)
        if argv[0] == "python-m":
            module = importlib.import_module(argv[1])
            code = scenario_main(module, argv[2:])
        else:
            code = main(argv[1:])
        captured = capsys.readouterr()
        return subprocess.CompletedProcess(argv, code, captured.out, captured.err)
    return go


def _refused(proc: subprocess.CompletedProcess, *words: str, code: int = 2) -> None:
    assert proc.returncode == code, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    for word in words:
        assert word in lines[0], lines[0]


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# §3: numbers are checked where they are parsed -------------------------------------------
@pytest.mark.parametrize(("argv", "words"), [
    (["rfp-sim", "plan", "--objective", "gA", "--intervals", "100000", "--out", "p.npz"],
     ["argument --intervals", "from 2 to"]),
    (["rfp-sim", "plan", "--objective", "gA", "--duration", "inf", "--out", "p.npz"],
     ["argument --duration", "finite"]),
    (["rfp-sim", "scenario", "random", "--traj", "PLAN", "--seed", "-1"], ["--seed", "from 0 to"]),
    (["rfp-sim", "scenario", "random", "--traj", "PLAN", "--peak-range", "150", "20"],
     ["--peak-range", "MIN must not exceed MAX"]),
    (["rfp-sim", "scenario", "directional", "--traj", "PLAN", "--duration", "1e9"],
     ["--duration", "at most 600"]),
    (["python-m", "rfp_sim.scenarios.impulse", "--traj", "PLAN", "--peak", "nan"], ["--peak", "finite"]),
    (["python-m", "rfp_sim.scenarios.directional", "--traj", "PLAN", "--magnitude", "-5"],
     ["--magnitude", ">= 0"]),
    (["rfp-sim", "plan", "--objective", "gF", "--direction-vector", "1", "0", "0",
      "--direction-vector-end", "0", "0", "nan", "--out", "p.npz"],
     ["argument --direction-vector-end", "finite"]),
])
def test_bad_numbers_name_the_option(plan_file, tmp_path, run, argv, words):
    argv = [str(plan_file) if a == "PLAN" else a for a in argv]
    _refused(run(argv), *words)
    assert _files(tmp_path) == []


def _direction_file(case: str, folder: Path) -> tuple[list[str], list[str]]:
    """(extra options, words of the message) for one bad --direction-file (--intervals 4)."""
    rows = folder / "dirs.txt"
    text = {"bad-row": "0 0 -1\n0 0 -1\n0 zero -1\n", "non-finite": "0 0 -1\n0 inf -1\n",
            "zero": "0 0 -1\n0 0 0  # none\n", "too-few-rows": "# x y z\n0 0 -1\n\n0 0 -1\n",
            "with-vector": "0 0 -1\n" * 5}.get(case)
    if text is not None:
        rows.write_text(text)
    words = {"missing": ["--direction-file", "no such file"],
             "directory": ["--direction-file", "not a regular file"],
             "binary": ["--direction-file", "not a text file"],
             "bad-row": ["dirs.txt: line 3", "expected three numbers", "0 zero -1"],
             "non-finite": ["line 2", "finite"], "zero": ["line 2", "(0, 0, 0)"],
             "too-few-rows": ["expected 5 rows", "got 2"],
             "with-vector": ["--direction-file or --direction-vector", "not both"]}[case]
    if case == "directory":
        rows.mkdir()
    elif case == "binary":
        rows.write_bytes(b"\x80\xff\x00 0 -1\n")
    extra = ["--direction-vector", "0", "0", "-1"] if case == "with-vector" else []
    return ["--direction-file", str(rows), *extra], words


@pytest.mark.parametrize("case", ["bad-row", "missing", "directory", "binary", "non-finite",
                                  "zero", "too-few-rows", "with-vector"])
def test_bad_direction_files_name_the_file_and_line(tmp_path, run, case):
    options, words = _direction_file(case, tmp_path)
    existing = _files(tmp_path)
    _refused(run(["rfp-sim", "plan", "--objective", "gF", "--intervals", "4", *options,
                  "--out", "gf.npz"]), *words)
    assert _files(tmp_path) == existing  # no plan, no temporary file


# §2: outputs never destroy anything -------------------------------------------------------
def _outputs_case(case: str, folder: Path, plan: Path) -> tuple[list[str], list[str]]:
    """(output options, words of the message) for one bad output."""
    if case == "input-as-output":
        return ["--metrics", str(plan)], ["--metrics", "is the input --traj"]
    if case == "two-outputs-one-file":
        return ["--metrics", "x.out", "--rrd", "x.out"], ["--metrics and --rrd", "same file"]
    if case == "directory":
        (folder / "d").mkdir()
        return ["--metrics", "d"], ["cannot write d", "directory"]
    if case == "fifo":
        os.mkfifo(folder / "pipe")
        return ["--rrd", "pipe"], ["cannot write pipe", "FIFO"]
    if case == "device":
        return ["--metrics", os.devnull], ["cannot write /dev/null", "device"]
    if case == "parent-is-a-file":
        (folder / "f").write_text("x")
        return ["--metrics", "f/m.json"], ["cannot write f/m.json"]
    assert case == "name-too-long"
    return ["--metrics", "m" * 300 + ".json"], ["cannot write", "too long"]


@pytest.mark.parametrize("case", ["input-as-output", "two-outputs-one-file", "directory", "fifo",
                                  "device", "parent-is-a-file", "name-too-long"])
def test_bad_outputs_are_refused_before_work(plan_file, tmp_path, run, case):
    before = plan_file.read_bytes()
    outputs, words = _outputs_case(case, tmp_path, plan_file)
    existing = _files(tmp_path)
    _refused(run(["rfp-sim", "scenario", "impulse", "--traj", str(plan_file), *outputs]),
             *words)
    assert plan_file.read_bytes() == before
    assert _files(tmp_path) == existing  # no temporary file, nothing replaced
    assert os.path.exists(os.devnull) and not Path(os.devnull).is_file()


# §4: trajectory files are validated in one place ------------------------------------------
def _bad_plan(case: str, src: Path, path: Path) -> list[str]:
    with np.load(src) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    words = {"complex": ["member 'tau'", "complex"], "bytes": ["member 'q'", "raw bytes"],
             "payload-string": ["meta field 'payload_kg'", "'2'"],
             "task-not-object": ["meta field 'task'", "an object"],
             "board-unknown-key": ["task.whiteboard", "unknown keys ['colour']"],
             "outside-joint-range": ["leaves the limits", "q[3] of joint a2"]}[case]
    if case == "complex":
        arrays["tau"] = arrays["tau"] + 1j
    elif case == "bytes":
        arrays["q"] = np.frombuffer(arrays["q"].tobytes(), dtype="V8").reshape(arrays["q"].shape)
    elif case == "payload-string":
        meta["payload_kg"] = "2"
    elif case == "task-not-object":
        meta["task"] = "whiteboard"
    elif case == "board-unknown-key":
        meta["task"] = {"whiteboard": {"colour": "white"}}
    else:
        arrays["q"] = arrays["q"].copy()
        arrays["q"][3, 1] = 3.0  # [rad], beyond the LWR4+'s ±2.09 rad at a2
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(path, **arrays)
    return words


@pytest.mark.parametrize("case", ["complex", "bytes", "payload-string", "task-not-object",
                                  "board-unknown-key", "outside-joint-range"])
def test_bad_plan_files_name_the_field(plan_file, tmp_path, run, case):
    bad = tmp_path / "bad.npz"
    words = _bad_plan(case, plan_file, bad)
    before = bad.read_bytes()
    _refused(run(["rfp-sim", "margins", str(bad)]), *words)
    assert bad.read_bytes() == before and _files(tmp_path) == ["bad.npz"]


# §5: Ctrl-C and SIGTERM --------------------------------------------------------------------
# A signal either lands during start-up (a short fixed delay, long before the imports of a
# plan are done) or once the work has visibly begun: the planner's first progress line, or a
# 600 s simulation a few seconds in. Waiting for the progress line instead of a fixed delay
# keeps the case from racing a fast solve on an idle machine.
PLAN_ARGV = ["rfp-sim", "plan", "--objective", "gA", "--intervals", "60", "--out", "out/p.npz"]
PROGRESS = "plan gA:"


@pytest.mark.parametrize(("argv", "sig", "when"), [
    (PLAN_ARGV, signal.SIGINT, 1.0),
    # inside the solve: the native solver must not print its own warning (held signal)
    ([*PLAN_ARGV, "--verbose"], signal.SIGINT, "progress"),
    ([*PLAN_ARGV, "--verbose"], signal.SIGTERM, "progress"),
    ([*PLAN_ARGV, "--verbose", "--solver", "sqp"], signal.SIGINT, "progress"),
    (["python-m", "rfp_sim.scenarios.random", "--traj", "PLAN", "--duration", "600", "--metrics",
      "out/m.json"], signal.SIGINT, 6.0),
    # mid-report (planning, without the cache): no partial report is left in the folder
    (["rfp-sim", "reproduce", "--out", "out", "--quick", "--no-cache", "--quiet"],
     signal.SIGINT, 10.0),
])
def test_signals_end_in_one_line_and_leave_nothing(plan_file, tmp_path, argv, sig, when):
    argv = [str(plan_file) if a == "PLAN" else a for a in argv]
    cmd = [sys.executable, "-m", *argv[1:]] if argv[0] == "python-m" else argv
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)
    seen: list[str] = []
    if when == "progress":
        assert proc.stderr is not None
        while not any(line.startswith(PROGRESS) and line.split()[2].isdigit() for line in seen):
            line = proc.stderr.readline()
            assert line, f"exited before its first iteration: {seen}"
            seen.append(line)
    else:
        time.sleep(float(when))
    proc.send_signal(sig)
    _, rest = proc.communicate(timeout=120)
    lines = [x for x in [*seen, *rest.splitlines()] if x.strip()]
    # the report's §7.1 active-set solves print CasADi's LDL warnings on their own (also
    # without a signal); they are not the interrupt's output
    noise = ("CasADi - ",) if "reproduce" in argv else ()
    others = [x for x in lines if not x.startswith((PROGRESS, *noise))]
    done = subprocess.CompletedProcess(cmd, proc.returncode, "", "\n".join(others))
    word = "interrupted" if sig == signal.SIGINT else "terminated"
    _refused(done, word, code=128 + sig)
    assert "Traceback" not in rest
    assert not (tmp_path / "out").exists() or _files(tmp_path / "out") == []


def test_command_lines_run_openblas_single_threaded_unless_told(monkeypatch):
    """The entry points set OPENBLAS_NUM_THREADS=1 for themselves and their children and keep
    a value the user set; importing the library (the command line's modules and the scenario
    scripts included) sets nothing and installs no signal handler."""
    import signal
    import subprocess

    from rfp_sim.process.blas_threads import OPENBLAS_THREADS_VARIABLE
    from rfp_sim.process.command_line import start_command_line

    probe = ("import os, signal, sys; import rfp_sim.cli, scenarios.impulse, scenarios.random, "
             "rfp_sim.experiment.run; print(os.environ.get('OPENBLAS_NUM_THREADS'), "
             "signal.getsignal(signal.SIGTERM) is signal.SIG_DFL, 'numpy' in sys.modules)")
    env = {k: v for k, v in os.environ.items() if k != OPENBLAS_THREADS_VARIABLE}
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    assert out == ["None", "True", "False"]  # nothing set, nothing installed, NumPy not loaded
    monkeypatch.delenv(OPENBLAS_THREADS_VARIABLE, raising=False)
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        start_command_line("rfp-sim test")
        assert os.environ[OPENBLAS_THREADS_VARIABLE] == "1"
        monkeypatch.setenv(OPENBLAS_THREADS_VARIABLE, "4")
        start_command_line("rfp-sim test")
        assert os.environ[OPENBLAS_THREADS_VARIABLE] == "4"
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
