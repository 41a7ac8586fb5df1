"""A study directory: the rows as they finish, and the outputs written from them.

``rows.jsonl`` gets one JSON line per finished episode, flushed and synced at once, so an
interrupted or killed study keeps every finished row; it is only ever appended to. Each row
carries the study's fingerprint. ``study.json`` holds the study's description and fingerprint:
re-running the same study in the same directory computes only the missing episodes, and a
different study there is refused, naming both.

Reading the rows back (:meth:`StudyStore.load`) checks each line against the row schema and the
episode it names (:func:`~rfp_sim.study.rows.row_problem`). A line that fails — not JSON, a
missing or mistyped column, an episode this study does not have — is *set aside*: copied to
``rows.rejected.jsonl`` with the reason, reported in one warning, ignored from then on (it stays
in ``rows.jsonl``; nothing is deleted) and its episode computed again. A line cut short when a
study was killed is set aside the same way, without a warning. Rows of another study (another
fingerprint) are refused with an error. The outputs — ``episodes.parquet``, ``episodes.csv``,
``summary.json`` and the plots — are rewritten, atomically, from all rows each time a run ends.
"""

from __future__ import annotations

import contextlib
import json
import os
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any, NamedTuple

import pyarrow as pa
import pyarrow.csv
import pyarrow.parquet

from rfp_sim.errors import RfpSimError, RfpSimWarning
from rfp_sim.process.files import OutputError, write_atomic, write_json_atomic
from rfp_sim.study.rows import row_problem

ROWS = "rows.jsonl"
META = "study.json"
REJECTED = "rows.rejected.jsonl"
CUT_SHORT = "cut short (the study was killed while writing it)"
NOT_JSON = "not JSON"

#: The identity columns of the episode with a key (None: no such episode in this study).
Identity = Callable[[str], Mapping[str, Any] | None]


class _Line(NamedTuple):
    number: int  # 1-based line number in rows.jsonl
    text: str  # without its newline


def _short(fingerprint: object) -> str:
    return str(fingerprint)[:12]


def _differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    """The top-level entries of two study descriptions that differ, ``name A -> B``."""
    names = [k for k in dict.fromkeys([*old, *new]) if old.get(k) != new.get(k)]
    shown = [f"{k} {json.dumps(old.get(k), default=repr)[:60]} -> "
             f"{json.dumps(new.get(k), default=repr)[:60]}" for k in names[:3]]
    return "; ".join(shown) + ("; ..." if len(names) > 3 else "")


def study_folder(folder: str | os.PathLike[str]) -> Path:
    """``folder`` as a study directory: a name that is not empty and not a file."""
    if not isinstance(folder, str | os.PathLike) or not os.fspath(folder).strip():
        raise RfpSimError(f"the study directory (--out) must be a directory's name, got "
                          f"{folder!r}")
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise RfpSimError(f"--out {path} is a file; give a directory for the study")
    return path


