"""Reading a trajectory ``.npz`` without trusting it.

The file is a zip of ``.npy`` members ``t``, ``q``, ``v``, ``tau`` (real numeric arrays) and
``meta`` (a 0-d unicode string holding a JSON object). Each member's ``.npy`` header is read and
checked before its data: a header claiming more bytes than the member holds (or more than
:data:`MAX_MEMBER_BYTES`) is refused without allocating, and so are object (pickled), string,
bytes, bool and complex members. Any problem is a :class:`~rfp_sim.errors.TrajectoryError`
naming the file and the member.
"""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path
from typing import IO

import numpy as np

from rfp_sim.errors import TrajectoryError

ARRAYS = ("t", "q", "v", "tau")
#: Largest array member accepted [bytes] (10⁶ nodes of a 7-joint arm is 56 MB).
MAX_MEMBER_BYTES = 256 * 1024**2
#: Largest ``meta`` string accepted [characters].
MAX_META_CHARS = 1024**2
#: dtype kinds a numeric member may have: float, signed and unsigned integer.
_REAL_KINDS = "fiu"


def _header(f: IO[bytes], member: str) -> tuple[tuple[int, ...], bool, np.dtype]:
    try:
        version = np.lib.format.read_magic(f)
        read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                else np.lib.format.read_array_header_2_0)
        shape, fortran, dtype = read(f, max_header_size=10_000)
    except (ValueError, OSError, EOFError, SyntaxError) as e:
        raise TrajectoryError(f"member {member!r} has no valid .npy header ({e})") from e
    return tuple(int(n) for n in shape), bool(fortran), np.dtype(dtype)


def _read_member(archive: zipfile.ZipFile, member: str, *, numeric: bool) -> np.ndarray:
    info = archive.getinfo(f"{member}.npy")
    with archive.open(info) as f:
        shape, fortran, dtype = _header(f, member)
        kind = "numeric" if numeric else "string"
        if dtype.hasobject:
            raise TrajectoryError(f"member {member!r} holds Python objects (a pickle); "
                                  "trajectory files hold only numbers")
        if numeric and dtype.kind not in _REAL_KINDS:
            raise TrajectoryError(f"member {member!r} must be a real {kind} array, got dtype "
                                  f"{dtype} ({_KIND_NAMES.get(dtype.kind, dtype.kind)})")
        if not numeric and (dtype.kind != "U" or shape != ()):
            raise TrajectoryError(f"member {member!r} must be one unicode string, got dtype "
                                  f"{dtype} and shape {shape}")
        nbytes = math.prod(shape) * dtype.itemsize
        limit = MAX_MEMBER_BYTES if numeric else 4 * MAX_META_CHARS
        if nbytes > info.file_size or nbytes > limit:
            raise TrajectoryError(
                f"member {member!r} claims shape {shape} ({nbytes} bytes) but holds "
                f"{info.file_size} bytes (limit {limit})")
        data = f.read(nbytes)
    if len(data) != nbytes:
        raise TrajectoryError(f"member {member!r} is truncated")
    flat = np.frombuffer(data, dtype=dtype)
    return flat.reshape(shape[::-1]).T if fortran else flat.reshape(shape)


_KIND_NAMES = {"b": "bool", "c": "complex", "U": "string", "S": "bytes", "V": "raw bytes",
               "M": "datetime", "m": "timedelta"}


def read_npz(path: Path) -> tuple[dict[str, np.ndarray], object]:
    """The float arrays ``t``, ``q``, ``v``, ``tau`` of a file and its parsed ``meta`` JSON."""
    if not path.exists():
        raise TrajectoryError(f"trajectory file not found: {path}")
    if not path.is_file():
        raise TrajectoryError(f"{path} is not a regular file")
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            missing = [k for k in (*ARRAYS, "meta") if f"{k}.npy" not in names]
            if missing:
                raise TrajectoryError(f"{path}: missing arrays {missing}")
            arrays = {k: _read_member(archive, k, numeric=True).astype(float) for k in ARRAYS}
            meta_text = str(_read_member(archive, "meta", numeric=False)[()])
    except TrajectoryError as e:
        if str(e).startswith(str(path)):
            raise
        raise TrajectoryError(f"{path}: {e}") from e
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, RuntimeError) as e:
        raise TrajectoryError(f"{path}: not a readable trajectory .npz file ({e})") from e
    try:
        meta = json.loads(meta_text)
    except (json.JSONDecodeError, RecursionError) as e:
        raise TrajectoryError(f"{path}: 'meta' is not valid JSON ({e})") from e
    return arrays, meta
