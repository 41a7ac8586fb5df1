"""Every write fails in one line: a full disk (faked by free space or by a failing write) for
JSON, recordings and study rows, a record_dir that cannot hold files, Rerun waits that are
bounded and let a signal through; on a real tiny tmpfs when run as root."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

import rfp_sim.process.files as files
from rfp_sim.errors import RfpSimError
from rfp_sim.process.files import (
    OutputError,
    check_free_space,
    check_output_folder,
    write_bytes_atomic,
    write_json_atomic,
)
from rfp_sim.recording import RunRecord, write_recording
from rfp_sim.recording.writer import EncodeTimeout, flush_within

NO_SPACE = "No space left on device"


def _no_space(*args: object, **kwargs: object) -> None:
    raise OSError(errno.ENOSPC, NO_SPACE)


@pytest.fixture(scope="module")
def run(lwr):
    """A short closed-loop run to record."""
    from helpers.trajectories import min_jerk

    from rfp_sim.controllers import default_controller
    from rfp_sim.sim import simulate

    traj = min_jerk(lwr, duration_s=0.3)
    return lwr, RunRecord("r", simulate(lwr, traj, default_controller(lwr), None), traj)


# ------------------------------------------------------------------ free space, checked first
@pytest.mark.parametrize("write", [
    lambda p: write_json_atomic(p, {"margin_n": np.float64(12.5)}),
    lambda p: write_bytes_atomic(p, b"x" * 5000),
])
def test_too_little_free_space_is_refused_before_writing(write, tmp_path, monkeypatch):
    monkeypatch.setattr(files, "free_bytes", lambda folder: 10)
    target = tmp_path / "out" / "f.json"
    with pytest.raises(OutputError, match=f"cannot write {target}: {NO_SPACE} \\(needs "):
        write(target)
    assert not target.parent.exists()  # nothing made, not even the folder


@pytest.mark.parametrize("size, free, ok", [(100, 100, True), (101, 100, False),
                                            (10**9, None, True)])  # None: the OS cannot say
def test_free_space_bound_is_inclusive(size, free, ok, tmp_path, monkeypatch):
    monkeypatch.setattr(files, "free_bytes", lambda folder: free)
    if ok:
        check_free_space(tmp_path / "a", size)
    else:
        with pytest.raises(OutputError, match="100 B free"):
            check_free_space(tmp_path / "a", size)


def test_free_bytes_is_what_statvfs_reports(tmp_path):
    st = os.statvfs(tmp_path)
    assert files.free_bytes(tmp_path) == st.f_bavail * st.f_frsize


# ------------------------------------------------------------------ a write that fails midway
@pytest.mark.parametrize("target_name", ["r.rrd", "deeper/r.rrd"])
def test_a_recording_on_a_full_disk_is_one_error_and_leaves_nothing(run, target_name, tmp_path,
                                                                     monkeypatch):
    robot, record = run
    monkeypatch.setattr(files.os, "fsync", _no_space)  # the disk fills while writing
    target = tmp_path / target_name
    with pytest.raises(OutputError, match=f"cannot write {target}: {NO_SPACE}$"):
        write_recording(target, robot, [record])
    assert not any(p.is_file() for p in tmp_path.rglob("*"))  # no file, no temporary


def test_a_recording_too_big_for_the_disk_is_refused_before_writing(run, tmp_path, monkeypatch):
    robot, record = run
    monkeypatch.setattr(files, "free_bytes", lambda folder: 1000)
    with pytest.raises(OutputError, match=r"needs \d+\.\d kB, 1\.0 kB free"):
        write_recording(tmp_path / "r.rrd", robot, [record])
    assert list(tmp_path.iterdir()) == []


def test_study_rows_on_a_full_disk_are_one_error(tmp_path, monkeypatch):
    import rfp_sim.study.store as store

    rows = store.StudyStore(tmp_path / "s", "fingerprint", {"study": "test"})
    rows.load(lambda key: None)  # a store writes nothing (no folder) before it has loaded
    monkeypatch.setattr(store.os, "fsync", _no_space)
    with pytest.raises(OutputError, match=f"cannot write {tmp_path / 's' / 'rows.jsonl'}: "
                                          f"{NO_SPACE}"):
        rows.append({"key": "a/0/0"})
    rows.close()


# ------------------------------------------------------------------ Rerun's waits
class _Flush:
    """A fake ``flush(timeout_sec=...)``: times out ``slow`` times, then returns."""

    def __init__(self, slow: int, error: str = "Flush timed out - not all log messages were sent"):
        self.slow, self.calls, self.error, self.timeouts = slow, 0, error, []

    def __call__(self, *, timeout_sec: float) -> None:
        self.calls += 1
        self.timeouts.append(timeout_sec)
        if self.calls <= self.slow:
            raise RuntimeError(self.error)


def test_a_slow_flush_is_waited_for_in_slices():
    flush = _Flush(slow=3)
    flush_within(flush, 60.0)
    assert flush.calls == 4 and max(flush.timeouts) <= 0.2


def test_a_flush_that_never_ends_is_an_output_error():
    with pytest.raises(EncodeTimeout, match="within 0 s"):
        flush_within(_Flush(slow=10**9), 0.0)


def test_a_failed_flush_is_not_retried():
    flush = _Flush(slow=5, error="File-writer thread shut down prematurely")
    with pytest.raises(RuntimeError, match="shut down prematurely"):
        flush_within(flush, 60.0)
    assert flush.calls == 1


def test_a_signal_during_a_long_flush_is_handled_between_slices():
    class Stop(Exception):
        pass

    def stop(signum, frame):
        raise Stop

    def slow_flush(*, timeout_sec: float) -> None:  # a native wait: the handler cannot run
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
        try:
            os.kill(os.getpid(), signal.SIGALRM)  # arrives while Rerun would be waiting
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGALRM})
        raise RuntimeError("Flush timed out")

    before = signal.signal(signal.SIGALRM, stop)
    try:
        with pytest.raises(Stop):
            flush_within(slow_flush, 3600.0)
    finally:
        signal.signal(signal.SIGALRM, before)


# ------------------------------------------------------------------ record_dir
def _a_file(path: Path) -> Path:
    path.write_text("x")
    return path


def _below_a_file(path: Path) -> Path:
    return _a_file(path) / "sub"


@pytest.mark.parametrize("make, words", [(_a_file, "exists and is not a directory"),
                                         (_below_a_file, "is not a directory")])
def test_a_record_dir_that_cannot_hold_files_fails_when_the_env_is_made(make, words, tmp_path):
    from rfp_sim.env import DisturbanceEnv

    folder = make(tmp_path / "rec")
    with pytest.raises(OutputError, match=f"record_dir {folder}: .*{words}"):
        DisturbanceEnv(record_dir=folder)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_an_unwritable_record_dir_fails_when_made(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir(mode=0o500)
    with pytest.raises(OutputError, match="cannot create files"):
        check_output_folder("record_dir", folder / "episodes")


def test_a_folder_that_refuses_new_files_is_named(tmp_path, monkeypatch):
    def refuse(**kwargs: object) -> None:  # as a read-only folder does for a non-root user
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(files.tempfile, "mkstemp", refuse)
    with pytest.raises(OutputError, match=f"record_dir {tmp_path / 'new'}: cannot create files "
                                          f"\\(in {tmp_path}\\): Permission denied"):
        check_output_folder("record_dir", tmp_path / "new")


def test_a_new_record_dir_is_not_made_until_an_episode_is_written(tmp_path):
    folder = tmp_path / "a" / "b"
    assert check_output_folder("record_dir", folder) == folder
    assert not (tmp_path / "a").exists()
    assert isinstance(OutputError("x"), RfpSimError)


# ------------------------------------------------------------------ a real tiny file system
@pytest.fixture
def tiny_tmpfs(tmp_path):
    """A 64 kB tmpfs (root only; skipped where mounting is not allowed)."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    mount = tmp_path / "tiny"
    mount.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if made.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {made.stderr.strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=True)