class StudyStore:
    """Rows and outputs of the study with ``fingerprint`` in ``folder``; nothing is written
    until :meth:`load` has checked what the folder holds."""

    def __init__(self, folder: str | os.PathLike[str], fingerprint: str,
                 description: dict[str, Any]) -> None:
        self.folder = study_folder(folder)
        self.fingerprint, self.description = fingerprint, description
        meta = self.folder / META
        if meta.is_file():
            try:
                found = json.loads(meta.read_text())
                other, described = found.get("fingerprint"), found.get("study")
            except (OSError, ValueError, AttributeError) as err:
                raise RfpSimError(f"cannot read {meta} ({err}); use a new --out directory"
                                  ) from None
            if other != fingerprint:
                described = described if isinstance(described, dict) else {}
                raise RfpSimError(
                    f"{self.folder} holds study {_short(other)}, not this study "
                    f"{_short(fingerprint)} ({_differences(described, description)}); use a "
                    "new --out directory or repeat that study's options to resume it")
        self._file: IO[str] | None = None

    def load(self, identity: Identity) -> list[dict[str, Any]]:
        """The valid rows already recorded (one per key, the last kept), after setting the
        others aside (module docstring); then ``study.json`` is written."""
        lines = self._lines()
        known = self._rejected_texts()
        rows: dict[str, dict[str, Any]] = {}
        rejected: list[tuple[_Line, str]] = []
        cut = None  # the last line, cut short by a kill
        for line in lines:
            if line.text in known:
                continue  # set aside by an earlier run
            row, reason = self._parse(line, identity)
            if row is not None:
                rows[row["key"]] = row
            elif line is lines[-1] and reason == NOT_JSON and not self._ends_with_newline():
                cut = line
            else:
                rejected.append((line, reason))
        self._make_folder()
        if cut is not None:
            self._record_rejected([(cut, CUT_SHORT)])
        if rejected:
            self._record_rejected(rejected)
            first, reason = rejected[0]
            many = len(rejected) > 1
            warnings.warn(
                f"{len(rejected)} line{'s' if many else ''} of {self.folder / ROWS} "
                f"{'are not rows' if many else 'is not a row'} of this study (line "
                f"{first.number}: {reason}); set aside in {self.folder / REJECTED} and "
                "computed again", RfpSimWarning, stacklevel=2)
        return list(rows.values())

    def _lines(self) -> list[_Line]:
        path = self.folder / ROWS
        if not path.is_file():
            return []
        try:
            text = path.read_text(encoding="utf-8", errors="replace")
        except OSError as err:
            raise RfpSimError(f"cannot read {path} ({err.strerror or err})") from None
        parts = text.split("\n")
        if parts and parts[-1] == "":
            parts.pop()  # the file ends with a newline
        return [_Line(i + 1, t) for i, t in enumerate(parts) if t.strip()]

    def _parse(self, line: _Line, identity: Identity) -> tuple[dict[str, Any] | None, str]:
        """(the row, ""), or (None, why it is set aside); raises for another study's row."""
        try:
            row = json.loads(line.text)
        except ValueError:
            return None, NOT_JSON
        if isinstance(row, dict) and isinstance(row.get("study"), str) \
                and row["study"] != self.fingerprint:
            raise RfpSimError(
                f"{self.folder / ROWS} line {line.number} is a row of study "
                f"{_short(row['study'])}, not of this study {_short(self.fingerprint)} "
                f"({_summary(self.description)}); move that file away or use a new --out "
                "directory")
        expected = identity(row["key"]) if isinstance(row, dict) and \
            isinstance(row.get("key"), str) else None
        if expected is None:
            key = row.get("key") if isinstance(row, dict) else None
            return None, ("no episode key" if key is None else
                          f"key {key!r} is not an episode of this study")
        problem = row_problem(row, expected)
        return (row, "") if problem is None else (None, problem)

    def _rejected_texts(self) -> set[str]:
        path = self.folder / REJECTED
        if not path.is_file():
            return set()
        texts = set()
        with path.open(encoding="utf-8", errors="replace") as f:
            for line in f:
                try:
                    entry = json.loads(line)
                except ValueError:
                    continue
                if isinstance(entry, dict) and isinstance(entry.get("text"), str):
                    texts.add(entry["text"])
        return texts

    def _record_rejected(self, entries: list[tuple[_Line, str]]) -> None:
        """Append the lines set aside, with their reasons, to :data:`REJECTED` (synced)."""
        with (self.folder / REJECTED).open("a", encoding="utf-8") as f:
            for line, reason in entries:
                f.write(json.dumps({"line": line.number, "reason": reason,
                                    "text": line.text}) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def _ends_with_newline(self) -> bool:
        with (self.folder / ROWS).open("rb") as f:
            f.seek(-1, os.SEEK_END)
            return f.read(1) == b"\n"

    def _make_folder(self) -> None:
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            write_json_atomic(self.folder / META, {"fingerprint": self.fingerprint,
                                                   "study": self.description})
        except OSError as err:
            raise RfpSimError(f"cannot write the study directory {self.folder} ({err})"
                              ) from None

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
            if path.stat().st_size and not self._ends_with_newline():
                self._file.write("\n")  # after a line cut short by a kill (set aside by load)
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


def _summary(description: Mapping[str, Any]) -> str:
    """A study in a few words: disturbance, plans, episodes, seed."""
    plans = ", ".join(description.get("trajectories", {})) or "no plans"
    return (f"{description.get('disturbance')} on {plans}, {description.get('episodes')} "
            f"episodes, seed {description.get('seed')}")
