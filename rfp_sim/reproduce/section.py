"""What a report section returns: tables, figures, raw numbers and verdicts.

A section is a callable ``section(ctx: Context) -> SectionResult``. It writes its PNG figures
into ``ctx.out_dir`` (atomically, :func:`rfp_sim.process.files.atomic_path`) and names them in
:attr:`SectionResult.figures`; it writes nothing else. Tables are rows of plain numbers and
strings; the report renders each with :attr:`Table.formats` into the README and, unformatted,
into ``<Table.key>.csv`` and ``results.json``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

Outcome = Literal["holds", "partly", "fails", "not run"]


def outcome_of(holds: bool, partly: bool) -> Outcome:
    """"holds" if ``holds``, else "partly" if ``partly``, else "fails"."""
    return "holds" if holds else "partly" if partly else "fails"
Cell = float | int | str | bool | None


def span(values: list[float], spec: str) -> str:
    """``"lo–hi"`` of ``values`` formatted with ``spec`` (``".3g"``), one value when they are
    equal as printed."""
    lo, hi = format(min(values), spec), format(max(values), spec)
    return lo if lo == hi else f"{lo}–{hi}"


@dataclass(frozen=True)
class Table:
    """One table of the report.

    ``formats`` has one ``str.format`` spec per column (``"{:.1f}"``; ``"{}"`` for text);
    the README prints ``formats[j].format(row[j])`` (an empty cell for ``None``).
    """

    key: str  # file stem of the CSV and key in results.json, e.g. "table1_solvers"
    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[Cell, ...], ...]
    formats: tuple[str, ...]
    note: str = ""  # one paragraph printed under the table (sources, units)

    def __post_init__(self) -> None:
        if len(self.formats) != len(self.columns):
            raise ValueError(f"table {self.key!r}: {len(self.formats)} formats for "
                             f"{len(self.columns)} columns")
        for row in self.rows:
            if len(row) != len(self.columns):
                raise ValueError(f"table {self.key!r}: a row has {len(row)} cells for "
                                 f"{len(self.columns)} columns")


@dataclass(frozen=True)
class Verdict:
    """One of the paper's claims checked here: ``outcome`` with the numbers behind it.

    ``key`` names the claim among :data:`rfp_sim.reproduce.claims.CLAIMS`, or a finding of the
    report's own (``model:<robot>``); the verdicts section reports every listed claim no
    section decided as "not run". ``pipeline`` names the pipeline the claim was tested on.
    """

    claim: str
    outcome: Outcome
    evidence: str  # one sentence with the numbers, and the reason where it differs
    key: str = ""
    pipeline: str = ""  # "paper" or "ours" (rfp_sim.reproduce.pipelines), "" for neither
    here: str = ""  # the deciding number(s) of this run, short (the summary's "here" cell)
    paper: str = ""  # what the paper reports for it, short


@dataclass(frozen=True)
class SectionResult:
    key: str  # "solvers", "margins_along_motion", "impulse", "timings", "validation"
    title: str
    text: str = ""  # markdown paragraphs printed before the tables
    tables: tuple[Table, ...] = ()
    figures: tuple[str, ...] = ()  # PNG file names inside Context.out_dir
    data: dict[str, Any] = field(default_factory=dict)  # JSON-able raw numbers
    verdicts: tuple[Verdict, ...] = ()


@dataclass(frozen=True)
class Context:
    """What every section is given."""

    out_dir: Path
    quick: bool  # fewer solves and simulations (CI); the full run otherwise
    robot: str  # bundled name or MJCF path
    workers: int = 1
    use_cache: bool = True  # plans through planners.cache.cached_plan
    progress: Callable[[str], None] = lambda message: None  # one status line per step
    earlier: tuple[SectionResult, ...] = ()  # the sections run before this one, in order


Section = Callable[[Context], SectionResult]
