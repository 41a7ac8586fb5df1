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

tqdm is imported only when a progress bar is shown.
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
from rfp_sim.reproduce.claims import CLAIM_SPECS, CLAIMS, MODEL_CLAIM, Claim
from rfp_sim.reproduce.plans import settings
from rfp_sim.reproduce.section import Context, Section, SectionResult, Table, Verdict

#: (module[:function], key, title) of every section, in report order (a module may also be
#: given as the section callable itself).
SECTION_MODULES: tuple[tuple[str | Section, str, str], ...] = (
    ("rfp_sim.reproduce.solvers", "solvers", "§7.1 Interior point vs active set (Tables 1–2, "
     "Fig. 6)"),
    ("rfp_sim.reproduce.margins_motion", "margins_along_motion",
     "§7.2.1 Margins along the motion (Fig. 7, footnote 5)"),
    ("rfp_sim.reproduce.improvement", "improvement", "§7.2.2 g_E against g_D (Fig. 8)"),
    ("rfp_sim.reproduce.impulse", "impulse", "§7.3 Expected vs unexpected forces (Figs 9–10)"),
    ("rfp_sim.reproduce.timings", "timings", "§7.4 Computational runtime (Tables 3–4)"),
    ("rfp_sim.reproduce.deviations", "deviations", "Deviations from the paper"),
    ("rfp_sim.reproduce.demo_check", "demo", "rfp-sim demo's push (beyond the paper)"),
    ("rfp_sim.reproduce.onset_validation", "validation",
     "Margin validation against the closed loop (beyond the paper)"),
    ("rfp_sim.reproduce.model_dependence", "model_dependence", "Dependence on the robot model"),
    ("rfp_sim.reproduce.verdicts:lateral_section", "lateral",
     "A push from the side on our whiteboard (beyond the paper)"),
    ("rfp_sim.reproduce.verdicts", "verdicts", "Claims not decided"),
)
#: ``--sections`` names: each section's key and its paper names -> the section keys.
SECTION_NAMES: dict[str, tuple[str, ...]] = {
    "7.1": ("solvers",), "table1": ("solvers",), "table2": ("solvers",), "fig6": ("solvers",),
    "7.2": ("margins_along_motion", "improvement"), "fig7": ("margins_along_motion",),
    "fig8": ("improvement",), "7.3": ("impulse",), "fig9": ("impulse",),
    "fig10": ("impulse",), "7.4": ("timings",), "table3": ("timings",),
    "table4": ("timings",), "models": ("model_dependence",),
    **{key: (key,) for _, key, _ in SECTION_MODULES if key != "verdicts"},
}
#: Sections every run includes (cheap, and they read the others' verdicts).
ALWAYS = ("verdicts",)


def select_sections(names: Sequence[str]) -> tuple[str, ...]:
    """The section keys ``--sections`` names (report order, :data:`ALWAYS` included); an
    unknown name is an :class:`RfpSimError` listing the valid ones."""
    unknown = [n for n in names if n not in SECTION_NAMES]
    if unknown:
        raise RfpSimError(f"--sections: unknown {', '.join(repr(n) for n in unknown)}; valid "
                          f"names: {', '.join(SECTION_NAMES)}")
    wanted = {key for n in names for key in SECTION_NAMES[n]} | set(ALWAYS)
    return tuple(key for _, key, _ in SECTION_MODULES if key in wanted)


class Report(NamedTuple):
    """What :func:`run_report` wrote: the section results and the wall time [s]."""

    sections: tuple[SectionResult, ...]
    elapsed_s: float
    readme: Path


