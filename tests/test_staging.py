"""Hidden work folders: a SIGKILLed run's folder is removed by the next run, a live run's is
not, nor a symlink, a file or an unrelated folder; the report's files exclude the lock."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from rfp_sim.process.staging import LOCK_NAME, ORPHAN_AGE_S, staging_folder, stale_folders
from rfp_sim.reproduce.report import STAGING_PREFIX, run_report
from rfp_sim.reproduce.section import Context, SectionResult

PREFIX = ".work"

# Enter a staging folder in PARENT, print its path, then: "kill" SIGKILLs itself (what a
# kill -9 or the OOM killer does), "hold" waits until stdin closes.
_SCRIPT = textwrap.dedent("""
    import os, signal, sys
    from pathlib import Path
    from rfp_sim.process.staging import staging_folder

    with staging_folder(Path(sys.argv[1]), sys.argv[2]) as folder:
        (folder / "partial.csv").write_text("half")
        print(folder, flush=True)
        if sys.argv[3] == "kill":
            os.kill(os.getpid(), signal.SIGKILL)
        sys.stdin.read()
""")


def _start(parent: Path, mode: str) -> tuple[subprocess.Popen, Path]:
    proc = subprocess.Popen([sys.executable, "-c", _SCRIPT, str(parent), PREFIX, mode],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert proc.stdout is not None
    return proc, Path(proc.stdout.readline().strip())


def test_a_killed_runs_folder_is_removed_by_the_next_run(tmp_path):
    proc, left = _start(tmp_path, "kill")
    assert proc.wait(timeout=60) == -signal.SIGKILL
    assert (left / "partial.csv").is_file()  # what a kill leaves behind
    with staging_folder(tmp_path, PREFIX) as mine:
        assert not left.exists() and mine.is_dir()
    assert list(tmp_path.iterdir()) == []


def test_a_live_runs_folder_is_kept(tmp_path):
    proc, live = _start(tmp_path, "hold")
    try:
        with staging_folder(tmp_path, PREFIX) as mine:
            assert (live / "partial.csv").is_file() and mine != live
        assert stale_folders(tmp_path, PREFIX) == []
    finally:
        proc.communicate("", timeout=60)
    assert proc.returncode == 0 and not live.exists()  # the live run removed its own


def test_lockless_leftovers_are_removed_only_when_old(tmp_path):
    old, fresh = tmp_path / f"{PREFIX}-old", tmp_path / f"{PREFIX}-fresh"
    for folder in (old, fresh):
        (folder / "sub").mkdir(parents=True)
        (folder / "sub" / "f.png").write_bytes(b"png")
    past = time.time() - ORPHAN_AGE_S - 60
    for path in (old / "sub" / "f.png", old / "sub", old):
        os.utime(path, (past, past))
    assert stale_folders(tmp_path, PREFIX) == [old]
    with staging_folder(tmp_path, PREFIX):
        pass
    assert not old.exists() and (fresh / "sub" / "f.png").is_file()


def test_links_files_and_other_folders_are_never_touched(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / LOCK_NAME).write_text("")  # an unlocked lock file: stale if it were ours
    (outside / "keep.txt").write_text("keep")
    parent = tmp_path / "report"
    parent.mkdir()
    (parent / f"{PREFIX}-link").symlink_to(outside, target_is_directory=True)
    (parent / f"{PREFIX}-file").write_text("a file")
    (parent / "results").mkdir()
    (parent / "results" / LOCK_NAME).write_text("")
    with staging_folder(parent, PREFIX):
        pass
    assert (outside / "keep.txt").read_text() == "keep"
    assert sorted(p.name for p in parent.iterdir()) == [f"{PREFIX}-file", f"{PREFIX}-link",
                                                        "results"]


def _tiny_section(ctx: Context) -> SectionResult:
    (ctx.out_dir / "figure.png").write_bytes(b"png")
    return SectionResult("tiny", "Tiny", text="one paragraph", figures=("figure.png",))


@pytest.mark.parametrize("leftover", [False, True])
def test_the_report_holds_no_lock_and_no_work_folder(tmp_path, leftover):
    out = tmp_path / "report"
    if leftover:
        proc = subprocess.Popen(
            [sys.executable, "-c", _SCRIPT, str(out), STAGING_PREFIX, "kill"],
            stdout=subprocess.PIPE, text=True,
            env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
        proc.communicate(timeout=60)
        assert any(p.name.startswith(STAGING_PREFIX) for p in out.iterdir())
    run_report(Context(out_dir=out, quick=True, robot="kuka_lwr4"), quiet=True,
               modules=((_tiny_section, "tiny", "Tiny"),))
    names = sorted(p.name for p in out.iterdir())
    assert "figure.png" in names and "README.md" in names
    assert LOCK_NAME not in names and not any(n.startswith(STAGING_PREFIX) for n in names)
