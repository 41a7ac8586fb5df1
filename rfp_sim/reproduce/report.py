"""Run the report's sections and write ``DIR/README.md``, ``DIR/<table>.csv``, ``results.json``.

:data:`SECTION_MODULES` lists the sections in report order; each module exposes a callable
``section(ctx) -> SectionResult`` (:mod:`.section`). A module that is not built yet, and a
section that raises :class:`~rfp_sim.errors.RfpSimError`, become a "not run" section with the
reason: the report is always written. Every section sees the results of the ones before it
(:attr:`Context.earlier`), which is how the verdicts section reads the others' numbers.

The README prints each table cell as ``Table.formats[j].format(value)``; the CSV files and
``results.json`` hold the same rows unformatted, so the JSON's numbers are what the README
prints. Every file is written atomically (:mod:`rfp_sim.process.files`) into a hidden folder and
moved
into place when the report is complete, the README last (:func:`run_report`).
"""

from __future__ import annotations

import csv
import importlib
import io
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, NamedTuple

from rfp_sim import __version__
from rfp_sim.errors import RfpSimError
from rfp_sim.process.files import OutputError, write_bytes_atomic, write_json_atomic
from rfp_sim.process.staging import LOCK_NAME, staging_folder
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.plans import settings
from rfp_sim.reproduce.section import Context, Section, SectionResult, Table, Verdict

#: (module, key, title) of every section, in report order (a module may also be given as the
#: section callable itself).
SECTION_MODULES: tuple[tuple[str | Section, str, str], ...] = (
    ("rfp_sim.reproduce.solvers", "solvers", "§7.1 Interior point vs active set"),
    ("rfp_sim.reproduce.margins_motion", "margins_along_motion",
     "§7.2 Margins along the motion (Figs 7–8)"),
    ("rfp_sim.reproduce.impulse", "impulse", "§7.3 Expected vs unexpected forces (Figs 9–10)"),
    ("rfp_sim.reproduce.timings", "timings", "§7.4 Computational runtime (Tables 3–4)"),
    ("rfp_sim.reproduce.onset_validation", "validation",
     "Margin validation against the closed loop (beyond the paper)"),
    ("rfp_sim.reproduce.model_dependence", "model_dependence", "Dependence on the robot model"),
    ("rfp_sim.reproduce.verdicts", "verdicts", "Verdicts"),
)


class Report(NamedTuple):
    """What :func:`run_report` wrote: the section results and the wall time [s]."""

    sections: tuple[SectionResult, ...]
    elapsed_s: float
    readme: Path


def load_section(module: str | Section) -> Section | str:
    """The module's ``section`` callable, or why there is none (a one-line reason)."""
    if callable(module):
        return module
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name != module:
            raise
        return f"{module} is not built yet"
    func = getattr(mod, "section", None)
    if not callable(func):
        return f"{module} has no callable named 'section'"
    return func


def not_run(key: str, title: str, reason: str) -> SectionResult:
    """The placeholder of a section that did not run."""
    return SectionResult(key=key, title=title, text=f"**Not run:** {reason}.",
                         data={"status": "not run", "reason": reason})


def run_sections(ctx: Context, sections: Sequence[tuple[str, str, Section | str]], *,
                 quiet: bool = False) -> list[SectionResult]:
    """Run ``(key, title, section or reason)`` in order with a progress bar on stderr."""
    from tqdm import tqdm

    results: list[SectionResult] = []
    bar = tqdm(total=len(sections), disable=quiet, file=sys.stderr, unit="section",
               desc="reproduce", dynamic_ncols=True)
    try:
        for key, title, func in sections:
            bar.set_description(key)
            bar.set_postfix_str("", refresh=True)
            run_ctx = replace(ctx, earlier=tuple(results),
                              progress=lambda message: bar.set_postfix_str(message,
                                                                           refresh=True))
            if isinstance(func, str):
                results.append(not_run(key, title, func))
            else:
                try:
                    results.append(func(run_ctx))
                except RfpSimError as e:
                    results.append(not_run(key, title, str(e)))
            bar.update(1)
    finally:
        bar.close()
    return results


def cell_text(fmt: str, value: Any) -> str:
    """What the README prints for one cell (``|`` escaped for markdown)."""
    return "" if value is None else fmt.format(value).replace("|", "\\|")


def render_table(table: Table) -> str:
    """One markdown table with its title and note."""
    lines = [f"**{table.title}**", "",
             "| " + " | ".join(table.columns) + " |",
             "|" + "|".join("---" for _ in table.columns) + "|"]
    for row in table.rows:
        lines.append("| " + " | ".join(cell_text(f, v) for f, v in
                                       zip(table.formats, row, strict=True)) + " |")
    if table.note:
        lines += ["", table.note]
    return "\n".join(lines)