def load_section(module: str | Section) -> Section | str:
    """The callable of ``"module"`` (its ``section``) or ``"module:function"``, or why there
    is none (a one-line reason)."""
    if callable(module):
        return module
    name, _, attr = module.partition(":")
    try:
        mod = importlib.import_module(name)
    except ModuleNotFoundError as e:
        if e.name != name:
            raise
        return f"{name} is not built yet"
    func = getattr(mod, attr or "section", None)
    if not callable(func):
        return f"{name} has no callable named {attr or 'section'!r}"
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
    """Every section's verdicts: the listed claims in :data:`CLAIMS` order (paper pipeline
    first), then the others."""
    order = {key: i for i, key in enumerate(CLAIMS)}
    rank = {"paper": 0, "ours": 1}
    return sorted((v for res in results for v in res.verdicts),
                  key=lambda v: (order.get(v.key, len(order)), rank.get(v.pipeline, 2)))


def tag_quick(results: Sequence[SectionResult], note: str) -> list[SectionResult]:
    """Every verdict's evidence prefixed with ``note`` (a run whose N is not the paper's)."""
    if not note:
        return list(results)
    return [replace(res, verdicts=tuple(
        v if v.outcome == "not run" else replace(v, evidence=f"[{note}] {v.evidence}")
        for v in res.verdicts)) for res in results]


def claim_of(key: str) -> Claim | None:
    """The claim behind a verdict key (the model-dependence verdicts share one)."""
    if key.startswith("model:"):
        return MODEL_CLAIM
    return CLAIM_SPECS.get(key)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _short(v: Verdict) -> str:
    """The summary's "here" cell: the verdict's own, or its evidence's first clause."""
    return v.here or v.evidence.split(";")[0].split(" — ")[0]


def summary_rows(verdicts: Sequence[Verdict]) -> list[tuple[str, ...]]:
    """One row per claim: claim, where, paper, here (paper pipeline, ours), verdicts, why."""
    keys = list(dict.fromkeys(v.key or v.claim for v in verdicts))
    rows: list[tuple[str, ...]] = []
    for key in keys:
        theirs = [v for v in verdicts if (v.key or v.claim) == key]
        mine = {v.pipeline: v for v in theirs}
        if len(mine) < len(theirs):  # one cell per claim and pipeline: none may be dropped
            raise RfpSimError(f"claim {key!r} has {len(theirs)} verdicts for "
                              f"{len(mine)} pipelines: each pipeline judges a claim once")
        claim = claim_of(key)
        first = next(iter(mine.values()))
        paper = next((v.paper for v in mine.values() if v.paper), "")
        short = claim.short if claim and not key.startswith("model:") else first.claim
        where = claim.where if claim else ""
        if "" in mine and mine[""].outcome != "not run":  # the report's own: our plans
            mine.setdefault("ours", mine.pop(""))
        here = {p: (_short(mine[p]) if p in mine else "—") for p in ("paper", "ours")}
        outcome = {p: (f"**{mine[p].outcome}**" if p in mine else "—") for p in ("paper", "ours")}
        if "" in mine:  # not run: on both
            here = dict.fromkeys(here, "—")
            outcome = dict.fromkeys(outcome, f"**{mine[''].outcome}**")
        why = claim.brief if claim else ""
        if any(v.outcome == "not run" for v in mine.values()):
            why = next(v.evidence for v in mine.values() if v.outcome == "not run")
        rows.append((short, where, paper or "—", here["paper"], here["ours"], outcome["paper"],
                     outcome["ours"], why))
    return rows


def render_summary(verdicts: Sequence[Verdict], meta: dict[str, Any]) -> list[str]:
    """The single-page summary at the top of the README."""
    out = ["## Summary: the paper's claims, tested", "",
           "Each claim in the paper's words, with its rule, is listed under *Claims and rules* "
           "at the end; every verdict's numbers under *All verdicts*. **paper pipeline**: the "
           "paper's choices (Euler, pinv, no smoothing or headroom, finite differences); "
           "**ours**: the plans the scenarios track (the findings beyond the paper are tested "
           "on them). — : not tested on that pipeline."
           + (f" **{meta['quick_note']}** on every line." if meta.get("quick_note") else ""),
           "", "| claim | where | paper | here: paper pipeline | here: ours | verdict: paper "
           "pipeline | verdict: ours | why (the rule) |", "|---|---|---|---|---|---|---|---|"]
    rows = summary_rows(verdicts)
    out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    cells = [cell.strip("*") for row in rows for cell in row[5:7]]  # the two verdict columns
    counts = {o: cells.count(o) for o in ("holds", "partly", "fails", "not run")}
    out += ["", f"Verdicts in this table ({len(rows)} claims × 2 pipelines; — : not tested): "
            + ", ".join(f"{n} {o}" for o, n in counts.items()) + ".", ""]
    return out


