"""A study directory: the rows as they finish, and the outputs written from them.

``rows.jsonl`` gets one JSON line per finished episode, flushed and synced at once, so an
interrupted or killed study keeps every finished row (a line cut short by a kill is dropped
when read back). ``study.json`` holds the study's description and fingerprint: re-running the
same study in the same directory computes only the missing episodes, and a different study
there is refused. The outputs — ``episodes.parquet``, ``episodes.csv``, ``summary.json`` and the
plots — are rewritten, atomically, from all rows each time a run ends.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path
from typing import IO, Any

import pyarrow as pa
import pyarrow.csv
import pyarrow.parquet

from rfp_sim.errors import RfpSimError
from rfp_sim.process.files import OutputError, write_atomic, write_json_atomic

ROWS = "rows.jsonl"
META = "study.json"


class StudyStore:
    """Rows and outputs of the study with ``fingerprint`` in ``folder``."""

    def __init__(self, folder: str | os.PathLike[str], fingerprint: str,
                 description: dict[str, Any]) -> None:
        self.folder = Path(folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise RfpSimError(f"--out {self.folder} is a file; give a directory for the study")
        meta = self.folder / META
        if meta.is_file():
            try:
                found = json.loads(meta.read_text()).get("fingerprint")
            except (OSError, ValueError) as err:
                raise RfpSimError(f"cannot read {meta} ({err}); use a new --out directory"
                                  ) from None
            if found != fingerprint:
                raise RfpSimError(f"{self.folder} holds a different study (other plans, "
                                  "settings, sweep, episodes or seed); use a new --out "
                                  "directory or repeat that study's options to resume it")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            write_json_atomic(meta, {"fingerprint": fingerprint, "study": description})
        except OSError as err:
            raise RfpSimError(f"cannot write the study directory {self.folder} ({err})"
                              ) from None
        self._file: IO[str] | None = None

    def finished(self) -> list[dict[str, Any]]:
        """The rows already recorded (one per key, the last one kept)."""
        path = self.folder / ROWS
        if not path.is_file():
            return []
        rows: dict[str, dict[str, Any]] = {}
        with path.open(encoding="utf-8") as f:
            for line in f:
                try:
                    row = json.loads(line)
                except ValueError:
                    continue  # a line cut short when the study was killed
                if isinstance(row, dict) and "key" in row:
                    rows[row["key"]] = row
        return list(rows.values())

    def append(self, row: dict[str, Any]) -> None:
        """Record one finished row durably (a full disk is an :class:`OutputError`)."""
        try:
            self._append(row)
        except OSError as e:
            raise OutputError(f"cannot write {self.folder / ROWS}: {e.strerror or e}") from e

    def _append(self, row: dict[str, Any]) -> None:
        if self._file is None:
            path = self.folder / ROWS
            self._file = path.open("a", encoding="utf-8")
            if path.stat().st_size and not _ends_with_newline(path):
                self._file.write("\n")  # after a line cut short by a kill
        self._file.write(json.dumps(row, allow_nan=True) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        if self._file is not None:
            # only the row whose append failed is unsynced: every other one is on disk
            with contextlib.suppress(OSError):
                self._file.close()
            self._file = None

    def write_tables(self, table: pa.Table) -> list[Path]:
        """``episodes.parquet`` and ``episodes.csv`` (atomic)."""
        parquet = write_atomic(self.folder / "episodes.parquet",
                               lambda f: pyarrow.parquet.write_table(table, f))
        csv = write_atomic(self.folder / "episodes.csv", lambda f: pyarrow.csv.write_csv(table, f))
        return [parquet, csv]


def _ends_with_newline(path: Path) -> bool:
    with path.open("rb") as f:
        f.seek(-1, os.SEEK_END)
        return f.read(1) == b"\n"
