"""g_F's force directions from the command line: ``--direction-vector[-end]``, ``--direction-file``.

A direction file is plain text with one force direction ``x y z`` per node (N + 1 rows for
``--intervals N``); ``#`` starts a comment and blank lines are skipped. Each row must hold three
finite numbers, not all zero (the vectors are normalised). Anything else — a missing file, a
directory, a binary or oversized file, a bad row, the wrong number of rows — is one
:class:`DirectionFileError` naming the file and, where there is one, the line.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from rfp_sim.errors import RfpSimError

#: Largest direction file read [bytes]: 342 nodes (the ``--intervals`` cap) of three numbers
#: take a few kB; anything far larger is not a direction file.
MAX_DIRECTION_FILE_BYTES = 1024**2


class DirectionFileError(RfpSimError):
    """A ``--direction-file`` that cannot be read as one force direction per node."""


def _text(path: Path, option: str) -> str:
    if not path.exists():
        raise DirectionFileError(f"{option} {path}: no such file")
    if not path.is_file():
        raise DirectionFileError(f"{option} {path}: not a regular file")
    try:
        size = path.stat().st_size
        if size > MAX_DIRECTION_FILE_BYTES:
            raise DirectionFileError(f"{option} {path}: {size} bytes is too large for a "
                                     f"direction file (at most {MAX_DIRECTION_FILE_BYTES})")
        return path.read_bytes().decode("utf-8")
    except OSError as e:
        raise DirectionFileError(f"{option} {path}: cannot read ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise DirectionFileError(f"{option} {path}: not a text file (expected rows of "
                                 "'x y z')") from None


def read_direction_file(path: str | Path, num_points: int, *,
                        option: str = "--direction-file") -> np.ndarray:
    """The (num_points, 3) force directions of a direction file (module docstring)."""
    path = Path(path)
    rows: list[tuple[float, float, float]] = []
    for number, line in enumerate(_text(path, option).splitlines(), start=1):
        words = line.split("#", 1)[0].split()
        if not words:
            continue
        where = f"{option} {path}: line {number}"
        shown = line.strip() if len(line.strip()) <= 40 else line.strip()[:37] + "..."
        try:
            values = [float(w) for w in words]
        except ValueError:
            values = []
        if len(values) != 3:
            raise DirectionFileError(f"{where}: expected three numbers 'x y z', got {shown!r}")
        if not all(math.isfinite(v) for v in values):
            raise DirectionFileError(f"{where}: the numbers must be finite, got {shown!r}")
        if not any(values):
            raise DirectionFileError(f"{where}: the direction (0, 0, 0) has no direction")
        rows.append((values[0], values[1], values[2]))
    if len(rows) != num_points:
        raise DirectionFileError(f"{option} {path}: expected {num_points} rows of 'x y z' (one "
                                 f"per node, N + 1 for --intervals {num_points - 1}), got "
                                 f"{len(rows)}")
    return np.asarray(rows)  # (M, 3)


def cone_vectors(args: argparse.Namespace) -> np.ndarray | None:
    """The g_F force directions of ``--direction-vector[-end]`` / ``--direction-file``: one
    (3,) vector, (N + 1, 3) of them, or None (the cone axis is ``--direction``)."""
    from rfp_sim.planners.cone_spec import swept_vectors

    num_points = args.intervals + 1
    if args.direction_file is not None:
        if args.direction_vector is not None or args.direction_vector_end is not None:
            raise RfpSimError("give --direction-file or --direction-vector[-end], not both")
        return read_direction_file(args.direction_file, num_points)
    if args.direction_vector_end is not None:
        if args.direction_vector is None:
            raise RfpSimError("--direction-vector-end needs --direction-vector (the start)")
        return np.asarray(swept_vectors(args.direction_vector, args.direction_vector_end,
                                        num_points))
    return None if args.direction_vector is None else np.asarray(args.direction_vector)