def render_readme(results: Sequence[SectionResult], meta: dict[str, Any]) -> str:
    """The report's README: a header, the summary, every section, the claims with their
    rules, then every verdict (:func:`ordered_verdicts`)."""
    verdicts = ordered_verdicts(results)
    out = ["# rfp-sim reproduce", "",
           f"Robot `{meta['robot']}`, {'quick' if meta['quick'] else 'full'} run, rfp-sim "
           f"{meta['version']}, {meta['elapsed_s']:.0f} s wall, {meta.get('cpu_s', 0.0):.0f} s "
           f"CPU; sections: {', '.join(meta.get('sections', []))}. Raw numbers: "
           "`results.json`; each table also as `<key>.csv`.", "",
           f"Settings of this run: {meta['settings']}." + (
               f" The full run (without `--quick`): {meta['full_settings']}."
               if meta["quick"] else ""), ""]
    out += render_summary(verdicts, meta)
    for res in results:
        out += [f"## {res.title}", ""]
        if res.text:
            out += [res.text.strip(), ""]
        for table in res.tables:
            out += [render_table(table), ""]
        out += [f"![{name}]({name})" for name in res.figures]
        if res.figures:
            out.append("")
    out += ["## Claims and rules", "", "Written before the numbers (`rfp_sim/reproduce/"
            "claims.py`); outcomes by the pure functions of `rfp_sim/reproduce/rules.py`.", "",
            "| claim | where | the paper's words | rule |", "|---|---|---|---|"]
    out += [f"| {_cell(c.short)} | {c.where} | “{_cell(c.quote)}” | {_cell(c.rule)} |"
            for c in (*CLAIM_SPECS.values(), MODEL_CLAIM)]
    out += ["", "## All verdicts", "", "| claim | pipeline | outcome | evidence |",
            "|---|---|---|---|"]
    out += [f"| {_cell(v.claim)} | {v.pipeline or '—'} | **{v.outcome}** | {_cell(v.evidence)} |"
            for v in verdicts]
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
                      "evidence": v.evidence, "pipeline": v.pipeline, "here": v.here,
                      "paper": v.paper} for v in res.verdicts],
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
               modules: Sequence[tuple[str | Section, str, str]] = SECTION_MODULES,
               only: Sequence[str] | None = None) -> Report:
    """Run every section of ``modules`` (those whose key is in ``only``, if given) and write
    the report into ``ctx.out_dir``.

    The sections and the writer work in a hidden folder inside ``ctx.out_dir``
    (:func:`~rfp_sim.process.staging.staging_folder`, which also removes those a killed run
    left); only when all is written are its files moved into ``ctx.out_dir`` (README.md last),
    so an interrupted run leaves no partial report and an earlier report in the folder stays
    whole until then.
    """
    start, start_cpu = time.perf_counter(), time.process_time()
    sections = [(key, title, load_section(module)) for module, key, title in modules
                if only is None or key in only]
    with staging_folder(ctx.out_dir, STAGING_PREFIX) as staging:
        note = settings(ctx.quick).quick_note()
        results = tag_quick(run_sections(replace(ctx, out_dir=staging), sections,
                                         quiet=quiet), note)
        elapsed = time.perf_counter() - start
        meta = {"robot": ctx.robot, "quick": ctx.quick, "workers": ctx.workers,
                "use_cache": ctx.use_cache, "version": __version__, "elapsed_s": elapsed,
                "cpu_s": time.process_time() - start_cpu,
                "sections": [key for key, _, _ in sections], "quick_note": note,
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
