"""Safe file writes: checked before any work, then a temporary file and a rename.

A reader never sees a half-written file, and a failed write leaves the old file in place and no
temporary file behind. An existing target that is not a regular file (a directory, a device, a
FIFO) is never replaced, whoever runs the program. Any failure is an :class:`OutputError`,
``cannot write PATH: REASON``. Every file the program writes goes through here, Rerun's
recordings included (:mod:`rfp_sim.recording.writer` encodes in memory and writes the bytes
with :func:`write_bytes_atomic`); where the size is known first, the free space is checked
before anything is written (:func:`check_free_space`).

:func:`check_outputs` is what a command calls before a long solve or simulation: outputs that
name the same file as an input or as each other are refused, and each output is probed (its
folder is created and a temporary file made and removed there).
"""

from __future__ import annotations

import errno
import json
import math
import os
import stat
import tempfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import IO

import numpy as np

from rfp_sim.errors import RfpSimError
from rfp_sim.process.interrupts import raise_if_interrupted

#: Permissions of a finished file (``mkstemp`` creates its temporary file as 0o600).
FILE_MODE = 0o644
#: Characters of the target's name kept in its temporary file's name.
_TMP_NAME_CHARS = 64

PathLike = str | os.PathLike[str]


class OutputError(RfpSimError):
    """An output cannot be written (or would overwrite an input or a non-regular file)."""


def _reason(e: OSError) -> str:
    return e.strerror or str(e)


def _check_target(target: Path) -> None:
    """Refuse an existing target that is not a regular file (followed through symlinks)."""
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        return
    except OSError as e:
        if e.errno == errno.ENAMETOOLONG:
            raise OutputError(f"cannot write {target}: {_reason(e)}") from e
        if e.errno == errno.ENOTDIR:
            raise OutputError(f"cannot write {target}: a parent is not a directory") from e
        return  # the write itself will report it
    if not stat.S_ISREG(mode):
        kind = ("a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else
                "a socket" if stat.S_ISSOCK(mode) else "not a regular file")
        raise OutputError(f"cannot write {target}: it exists and is {kind}; "
                          "rfp-sim replaces only regular files")