def ordered_verdicts(results: Sequence[SectionResult]) -> list[Verdict]:
    """Every section's verdicts: the listed claims in :data:`CLAIMS` order, then the others."""
    order = {key: i for i, key in enumerate(CLAIMS)}
    return sorted((v for res in results for v in res.verdicts),
                  key=lambda v: order.get(v.key, len(order)))


def render_readme(results: Sequence[SectionResult], meta: dict[str, Any]) -> str:
    """The report's README: a header, every section, then every verdict
    (:func:`ordered_verdicts`)."""
    out = ["# rfp-sim reproduce", "",
           f"Robot `{meta['robot']}`, {'quick' if meta['quick'] else 'full'} run, rfp-sim "
           f"{meta['version']}, {meta['elapsed_s']:.0f} s. Raw numbers: `results.json`; "
           "each table also as `<key>.csv`.", "",
           f"Settings of this run: {meta['settings']}." + (
               f" The full run (without `--quick`): {meta['full_settings']}."
               if meta["quick"] else ""), ""]
    for res in results:
        out += [f"## {res.title}", ""]
        if res.text:
            out += [res.text.strip(), ""]
        for table in res.tables:
            out += [render_table(table), ""]
        out += [f"![{name}]({name})" for name in res.figures]
        if res.figures:
            out.append("")
    verdicts = ordered_verdicts(results)
    out += ["## All verdicts", "", "| claim | outcome | evidence |", "|---|---|---|"]
    out += [f"| {v.claim} | **{v.outcome}** | {v.evidence} |" for v in verdicts]
    return "\n".join(out) + "\n"


def table_csv(table: Table) -> bytes:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(table.columns)
    writer.writerows(["" if v is None else v for v in row] for row in table.rows)
    return buf.getvalue().encode()


def results_json(results: Sequence[SectionResult], meta: dict[str, Any]) -> dict[str, Any]:
    """Everything the README prints, unformatted, plus each section's raw data."""
    return {"meta": meta, "sections": [{
        "key": res.key, "title": res.title, "status": res.data.get("status", "ok"),
        "figures": list(res.figures), "data": res.data,
        "tables": {t.key: {"title": t.title, "columns": list(t.columns),
                           "formats": list(t.formats), "rows": [list(r) for r in t.rows]}
                   for t in res.tables},
        "verdicts": [{"key": v.key, "claim": v.claim, "outcome": v.outcome,
                      "evidence": v.evidence} for v in res.verdicts],
    } for res in results]}


def write_report(out_dir: Path, results: Sequence[SectionResult], meta: dict[str, Any]) -> Path:
    """CSV per table, ``results.json``, then ``README.md`` (each atomically)."""
    keys = [t.key for res in results for t in res.tables]
    if len(set(keys)) != len(keys):
        raise RfpSimError(f"two report tables share a key: {sorted(keys)}")
    for res in results:
        for table in res.tables:
            write_bytes_atomic(out_dir / f"{table.key}.csv", table_csv(table))
    write_json_atomic(out_dir / "results.json", results_json(results, meta))
    return write_bytes_atomic(out_dir / "README.md", render_readme(results, meta).encode())


#: Name start of the hidden work folders in the report folder.
STAGING_PREFIX = ".reproduce"


def run_report(ctx: Context, *, quiet: bool = False,
               modules: Sequence[tuple[str | Section, str, str]] = SECTION_MODULES) -> Report:
    """Run every section of ``modules`` and write the report into ``ctx.out_dir``.

    The sections and the writer work in a hidden folder inside ``ctx.out_dir``
    (:func:`~rfp_sim.process.staging.staging_folder`, which also removes those a killed run
    left); only when all is written are its files moved into ``ctx.out_dir`` (README.md last),
    so an interrupted run leaves no partial report and an earlier report in the folder stays
    whole until then.
    """
    start = time.perf_counter()
    sections = [(key, title, load_section(module)) for module, key, title in modules]
    with staging_folder(ctx.out_dir, STAGING_PREFIX) as staging:
        results = run_sections(replace(ctx, out_dir=staging), sections, quiet=quiet)
        elapsed = time.perf_counter() - start
        meta = {"robot": ctx.robot, "quick": ctx.quick, "workers": ctx.workers,
                "use_cache": ctx.use_cache, "version": __version__, "elapsed_s": elapsed,
                "settings": settings(ctx.quick).describe(),
                "full_settings": settings(False).describe()}
        write_report(staging, results, meta)
        names = sorted(p.name for p in staging.iterdir() if p.name not in ("README.md",
                                                                            LOCK_NAME))
        for name in [*names, "README.md"]:
            try:
                os.replace(staging / name, ctx.out_dir / name)
            except OSError as e:
                raise OutputError(f"cannot write {ctx.out_dir / name}: "
                                  f"{e.strerror or e}") from e
    return Report(tuple(results), elapsed, ctx.out_dir / "README.md")
