"""A hidden work folder inside an output folder, and the removal of those left by a kill.

A command that writes several files (``rfp-sim reproduce``) works in ``DIR/.PREFIX-XXXX/`` and
moves the finished files into ``DIR`` only at the end, so an interrupted run leaves no partial
output. A SIGKILL (or a power cut) leaves the work folder behind; :func:`staging_folder`
removes such leftovers when the next run starts, and only those:

- each run holds an exclusive ``flock`` on ``.lock`` inside its own folder for as long as it
  works. A folder whose lock can be taken belongs to no running process (the kernel drops a
  lock when its holder dies, whatever killed it), so it is removed — while this run holds its
  lock, so that no other run can be starting to use it;
- a folder without a lock file (a run killed between making its folder and locking it, or an
  older version of the program) is removed only when nothing in it changed for
  :data:`ORPHAN_AGE_S`;
- only directories named ``PREFIX-*`` directly inside ``DIR`` are considered, never a symlink,
  and ``shutil.rmtree`` does not follow links inside them.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import stat
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from rfp_sim.process.files import OutputError

LOCK_NAME = ".lock"
#: A lockless leftover folder is removed once untouched this long [s] (a live run locks its
#: folder within milliseconds of making it).
ORPHAN_AGE_S = 600.0


def _take_lock(folder: Path) -> int | None:
    """An fd holding the exclusive lock of ``folder/.lock``, or None if another process holds
    it. Raises ``FileNotFoundError`` if there is no lock file."""
    fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_NOFOLLOW)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    except OSError:
        os.close(fd)
        raise
    return fd


def _newest_change(folder: Path) -> float:
    """The latest modification time of ``folder`` and what it holds (links not followed)."""
    newest = folder.lstat().st_mtime
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            with contextlib.suppress(OSError):
                newest = max(newest, os.lstat(os.path.join(root, name)).st_mtime)
    return newest


def stale_folders(parent: Path, prefix: str, *, now: float | None = None) -> list[Path]:
    """Leftover work folders ``parent/PREFIX-*`` (see the module docstring); each is locked
    by this call only long enough to decide."""
    now = time.time() if now is None else now
    found = []
    try:
        entries = sorted(parent.iterdir())
    except OSError:
        return []
    for path in entries:
        if not path.name.startswith(f"{prefix}-"):
            continue
        try:
            if not stat.S_ISDIR(path.lstat().st_mode):
                continue  # a file or a symlink: never ours
            fd = _take_lock(path)
        except FileNotFoundError:
            with contextlib.suppress(OSError):
                if now - _newest_change(path) >= ORPHAN_AGE_S:
                    found.append(path)
            continue
        except OSError:
            continue  # unreadable: leave it to its owner
        if fd is not None:
            os.close(fd)
            found.append(path)
    return found


def remove_stale(parent: Path, prefix: str) -> list[Path]:
    """Remove the leftover work folders of :func:`stale_folders`; those removed."""
    removed = []
    for path in stale_folders(parent, prefix):
        try:
            fd = _take_lock(path)
        except FileNotFoundError:
            fd = -1  # lockless and old (checked above)
        except OSError:
            continue
        if fd is None:
            continue  # a run took it meanwhile
        try:
            shutil.rmtree(path)
            removed.append(path)
        except OSError:
            pass  # not ours to force: it stays, and nothing depends on it
        finally:
            if fd >= 0:
                os.close(fd)
    return removed


@contextmanager
def staging_folder(parent: Path, prefix: str) -> Iterator[Path]:
    """A new locked folder ``parent/PREFIX-XXXX`` for this run, removed when the block ends;
    leftovers of killed runs are removed first. ``parent`` is created if needed. The folder
    holds the lock file :data:`LOCK_NAME`, which is not output (the caller skips it)."""
    try:
        parent.mkdir(parents=True, exist_ok=True)
        folder = Path(tempfile.mkdtemp(prefix=f"{prefix}-", dir=parent))
    except OSError as e:
        raise OutputError(f"cannot write {parent}: {e.strerror or e}") from e
    try:
        fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW,
                     0o600)
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as e:
        shutil.rmtree(folder, ignore_errors=True)
        raise OutputError(f"cannot write {folder}: {e.strerror or e}") from e
    try:
        remove_stale(parent, prefix)
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)
        os.close(fd)