@contextmanager
def atomic_path(path: PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on a clean exit rename it to ``path``.

    Whatever the body writes to the yielded path appears at ``path`` only when the body
    finishes; if it raises (or an OS call fails: :class:`OutputError`), the temporary file is
    removed and ``path`` is left as it was.
    """
    target = Path(path)
    _check_target(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name[:_TMP_NAME_CHARS]}.", suffix=".tmp",
                                   dir=target.parent)
        os.close(fd)
    except OSError as e:
        raise OutputError(f"cannot write {target}: {_reason(e)}") from e
    try:
        yield Path(tmp)
        raise_if_interrupted()  # a signal whose exception an extension swallowed: no file
        _check_target(target)  # it may have appeared meanwhile
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, target)
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"cannot write {target}: {_reason(e)}") from e
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _same(a: Path, b: Path) -> bool:
    """Whether two paths name one file: the same inode, or (not yet existing) one path."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except OSError:
        return False


def check_outputs(outputs: Mapping[str, PathLike | None],
                  inputs: Mapping[str, PathLike | None] | None = None) -> None:
    """Before any work: outputs distinct from inputs and each other, each one writable.

    ``outputs`` and ``inputs`` map an option name (``"--metrics"``) to its path (None: not
    given; an input that is not an existing file, such as a bundled robot's name, cannot
    clash). Raises :class:`OutputError` naming both options of a clash.
    """
    given = {k: Path(v) for k, v in outputs.items() if v is not None}
    sources = {k: Path(v) for k, v in (inputs or {}).items() if v is not None}
    names = list(given)
    for i, name in enumerate(names):
        for other in names[i + 1:]:
            if _same(given[name], given[other]):
                raise OutputError(f"{name} and {other} name the same file {given[name]}; "
                                  "give each output its own path")
        for option, source in sources.items():
            if source.is_file() and _same(given[name], source):
                raise OutputError(f"{name} {given[name]} is the input {option}; writing it "
                                  "would destroy the input: choose another path")
    for path in given.values():
        _probe(path)


def _make_and_remove_file(folder: Path) -> None:
    """Create and delete a temporary file in ``folder``: the OSError says why files cannot be
    made there."""
    fd, tmp = tempfile.mkstemp(prefix=".rfp-sim-probe.", suffix=".tmp", dir=folder)
    os.close(fd)
    os.unlink(tmp)


def _probe(target: Path) -> None:
    """Make and remove a temporary file in the nearest existing folder of ``target``."""
    _check_target(target)
    folder = _nearest_folder(target)
    if not folder.is_dir():
        raise OutputError(f"cannot write {target}: {folder} is not a directory")
    try:
        _make_and_remove_file(folder)
        name_max = os.pathconf(folder, "PC_NAME_MAX")
    except OSError as e:
        raise OutputError(f"cannot write {target}: {_reason(e)}") from e
    too_long = [p.name for p in (target, *target.parents) if len(os.fsencode(p.name)) > name_max]
    if too_long:
        raise OutputError(f"cannot write {target}: File name too long")


def write_atomic(path: str | os.PathLike[str], write: Callable[[IO[bytes]], None]) -> Path:
    """Call ``write(fileobj)`` on a temporary file beside ``path``, then rename it to ``path``."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())
    return Path(path)


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically, after :func:`check_free_space` for its size."""
    target = Path(path)
    check_free_space(target, len(data))

    def write(f: IO[bytes]) -> None:
        f.write(data)

    return write_atomic(target, write)


def _nearest_folder(target: Path) -> Path:
    folder = target.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder


def free_bytes(folder: Path) -> int | None:
    """Bytes an unprivileged writer may still use in ``folder``'s file system (None where the
    platform cannot say)."""
    if not hasattr(os, "statvfs"):
        return None
    try:
        st = os.statvfs(folder)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


def check_free_space(target: PathLike, size_bytes: int) -> None:
    """Refuse, before anything is written, a file of ``size_bytes`` that cannot fit in the
    file system of ``target``'s (nearest existing) folder. A check, not a reservation: the
    write itself still reports a disk that fills meanwhile (``OutputError``)."""
    target = Path(target)
    free = free_bytes(_nearest_folder(target))
    if free is not None and size_bytes > free:
        raise OutputError(f"cannot write {target}: {os.strerror(errno.ENOSPC)} (needs "
                          f"{_size(size_bytes)}, {_size(free)} free)")


def _size(n: int) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n} B"


def check_output_folder(option: str, folder: PathLike) -> Path:
    """``folder`` as a :class:`Path` if files can be made in it (it is, or can be made as, a
    writable directory); else :class:`OutputError` naming ``option``. Nothing is created."""
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{option} {path}: exists and is not a directory; name a folder")
    nearest = path if path.is_dir() else _nearest_folder(path)
    if not nearest.is_dir():
        raise OutputError(f"{option} {path}: {nearest} is not a directory")
    try:
        _make_and_remove_file(nearest)
    except OSError as e:
        where = "" if nearest == path else f" (in {nearest})"
        raise OutputError(f"{option} {path}: cannot create files{where}: {_reason(e)}") from e
    return path


def json_ready(obj: object) -> object:
    """``obj`` with only JSON types: arrays and tuples as lists, NumPy scalars as Python
    numbers, non-finite floats as None (JSON has no NaN or infinity); dicts and lists recursed.
    """
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, np.generic):
        return json_ready(obj.item())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_ready(v) for v in obj]
    return obj


def write_json_atomic(path: str | os.PathLike[str], obj: object) -> Path:
    """Write ``obj`` as indented JSON (through :func:`json_ready`), atomically."""
    data = (json.dumps(json_ready(obj), indent=2, allow_nan=False) + "\n").encode()
    return write_bytes_atomic(path, data)