@pytest.mark.parametrize("check_first", [True, False])
def test_a_recording_on_a_full_tmpfs_is_one_error(run, tiny_tmpfs, check_first, monkeypatch):
    robot, record = run
    if not check_first:  # the disk fills after the check: the write itself must report it
        monkeypatch.setattr(files, "free_bytes", lambda folder: None)
    target = tiny_tmpfs / "r.rrd"
    with pytest.raises(OutputError, match=f"cannot write {target}: {NO_SPACE}"):
        write_recording(target, robot, [record, record._replace(name="s")])
    assert list(Path(tiny_tmpfs).iterdir()) == []


def test_study_rows_on_a_full_tmpfs_keep_every_acknowledged_row(tiny_tmpfs):
    import rfp_sim.study.store as store

    rows = store.StudyStore(tiny_tmpfs / "s", "fingerprint", {"study": "test"})
    rows.load(lambda key: None)  # a store writes nothing (no folder) before it has loaded
    written = []
    with pytest.raises(OutputError, match=f"rows.jsonl: {NO_SPACE}"):
        for i in range(10**5):
            rows.append({"key": f"p/0/{i}", "note": "x" * 200})
            written.append(f"p/0/{i}")
    rows.close()  # the failed row's buffer is dropped, not raised again
    assert len(written) > 10
    lines = (tiny_tmpfs / "s" / "rows.jsonl").read_text().splitlines()
    keys = []
    for line in lines:  # the failed row may be cut short on disk: only whole lines are rows
        with contextlib.suppress(ValueError):
            keys.append(json.loads(line)["key"])
    assert keys == written
